#pragma once
// IDA + KLU integrator for a pcsim Model: typed options, static equilibrium and consistent
// initial values, root events, statistics, partial results on failure.
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "pcsim/solver/model.hpp"

namespace pcsim {

struct SolverOptions {
  double rtol = 1e-6;
  double atol = 1e-8;        // absolute tolerance of position-level unknowns (m, rad)
  // Velocity-level unknowns get atol * atol_rate (1/s): their errors weigh like position
  // errors of an oscillation at atol_rate rad/s (default 2 pi 100 Hz, above the 0-50 Hz band
  // of interest), so that unresolved mesh modes far above it do not dictate the step size.
  double atol_rate = 2 * 3.141592653589793 * 100;
  // The same for a flexible body's modal rates (kind 5): a mode's content lies at its own
  // frequency, above the band, where the rate's test is what holds its deflection.
  double atol_rate_modal = 2 * 3.141592653589793 * 100;
  // Multipliers (constraint reactions in N or N m, and the GGL position multipliers) are left
  // out of IDA's error test; this absolute tolerance only sets how far Newton resolves them.
  // Tied to atol it would demand 1e-10 N of a reaction at tight tolerances, which the
  // iteration matrix of an index-2 system at tiny steps cannot deliver.
  double atol_multiplier = 1e-6;
  // Tolerance of orientation parameters (the bodies' Euler parameters) taken against the
  // unit quaternion's norm: > 0, each one's error weighs 1 / atol_rotation whatever its own
  // size, and an angular velocity's 1 / (atol_rotation atol_rate); 0, component by component
  // like the other unknowns (rtol |e_i| + atol). Component by component a body's small
  // rotations about an axis, whose e_i stays near 0, are held up to 1 / rtol times tighter
  // than the same rotations described in a body frame turned about that axis, where e_i is
  // near 1/sqrt(2). pcsim's front end gives rtol + atol (solver.rotation_tolerance).
  double atol_rotation = 0;
  // Unknowns with a lever l_i (Component::unknown_levers: a busbar node's rotation and its
  // rate, l_i = 4/27 of the longer adjacent element, the most a nodal rotation error moves
  // the Hermite deflection between the nodes, per radian) get atol_i / l_i: their errors are
  // held to the deflection error they make, not to atol in rad. false: atol_i in their own
  // unit (rad, rad/s), as every other unknown.
  bool lever_tolerances = false;
  // The norm of IDA's error and Newton tests over the weighted errors e_i w_i,
  // w_i = 1 / (rtol |y_i| + atol_i):
  //   "rms"   IDA's own, sqrt(sum_i (e_i w_i)^2 / n). It divides by the count of all
  //           unknowns: on a long busbar nearly all of them are at rest, far from the moving
  //           contact, so the error it allows near the contact grows like sqrt(length).
  //   "max"   max_i |e_i w_i|: every unknown within its own tolerance.
  //   "block" the largest RMS over blocks of at most error_norm_block unknowns (each
  //           component's runs of one unknown kind, cut into nearly equal pieces): each
  //           unknown within sqrt(error_norm_block) of its tolerance, any block of them
  //           within it in the RMS, whatever the number of other unknowns; smoother than
  //           "max" where the moving load crosses element boundaries (far fewer error-test
  //           failures, measured: benchmarks/README.md).
  std::string error_norm = "block";
  Index error_norm_block = 64;
  // Fill-reducing ordering of KLU's factorization of the iteration matrix: "amd" (KLU's
  // default), "colamd", or "auto": the first factorization is made with both and the one
  // with fewer nonzeros in L + U is kept for the run (the cost of every solve). Measured:
  // the car's matrix 30 619 -> 26 057 with COLAMD; the busbar's banded one is AMD's.
  std::string klu_ordering = "auto";
  // The kinematic rows y_i' - y_j = 0 (differential rows whose Jacobian pattern is {i, j}:
  // the busbar's and the oscillator's positions against their velocities) eliminated from
  // Newton's linear systems before KLU, which then factors and solves the rest: for the
  // busbar the effective-stiffness form cj M + C + K / cj on the velocities. The same
  // solutions to round-off (tests/cpp/test_integrator.cpp). "auto": the run's first
  // reducible matrix is factored both ways and the cheaper solve kept (where the multibody
  // system dominates, the whole system's ordering can be the sparser); "on": always
  // eliminated (the whole system only where a pivot A_ii is 0); "off": never.
  std::string kinematic_elimination = "auto";
  double max_step = 0;      // s, 0 = no limit
  double initial_step = 0;  // s, 0 = IDA's estimate
  long max_steps = 50000;   // internal steps allowed between two output times
  int max_order = 5;
  double t0 = 0;
  double t_end = 1;
  double output_interval = 1e-3;    // used when output_times is empty
  std::vector<double> output_times;  // explicit output times (increasing, >= t0)
  bool static_equilibrium = true;    // solve F(t0, y, 0) = 0 first
  int static_max_iterations = 50;
  // converged when the weighted RMS norm of the Newton update (weights rtol |y| + atol) is
  // below this: a millionth of the dynamic error tolerance, well above round-off
  double static_tolerance = 1e-6;
  bool reinit_at_roots = true;       // restart IDA at contact switches (the residual has a kink)
  bool store_states = false;         // keep the full state vector at output times
  int max_nonlinear_iterations = 4;  // IDASetMaxNonlinIters (IDA's default 4)
  double nonlinear_convergence_coef = 0.33;  // IDASetNonlinConvCoef (IDA's default 0.33)
  double delta_cj_setup = 0.25;      // IDASetDeltaCjLSetup: relative cj change that triggers a
                                     // new Jacobian (IDA's default 0.25)
  // 0: every linear setup evaluates the Jacobian anew (IDA's own way). N > 0: a setup only
  // re-forms the iteration matrix dF/dy + cj dF/dy' for the new cj from the two partial
  // derivatives evaluated at most N steps before, unless Newton failed to converge since or
  // IDA restarted. The iteration matrix only steers Newton; the error test and Newton's
  // convergence test, which set the accuracy, are unchanged.
  int jacobian_reuse_steps = 0;
  // IDASetEtaFixedStepBounds' lower bound: the step is kept while the step-size ratio IDA
  // would choose lies in (step_hold_min, 2); below it the step shrinks (IDA's default 1: any
  // ratio below 1 shrinks the step by at least 10 %, a new cj and so a new linear setup).
  double step_hold_min = 1.0;
  // What sets the step: after every step, the unknown with the largest weighted local error
  // estimate |e_i| w_i of those in the error test is counted against its group
  // (Component::unknown_group), and the step against its order (SolverStats::step_groups,
  // order_steps). It reads IDA's estimates and changes nothing in the run; one pass over the
  // unknowns per step.
  bool step_report = false;
  std::vector<double> initial_state; // if set: the start state instead of the model's guess
                                     // (e.g. a steady state solved elsewhere)

  void validate() const;  // throws std::invalid_argument naming the option
};

struct SolverStats {
  long steps = 0, residual_evals = 0, jacobian_evals = 0, jacobian_fresh = 0, nonlinear_iterations = 0,
       nonlinear_failures = 0, error_test_failures = 0, linear_setups = 0, linear_solves = 0,
       klu_symbolic = 0, klu_numeric = 0, klu_pivoting = 0, root_returns = 0, reinits = 0, scheduled_events = 0, static_iterations = 0,
       event_restart_retries = 0;  // restarts after an event redone with the run's first step
  int last_order = 0;
  double last_step = 0;
  double wall_total = 0, wall_residual = 0, wall_jacobian = 0, wall_linear_setup = 0,
         wall_linear_solve = 0, wall_static = 0;
  Index n_unknowns = 0, jacobian_nnz = 0;
  Index lu_nnz = 0;  // nonzeros of KLU's L + U (last factorization): the cost of a solve
  Index eliminated_rows = 0;  // kinematic rows eliminated before KLU (0: the whole system)
  std::string klu_ordering;  // the ordering used: "amd" or "colamd"
  // SolverOptions::step_report: steps whose largest weighted local error estimate lay in each
  // unknown group (most first), and steps taken at each order (index = order; 0 unused)
  std::vector<std::pair<std::string, long>> step_groups;
  std::vector<long> order_steps;
};

struct Event {
  double t;
  std::string kind;       // e.g. contact_loss, contact_start
  std::string component;  // component name
};

struct Result {
  std::vector<double> t;
  std::vector<double> outputs;  // row-major, t.size() x output_info.size()
  std::vector<OutputInfo> output_info;
  std::vector<double> states;   // row-major, t.size() x n (if store_states)
  std::vector<double> y0;       // state after static equilibrium and consistent init
  std::vector<Event> events;
  SolverStats stats;
  std::string status = "ok";    // ok | failed | interrupted
  std::string message;
  double t_reached = 0;
};

// Called at each output time with (t, fraction done); return false to stop the run.
using ProgressFn = std::function<bool(double, double)>;

class Integrator {
 public:
  Integrator(Model& model, SolverOptions options);
  Result run(const ProgressFn& progress = nullptr);

  // Newton solve of F(t0, y, 0) = 0 starting from y (in place); returns iterations.
  // Throws std::runtime_error with the reason if it does not converge.
  int solve_static(double t0, std::vector<double>& y, SolverStats* stats = nullptr);

 private:
  Model& model_;
  SolverOptions opt_;
};

// Readable text for an IDA return code.
std::string ida_flag_message(int flag);

// One setup and solve of IDA's linear solver (KLU, SolverOptions::kinematic_elimination) on
// the CSC matrix given, for tests against an independent solve.
struct KluSolveCheck {
  bool ok = false;
  std::vector<double> x;
  Index eliminated_rows = 0;     // in the solve made
  Index eliminable_rows = 0;     // found in the pattern
  bool factored_whole = false;   // KLU factored the whole matrix (nothing eliminated)
  double reduced_cost = 0, whole_cost = 0;  // per solve (factor nonzeros and the
                                            // elimination's work); 0: not factored
};
KluSolveCheck klu_solve_once(Index n, const std::vector<Index>& colptr,
                             const std::vector<Index>& rowidx, const std::vector<double>& values,
                             const std::vector<double>& ids, const std::vector<double>& b,
                             const std::string& elimination);

}  // namespace pcsim
