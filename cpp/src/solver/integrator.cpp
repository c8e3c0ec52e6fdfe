#include "pcsim/solver/integrator.hpp"
#include "pcsim/solver/fast_nvector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

#include <ida/ida.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <klu.h>
#include <sunmatrix/sunmatrix_sparse.h>

namespace pcsim {

namespace {
using Clock = std::chrono::steady_clock;

// The tolerances of an unknown of `kind` (Component::unknown_kinds): its weight in IDA's
// error test is 1 / (kind_rtol |y_i| + kind_atol). With SolverOptions::atol_rotation set, an
// orientation parameter's (3) tolerance is atol_rotation alone, whatever its own size, and an
// angular velocity's (4) that times atol_rate: the same for every axis and body frame.
bool rotation_norm(int kind, const SolverOptions& opt) {
  return opt.atol_rotation > 0 && (kind == 3 || kind == 4);
}
double kind_rtol(int kind, const SolverOptions& opt) {
  return rotation_norm(kind, opt) ? 0.0 : opt.rtol;
}
double kind_atol(int kind, const SolverOptions& opt) {
  if (rotation_norm(kind, opt)) return kind == 3 ? opt.atol_rotation : opt.atol_rotation * opt.atol_rate;
  if (kind == 5) return opt.atol * opt.atol_rate_modal;
  return kind == 1 || kind == 4 ? opt.atol * opt.atol_rate
                                : (kind == 2 ? opt.atol_multiplier : opt.atol);
}

// Every unknown's absolute tolerance: its kind's, over its lever where it has one and
// SolverOptions::lever_tolerances is set.
std::vector<double> unknown_atols(const Model& model, const std::vector<int>& kinds,
                                  const SolverOptions& opt) {
  std::vector<double> a(kinds.size());
  for (size_t i = 0; i < kinds.size(); ++i) a[i] = kind_atol(kinds[i], opt);
  if (opt.lever_tolerances) {
    const std::vector<double> lever = model.unknown_levers();
    for (size_t i = 0; i < a.size(); ++i)
      if (lever[i] > 0) a[i] /= lever[i];
  }
  return a;
}

// The block norm's blocks follow the position / velocity / multiplier split only: an
// orientation (3) is position level, an angular rate (4) velocity level.
int block_kind(int kind) { return kind == 3 ? 0 : (kind == 4 || kind == 5 ? 1 : kind); }

// Flush-to-zero and denormals-are-zero for the duration of a run. A busbar's static deflection
// decays exponentially away from the load; kilometres away it reaches subnormal floats, whose
// arithmetic is ~100x slower on x86 (measured: a 10 km busbar ran 4x slower per step). Values
// below 2.2e-308 m carry no physics. The caller's floating-point mode is restored afterwards.
class FlushDenormals {
 public:
#if defined(__SSE2__)
  FlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040); }
  ~FlushDenormals() { _mm_setcsr(saved_); }

 private:
  unsigned saved_;
#endif
};
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// SolverOptions::step_report's tallies.
struct StepReport {
  std::vector<int> group;          // per unknown: its group, -1 if out of the error test
  std::vector<std::string> names;  // per group
  std::vector<long> count;         // per group
  std::vector<long> orders;        // per order
  const std::vector<double>* ids = nullptr;  // the run's differential ids
  N_Vector ele = nullptr, ewt = nullptr;
  long counted = 0;  // IDA's steps since its last (re)start already counted
  StepReport() = default;
  StepReport(const StepReport&) = delete;
  StepReport& operator=(const StepReport&) = delete;
  ~StepReport() {
    if (ele) N_VDestroy(ele);
    if (ewt) N_VDestroy(ewt);
  }
};

// Everything the C callbacks need.
struct RunContext {
  const Model* model = nullptr;
  SolverStats* stats = nullptr;
  std::string error;           // first exception / non-finite message
  std::string ida_message;     // last message from IDA's error handler
  const double* rtol = nullptr;  // per unknown
  const double* atol = nullptr;  // per unknown
  // Jacobian reuse (SolverOptions::jacobian_reuse_steps): dF/dy and dF/dy' of the last fresh
  // evaluation, and IDA's step and convergence-failure counts then
  void* ida = nullptr;
  int reuse_steps = 0;
  bool partials_valid = false;  // false after a restart: the residual may have switched
  long fresh_step = 0, fresh_ncf = 0, fresh_nni = 0;
  std::vector<double> dfdy, dfdyp;
  // The multipliers' Newton updates grow as 1 / h (index 2): below kMultiplierStep their
  // weights in IDA's error-weight vector (Newton's convergence test; they are out of the
  // error test) scale with the step, else a step cut short makes Newton fail at every smaller
  // step down to h ~ 1e-13 (car under the busbar window after a shift, measured).
  std::vector<Index> multipliers;  // algebraic unknowns of kind 2
  double* ewt = nullptr;           // IDA's own weight vector, as last filled
  double multiplier_scale = 1.0;   // applied to it now
  StepReport* report = nullptr;    // SolverOptions::step_report
};

// The unknown with the largest weighted local error estimate |e_i| w_i of IDA's last step
// among those in its error test (differential, ids != 0), and that value in `largest`; -1 if
// IDA gives no estimates. `ele` and `ewt` are work vectors.
Index largest_weighted_error(void* ida, N_Vector ele, N_Vector ewt, const std::vector<double>& ids,
                             double* largest) {
  *largest = -1;
  if (IDAGetEstLocalErrors(ida, ele) != IDA_SUCCESS || IDAGetErrWeights(ida, ewt) != IDA_SUCCESS)
    return -1;
  const double *e = N_VGetArrayPointer(ele), *w = N_VGetArrayPointer(ewt);
  Index worst = -1;
  for (size_t i = 0; i < ids.size(); ++i)
    if (ids[i] != 0.0 && std::abs(e[i]) * w[i] > *largest)
      *largest = std::abs(e[i]) * w[i], worst = static_cast<Index>(i);
  return worst;
}

// The step IDA completed last, unless counted already: against its order, and against the
// group of its largest weighted local error estimate, with the weights that step was tested
// with (IDA's weight vector before it is refilled for the next).
void report_step(RunContext* ctx) {
  StepReport& r = *ctx->report;
  long nst = 0;
  int order = 0;
  if (IDAGetNumSteps(ctx->ida, &nst) != IDA_SUCCESS || nst <= r.counted ||
      IDAGetLastOrder(ctx->ida, &order) != IDA_SUCCESS)
    return;
  double largest = 0;
  const Index worst = largest_weighted_error(ctx->ida, r.ele, r.ewt, *r.ids, &largest);
  if (worst < 0) return;
  const long steps = nst - r.counted;  // one, unless a step went by unseen
  r.count[r.group[worst]] += steps;
  if (order >= static_cast<int>(r.orders.size())) r.orders.resize(order + 1, 0);
  r.orders[order] += steps;
  r.counted = nst;
}

constexpr double kMultiplierStep = 1e-6;  // s
// A failure within this many steps of a scheduled event's restart is retried once from the
// event with the run's first step (see the solve loop).
constexpr long kEventRetrySteps = 20;
// Kept multibody partials are evaluated anew once the steps since their evaluation (at least
// kReuseNewtonMinSteps of them) took more than kReuseNewtonLimit Newton iterations each: with
// fresh ones the car takes 1.00-1.06 per step (benchmarks/bench_car_solver.py).
constexpr double kReuseNewtonLimit = 1.3;
constexpr long kReuseNewtonMinSteps = 10;
double multiplier_scale(double h) { return h > 0 ? std::min(1.0, h / kMultiplierStep) : 1.0; }

// IDA's error weights 1 / (rtol |y_i| + atol_i) in one pass (its own takes four)
int error_weights_cb(N_Vector y, N_Vector ewt, void* user) {
  auto* ctx = static_cast<RunContext*>(user);
  if (ctx->report) report_step(ctx);  // before ewt is refilled
  const sunindextype n = N_VGetLength(y);
  const double* yv = N_VGetArrayPointer(y);
  double* w = N_VGetArrayPointer(ewt);
  const double* rtol = ctx->rtol;
  const double* atol = ctx->atol;
  bool ok = true;
  for (sunindextype i = 0; i < n; ++i) {
    const double d = rtol[i] * std::abs(yv[i]) + atol[i];
    ok = ok && d > 0;
    w[i] = 1.0 / d;
  }
  if (!ctx->multipliers.empty()) {
    double h = 0;
    if (ctx->ida) IDAGetCurrentStep(ctx->ida, &h);
    ctx->ewt = w;
    ctx->multiplier_scale = multiplier_scale(std::abs(h));
    if (ctx->multiplier_scale != 1.0)
      for (Index i : ctx->multipliers) w[i] *= ctx->multiplier_scale;
  }
  return ok ? 0 : -1;
}

// Fills the CSC structure of a SUNDIALS sparse matrix from the model's pattern.
void copy_pattern(const CscPattern& p, SUNMatrix A) {
  sunindextype* cp = SUNSparseMatrix_IndexPointers(A);
  sunindextype* ri = SUNSparseMatrix_IndexValues(A);
  std::memcpy(cp, p.colptr().data(), sizeof(sunindextype) * (p.n() + 1));
  std::memcpy(ri, p.rowidx().data(), sizeof(sunindextype) * p.nnz());
}

// Names the first non-finite entry of v (unknown index -> owning component).
bool check_finite(const Model& m, const double* v, Index n, const char* what, double t,
                  std::string& error) {
  for (Index i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) {
      if (error.empty()) {
        const Component* c = m.owner(i);
        error = std::string("non-finite ") + what + " at t = " + num(t) + " s in row " +
                std::to_string(i) + (c ? " (component '" + c->name() + "')" : "");
      }
      return false;
    }
  return true;
}

int residual_cb(realtype t, N_Vector y, N_Vector yp, N_Vector r, void* user) {
  auto* ctx = static_cast<RunContext*>(user);
  const auto t0 = Clock::now();
  int flag = 0;
  try {
    ctx->model->residual(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), N_VGetArrayPointer(r));
    if (!check_finite(*ctx->model, N_VGetArrayPointer(r), ctx->model->size(), "residual", t,
                      ctx->error))
      flag = 1;  // recoverable: IDA retries with a smaller step
  } catch (const std::exception& e) {
    if (ctx->error.empty()) ctx->error = std::string("residual failed: ") + e.what();
    flag = -1;
  }
  ctx->stats->wall_residual += seconds_since(t0);
  return flag;
}

int jacobian_cb(realtype t, realtype cj, N_Vector y, N_Vector yp, N_Vector, SUNMatrix J,
                void* user, N_Vector, N_Vector, N_Vector) {
  auto* ctx = static_cast<RunContext*>(user);
  const auto t0 = Clock::now();
  int flag = 0;
  if (ctx->ewt && cj > 0) {  // a new step size since the weights were filled
    const double scale = multiplier_scale(1.0 / cj);
    if (scale != ctx->multiplier_scale) {
      for (Index i : ctx->multipliers) ctx->ewt[i] *= scale / ctx->multiplier_scale;
      ctx->multiplier_scale = scale;
    }
  }
  try {
    // IDA zeroes a sparse matrix (index pointers included) before each Jacobian call.
    copy_pattern(ctx->model->pattern(), J);
    double* values = SUNSparseMatrix_Data(J);
    const Index nnz = ctx->model->pattern().nnz();
    if (ctx->reuse_steps <= 0) {
      ctx->model->jacobian(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), cj, values);
      ctx->stats->jacobian_fresh++;
    } else {
      long nst = 0, ncf = 0, nni = 0;
      IDAGetNumSteps(ctx->ida, &nst);
      IDAGetNumNonlinSolvConvFails(ctx->ida, &ncf);
      IDAGetNumNonlinSolvIters(ctx->ida, &nni);
      // Kept partials slow Newton down before they make it fail: where the mechanism's
      // Jacobian changes along the run (a crank turning), evaluate them anew once the steps
      // since the last evaluation took kReuseNewtonLimit iterations each on average.
      const long since = nst - ctx->fresh_step;
      const bool newton_slowed =
          since >= kReuseNewtonMinSteps &&
          static_cast<double>(nni - ctx->fresh_nni) > kReuseNewtonLimit * static_cast<double>(since);
      if (!ctx->partials_valid || ncf != ctx->fresh_ncf || since >= ctx->reuse_steps ||
          newton_slowed) {
        // the iteration matrix is affine in cj: its values at cj = 0 and 1 are the partials
        ctx->dfdy.resize(nnz);
        ctx->dfdyp.resize(nnz);
        ctx->model->jacobian(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), 0.0,
                             ctx->dfdy.data());
        ctx->model->jacobian(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), 1.0,
                             ctx->dfdyp.data());
        for (Index k = 0; k < nnz; ++k) ctx->dfdyp[k] -= ctx->dfdy[k];
        ctx->partials_valid = true;
        ctx->fresh_step = nst;
        ctx->fresh_ncf = ncf;
        ctx->fresh_nni = nni;
        ctx->stats->jacobian_fresh++;
      }
      for (Index k = 0; k < nnz; ++k) values[k] = ctx->dfdy[k] + cj * ctx->dfdyp[k];
    }
    if (!check_finite(*ctx->model, values, nnz, "Jacobian entry", t, ctx->error)) {
      ctx->partials_valid = false;
      flag = 1;
    }
  } catch (const std::exception& e) {
    if (ctx->error.empty()) ctx->error = std::string("Jacobian failed: ") + e.what();
    flag = -1;
  }
  ctx->stats->wall_jacobian += seconds_since(t0);
  return flag;
}

int roots_cb(realtype t, N_Vector y, N_Vector yp, realtype* g, void* user) {
  auto* ctx = static_cast<RunContext*>(user);
  try {
    ctx->model->roots(t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), g);
  } catch (const std::exception& e) {
    if (ctx->error.empty()) ctx->error = std::string("root function failed: ") + e.what();
    return -1;
  }
  return 0;
}

void error_cb(int code, const char* module, const char* function, char* msg, void* user) {
  auto* ctx = static_cast<RunContext*>(user);
  if (code < 0)
    ctx->ida_message = std::string(module ? module : "") + "/" + (function ? function : "") +
                       ": " + (msg ? msg : "");
}

// One matrix pattern's KLU analysis and factors.
struct KluFactor {
  klu_l_symbolic* symbolic = nullptr;
  klu_l_numeric* numeric = nullptr;
};

// Rows i whose pattern is {i, j}, A_ii dy_i + A_ij dy_j = b_i: the kinematic rows y_i' - y_j = 0
// of the busbar's and the oscillator's positions against their velocities (dy_i = (b_i -
// A_ij dy_j) / A_ii, A_ii = cj). Their unknowns are eliminated before KLU, which factors the
// remaining unknowns only: for the busbar the effective-stiffness form cj M + C + K / cj on
// the velocities, half the unknowns and under half the factors' nonzeros of the first-order
// system, solved the same to round-off.
struct Elimination {
  std::vector<SuiteSparse_long> row, partner, diag, off;  // per elimination e: i, j, A's
                                                          // positions of A_ii and A_ij
  std::vector<SuiteSparse_long> keep;  // reduced index -> full index
  std::vector<SuiteSparse_long> rp, ri;  // the reduced matrix R (CSC)
  std::vector<double> rx;
  std::vector<SuiteSparse_long> slot;  // per entry of A: its place in rx (-1: an eliminated row)
  std::vector<SuiteSparse_long> col_e;  // per column of A: its e if eliminated, else -1
  // entries A_ki of the kept rows k in eliminated columns i = row[e]: R's right-hand side
  // gets -A_ki b_i / A_ii; of those, the nonzero ones at the last setup (the contact's row
  // holds every busbar dof it may visit, four of them nonzero at a time)
  std::vector<SuiteSparse_long> coupling_row, coupling_e;
  std::vector<SuiteSparse_long> nz_row, nz_e;
  std::vector<double> nz_value;        // A_ki / A_ii
  std::vector<double> inv_a, ratio;    // per e: 1 / A_ii, A_ij / A_ii
  std::vector<double> rhs, b_row;      // work
  bool empty() const { return row.empty(); }
};

// KLU as IDA's linear solver: the symbolic analysis once per run, then numeric refactorization
// with the pivot order kept. SUNDIALS' own KLU module re-runs the full numeric factorization
// (new pivots, fresh memory) whenever KLU's cheap diagonal-ratio estimate of rcond falls below
// uround^(2/3), which happens on every setup for these systems (kinematic rows of order 1 next
// to stiffness rows of order 1e8) and made it the largest cost. Here the pivots are renewed
// only when the refactorization's reciprocal pivot growth shows them to be unstable.
struct Klu {
  klu_l_common common;
  KluFactor reduced, whole;  // of R (kinematic rows eliminated) and of A itself
  bool analysed = false;
  int elimination = 2;       // SolverOptions::kinematic_elimination: 0 off, 1 on, 2 auto
  std::vector<char> differential;  // per unknown: its row holds its derivative (A_ii = cj ...)
  Elimination elim;
  bool use_whole = false;    // the last setup factored A itself (no rows, or an A_ii of 0)
  bool decided = false;      // reduced or whole chosen for the run (at the first reduced setup)
  Index eliminable_rows = 0;
  double reduced_cost = 0, whole_cost = 0;  // per solve, when decided
  SolverStats* stats = nullptr;
  long last_flag = 0;
  std::string ordering = "auto";  // SolverOptions::klu_ordering
};

// The eliminable rows of A's pattern (see Elimination), and R's pattern.
void build_elimination(Elimination& el, SuiteSparse_long n, const SuiteSparse_long* ptr,
                       const SuiteSparse_long* idx, const std::vector<char>& differential) {
  std::vector<SuiteSparse_long> count(n, 0), other(n, -1), diag_pos(n, -1), other_pos(n, -1);
  for (SuiteSparse_long c = 0; c < n; ++c)
    for (SuiteSparse_long k = ptr[c]; k < ptr[c + 1]; ++k) {
      const SuiteSparse_long r = idx[k];
      count[r]++;
      if (r == c) diag_pos[r] = k;
      else other[r] = c, other_pos[r] = k;
    }
  std::vector<char> candidate(n, 0), is_partner(n, 0);
  for (SuiteSparse_long i = 0; i < n; ++i)
    if (differential[i] && count[i] == 2 && diag_pos[i] >= 0 && other[i] >= 0)
      candidate[i] = 1, is_partner[other[i]] = 1;
  std::vector<SuiteSparse_long> e_of(n, -1), red_of(n, -1);
  for (SuiteSparse_long i = 0; i < n; ++i)
    if (candidate[i] && !is_partner[i]) {  // its partner is kept: a partner is never eliminated
      e_of[i] = static_cast<SuiteSparse_long>(el.row.size());
      el.row.push_back(i), el.partner.push_back(other[i]);
      el.diag.push_back(diag_pos[i]), el.off.push_back(other_pos[i]);
    }
  if (el.empty()) return;
  for (SuiteSparse_long i = 0; i < n; ++i)
    if (e_of[i] < 0) red_of[i] = static_cast<SuiteSparse_long>(el.keep.size()), el.keep.push_back(i);
  const SuiteSparse_long m = static_cast<SuiteSparse_long>(el.keep.size());
  // R's column of kept column c: A's kept rows of column c and of the eliminated columns
  // whose partner is c
  std::vector<std::vector<SuiteSparse_long>> cols(m);
  auto target = [&](SuiteSparse_long c) { return e_of[c] < 0 ? red_of[c] : red_of[el.partner[e_of[c]]]; };
  for (SuiteSparse_long c = 0; c < n; ++c)
    for (SuiteSparse_long k = ptr[c]; k < ptr[c + 1]; ++k)
      if (e_of[idx[k]] < 0) cols[target(c)].push_back(red_of[idx[k]]);
  el.rp.assign(m + 1, 0);
  for (SuiteSparse_long c = 0; c < m; ++c) {
    auto& v = cols[c];
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    el.rp[c + 1] = el.rp[c] + static_cast<SuiteSparse_long>(v.size());
    el.ri.insert(el.ri.end(), v.begin(), v.end());
  }
  el.rx.assign(el.ri.size(), 0.0);
  el.slot.assign(ptr[n], -1);
  el.col_e = e_of;
  for (SuiteSparse_long c = 0; c < n; ++c)
    for (SuiteSparse_long k = ptr[c]; k < ptr[c + 1]; ++k) {
      const SuiteSparse_long r = idx[k];
      if (e_of[r] >= 0) continue;
      const SuiteSparse_long t = target(c);
      const auto first = el.ri.begin() + el.rp[t], last = el.ri.begin() + el.rp[t + 1];
      el.slot[k] = std::lower_bound(first, last, red_of[r]) - el.ri.begin();
      if (e_of[c] >= 0) el.coupling_row.push_back(red_of[r]), el.coupling_e.push_back(e_of[c]);
    }
  el.inv_a.assign(el.row.size(), 0.0), el.ratio.assign(el.row.size(), 0.0);
  el.rhs.assign(m, 0.0), el.b_row.assign(el.row.size(), 0.0);
}

// R's values from A's: false if an eliminated row's pivot A_ii is 0 or not finite.
bool fill_reduced(Elimination& el, const SuiteSparse_long* ptr, const double* val) {
  for (size_t e = 0; e < el.row.size(); ++e) {
    const double a = val[el.diag[e]];
    if (!(a != 0.0) || !std::isfinite(a)) return false;
    el.inv_a[e] = 1.0 / a;
    el.ratio[e] = val[el.off[e]] / a;
  }
  std::fill(el.rx.begin(), el.rx.end(), 0.0);
  el.nz_row.clear(), el.nz_e.clear(), el.nz_value.clear();
  size_t q = 0;
  const auto n = static_cast<SuiteSparse_long>(el.col_e.size());
  for (SuiteSparse_long c = 0; c < n; ++c) {
    const SuiteSparse_long e = el.col_e[c];
    for (SuiteSparse_long k = ptr[c]; k < ptr[c + 1]; ++k) {
      const SuiteSparse_long sl = el.slot[k];
      if (sl < 0) continue;
      if (e < 0) {
        el.rx[sl] += val[k];
      } else {  // A_ki dy_i = A_ki (b_i - A_ij dy_j) / A_ii
        el.rx[sl] -= val[k] * el.ratio[e];
        if (val[k] != 0.0) {
          el.nz_row.push_back(el.coupling_row[q]), el.nz_e.push_back(e);
          el.nz_value.push_back(val[k] * el.inv_a[e]);
        }
        ++q;
      }
    }
  }
  return true;
}

// The symbolic analysis of a run's first matrix, with its first numeric factorization in
// `numeric`: by AMD or COLAMD as `ordering` says, or for "auto" by both, keeping the one
// whose factors have fewer nonzeros.
klu_l_symbolic* first_analysis(Klu* k, SuiteSparse_long n, SuiteSparse_long* ptr,
                               SuiteSparse_long* idx, double* val, klu_l_numeric** numeric) {
  struct Candidate {
    klu_l_symbolic* symbolic = nullptr;
    klu_l_numeric* numeric = nullptr;
    double nnz = 0;
  };
  std::vector<std::pair<int, const char*>> tried;
  if (k->ordering != "colamd") tried.push_back({0, "amd"});
  if (k->ordering != "amd") tried.push_back({1, "colamd"});
  Candidate best;
  const char* best_name = "";
  for (const auto& [ordering, name] : tried) {
    k->common.ordering = ordering;
    Candidate c;
    c.symbolic = klu_l_analyze(n, ptr, idx, &k->common);
    if (!c.symbolic) continue;
    c.numeric = klu_l_factor(ptr, idx, val, c.symbolic, &k->common);
    c.nnz = c.numeric ? static_cast<double>(c.numeric->lnz + c.numeric->unz) : HUGE_VAL;
    if (!best.symbolic || c.nnz < best.nnz) {
      std::swap(best, c);
      best_name = name;
    }
    if (c.numeric) klu_l_free_numeric(&c.numeric, &k->common);
    if (c.symbolic) klu_l_free_symbolic(&c.symbolic, &k->common);
  }
  k->common.ordering = 0;
  k->stats->klu_ordering = best_name;
  // counted as one analysis and one factorization (the trial of the other ordering is part
  // of choosing it, a few ms once per run)
  if (best.symbolic) k->stats->klu_symbolic++;
  if (best.numeric) k->stats->klu_pivoting++, k->stats->klu_numeric++;
  *numeric = best.numeric;
  return best.symbolic;
}
constexpr double kMinPivotGrowth = 1e-10;  // reciprocal pivot growth that triggers new pivots
Klu* klu_of(SUNLinearSolver S) { return static_cast<Klu*>(S->content); }
SUNLinearSolver_Type klu_type(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID klu_id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int klu_init(SUNLinearSolver) { return SUNLS_SUCCESS; }
void release(Klu* k, KluFactor& f) {
  if (f.numeric) klu_l_free_numeric(&f.numeric, &k->common);
  if (f.symbolic) klu_l_free_symbolic(&f.symbolic, &k->common);
}
// Factors one matrix: its analysis the first time, then refactorization with the pivots kept.
int klu_factor(Klu* k, KluFactor& f, SuiteSparse_long n, SuiteSparse_long* ptr,
               SuiteSparse_long* idx, double* val) {
  if (!f.symbolic) {
    if (f.numeric) klu_l_free_numeric(&f.numeric, &k->common);
    f.symbolic = first_analysis(k, n, ptr, idx, val, &f.numeric);
    if (!f.symbolic) return SUNLS_PACKAGE_FAIL_UNREC;
    if (f.numeric) {
      k->stats->lu_nnz = f.numeric->lnz + f.numeric->unz;
      return SUNLS_SUCCESS;
    }
  }
  bool ok = false;
  if (f.numeric) {
    ok = klu_l_refactor(ptr, idx, val, f.symbolic, f.numeric, &k->common) &&
         klu_l_rgrowth(ptr, idx, val, f.symbolic, f.numeric, &k->common) &&
         k->common.rgrowth >= kMinPivotGrowth;
  }
  int flag = SUNLS_SUCCESS;
  if (!ok) {
    if (f.numeric) klu_l_free_numeric(&f.numeric, &k->common);
    f.numeric = klu_l_factor(ptr, idx, val, f.symbolic, &k->common);
    k->stats->klu_pivoting++;
    // singular: IDA may recover with another step size (another cj)
    if (!f.numeric) flag = SUNLS_PACKAGE_FAIL_REC;
  }
  k->stats->klu_numeric++;
  if (f.numeric) k->stats->lu_nnz = f.numeric->lnz + f.numeric->unz;
  return flag;
}
// What a solve costs, in factor nonzeros: KLU's triangular solves, plus the elimination's
// own passes (the coupling's entries, structural: the first matrix, made for the consistent
// initial values, has none of the stiffness's, the gather and the back substitution) at
// half that each. Measured per solve, whole against reduced (one core): car on 1 km 162 against
// 139 us, on 100 m 23.9 against 21.4 us, the oscillator's window 22.1 against 19.1 us, a
// car on 40 m 13.2 (whole, COLAMD) against 15.2 us; the weight picks the faster in each.
constexpr double kEliminationEntryCost = 0.5;
double solve_cost(const KluFactor& f, const Elimination* el) {
  if (!f.numeric) return HUGE_VAL;
  double c = static_cast<double>(f.numeric->lnz + f.numeric->unz);
  if (el)
    c += kEliminationEntryCost *
         static_cast<double>(el->coupling_row.size() + el->keep.size() + 2 * el->row.size());
  return c;
}
int klu_setup(SUNLinearSolver S, SUNMatrix A) {
  Klu* k = klu_of(S);
  const auto t0 = Clock::now();
  const auto n = static_cast<SuiteSparse_long>(SUNSparseMatrix_Columns(A));
  auto* ptr = reinterpret_cast<SuiteSparse_long*>(SUNSparseMatrix_IndexPointers(A));
  auto* idx = reinterpret_cast<SuiteSparse_long*>(SUNSparseMatrix_IndexValues(A));
  double* val = SUNSparseMatrix_Data(A);
  if (!k->analysed) {
    if (k->elimination > 0 && static_cast<SuiteSparse_long>(k->differential.size()) == n)
      build_elimination(k->elim, n, ptr, idx, k->differential);
    k->eliminable_rows = static_cast<Index>(k->elim.row.size());
    k->analysed = true;
  }
  Elimination& el = k->elim;
  const auto m = static_cast<SuiteSparse_long>(el.keep.size());
  k->use_whole = el.empty() || !fill_reduced(el, ptr, val);
  int flag = SUNLS_SUCCESS;
  if (!k->use_whole && !k->decided) {
    // The first matrix that can be reduced: factor it both ways and keep the cheaper solve
    // for the run (where the multibody system dominates, the whole system's ordering can
    // be sparser than the reduced one's: measured on a 40 m car, 19 763 against 22 438).
    // One set of factors and the elimination's arrays at a time (peak memory): the reduced
    // system is set up again if it is kept. Counted as one analysis and factorization.
    SolverStats& st = *k->stats;
    const long symbolic = st.klu_symbolic, numeric = st.klu_numeric, pivoting = st.klu_pivoting;
    flag = klu_factor(k, k->reduced, m, el.rp.data(), el.ri.data(), el.rx.data());
    const std::string reduced_ordering = st.klu_ordering;
    k->reduced_cost = solve_cost(k->reduced, &el);
    k->decided = true;
    bool keep_reduced = flag == SUNLS_SUCCESS;
    if (keep_reduced && k->elimination == 2) {  // "auto"
      release(k, k->reduced), release(k, k->whole);
      el = Elimination{};
      const int whole_flag = klu_factor(k, k->whole, n, ptr, idx, val);
      k->whole_cost = solve_cost(k->whole, nullptr);
      keep_reduced = whole_flag != SUNLS_SUCCESS || k->reduced_cost <= k->whole_cost;
      if (keep_reduced) {
        release(k, k->whole);
        build_elimination(el, n, ptr, idx, k->differential);
        fill_reduced(el, ptr, val);
        const std::string ordering = k->ordering;
        k->ordering = reduced_ordering;  // as chosen for it above
        flag = klu_factor(k, k->reduced, m, el.rp.data(), el.ri.data(), el.rx.data());
        k->ordering = ordering;
      } else {
        flag = whole_flag;
      }
    }
    if (!keep_reduced) {
      release(k, k->reduced);
      el = Elimination{};  // the whole system for the rest of the run
      k->use_whole = true;
      if (!k->whole.numeric) flag = klu_factor(k, k->whole, n, ptr, idx, val);
    }
    st.klu_symbolic = symbolic + 1, st.klu_numeric = numeric + 1, st.klu_pivoting = pivoting + 1;
    const KluFactor& f = keep_reduced ? k->reduced : k->whole;
    if (f.numeric) st.lu_nnz = f.numeric->lnz + f.numeric->unz;
  } else if (k->use_whole) {
    flag = klu_factor(k, k->whole, n, ptr, idx, val);
  } else {
    flag = klu_factor(k, k->reduced, m, el.rp.data(), el.ri.data(), el.rx.data());
  }
  k->stats->eliminated_rows = k->use_whole ? 0 : static_cast<Index>(el.row.size());
  k->last_flag = flag;
  k->stats->wall_linear_setup += seconds_since(t0);
  return flag;
}
int klu_solve(SUNLinearSolver S, SUNMatrix A, N_Vector x, N_Vector b, realtype) {
  Klu* k = klu_of(S);
  const auto t0 = Clock::now();
  const auto n = static_cast<SuiteSparse_long>(SUNSparseMatrix_Columns(A));
  bool ok = false;
  if (k->use_whole) {
    N_VScale(1.0, b, x);
    ok = k->whole.numeric && klu_l_solve(k->whole.symbolic, k->whole.numeric, n, 1,
                                         N_VGetArrayPointer(x), &k->common);
  } else if (k->reduced.numeric) {
    Elimination& el = k->elim;
    const double* bv = N_VGetArrayPointer(b);
    for (size_t r = 0; r < el.keep.size(); ++r) el.rhs[r] = bv[el.keep[r]];
    for (size_t e = 0; e < el.row.size(); ++e) el.b_row[e] = bv[el.row[e]];
    for (size_t q = 0; q < el.nz_value.size(); ++q)
      el.rhs[el.nz_row[q]] -= el.nz_value[q] * el.b_row[el.nz_e[q]];
    const auto m = static_cast<SuiteSparse_long>(el.keep.size());
    ok = klu_l_solve(k->reduced.symbolic, k->reduced.numeric, m, 1, el.rhs.data(), &k->common);
    double* xv = N_VGetArrayPointer(x);
    for (size_t r = 0; r < el.keep.size(); ++r) xv[el.keep[r]] = el.rhs[r];
    for (size_t e = 0; e < el.row.size(); ++e)
      xv[el.row[e]] = el.inv_a[e] * el.b_row[e] - el.ratio[e] * xv[el.partner[e]];
  }
  k->stats->linear_solves++;
  k->stats->wall_linear_solve += seconds_since(t0);
  k->last_flag = ok ? SUNLS_SUCCESS : SUNLS_PACKAGE_FAIL_REC;
  return k->last_flag;
}
sunindextype klu_lastflag(SUNLinearSolver S) { return klu_of(S)->last_flag; }
int klu_free(SUNLinearSolver S) {
  if (!S) return 0;
  if (Klu* k = klu_of(S)) {
    release(k, k->reduced), release(k, k->whole);
    delete k;
    S->content = nullptr;
  }
  SUNLinSolFreeEmpty(S);
  return 0;
}

SUNLinearSolver make_klu(SUNContext ctx, SolverStats* stats, const std::string& ordering,
                         const std::string& elimination, const std::vector<double>& ids) {
  SUNLinearSolver S = SUNLinSolNewEmpty(ctx);
  if (!S) throw std::runtime_error("could not create the KLU linear solver");
  S->ops->gettype = klu_type;
  S->ops->getid = klu_id;
  S->ops->initialize = klu_init;
  S->ops->setup = klu_setup;
  S->ops->solve = klu_solve;
  S->ops->lastflag = klu_lastflag;
  S->ops->free = klu_free;
  auto* k = new Klu;
  klu_l_defaults(&k->common);
  k->stats = stats;
  k->ordering = ordering;
  k->elimination = elimination == "off" ? 0 : elimination == "on" ? 1 : 2;
  for (double v : ids) k->differential.push_back(v != 0.0);
  S->content = k;
  return S;
}

// RAII owners for the SUNDIALS objects of one run.
struct Sundials {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr, yp = nullptr, id = nullptr, atol = nullptr;
  std::vector<double> rtol;  // per unknown (kind_rtol), beside atol
  SUNMatrix A = nullptr;
  SUNLinearSolver ls = nullptr;
  void* ida = nullptr;
  ~Sundials() {
    if (ida) IDAFree(&ida);
    if (ls) SUNLinSolFree(ls);
    if (A) SUNMatDestroy(A);
    if (id) N_VDestroy(id);
    if (atol) N_VDestroy(atol);
    if (yp) N_VDestroy(yp);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

void check(int flag, const char* call) {
  if (flag < 0) throw std::runtime_error(std::string(call) + " failed: " + ida_flag_message(flag));
}

double wrms(const std::vector<double>& v, const std::vector<double>& ref, double rtol,
            double atol) {
  double s = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const double w = rtol * std::abs(ref[i]) + atol;
    s += (v[i] / w) * (v[i] / w);
  }
  return std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace

KluSolveCheck klu_solve_once(Index n, const std::vector<Index>& colptr,
                             const std::vector<Index>& rowidx, const std::vector<double>& values,
                             const std::vector<double>& ids, const std::vector<double>& b,
                             const std::string& elimination) {
  SolverStats st;
  SUNContext ctx = nullptr;
  if (SUNContext_Create(nullptr, &ctx) != 0) throw std::runtime_error("SUNContext_Create failed");
  SUNMatrix A = SUNSparseMatrix(n, n, static_cast<sunindextype>(values.size()), CSC_MAT, ctx);
  for (Index c = 0; c <= n; ++c) SUNSparseMatrix_IndexPointers(A)[c] = colptr[c];
  for (size_t k = 0; k < values.size(); ++k) {
    SUNSparseMatrix_IndexValues(A)[k] = rowidx[k];
    SUNSparseMatrix_Data(A)[k] = values[k];
  }
  N_Vector x = N_VNew_Serial(n, ctx), rhs = N_VNew_Serial(n, ctx);
  std::copy(b.begin(), b.end(), N_VGetArrayPointer(rhs));
  SUNLinearSolver ls = make_klu(ctx, &st, "auto", elimination, ids);
  KluSolveCheck out;
  out.ok = SUNLinSolSetup(ls, A) == 0 && SUNLinSolSolve(ls, A, x, rhs, 0.0) == 0;
  out.x.assign(N_VGetArrayPointer(x), N_VGetArrayPointer(x) + n);
  out.eliminated_rows = st.eliminated_rows;
  out.eliminable_rows = klu_of(ls)->eliminable_rows;
  out.factored_whole = klu_of(ls)->use_whole;
  out.reduced_cost = klu_of(ls)->reduced_cost;
  out.whole_cost = klu_of(ls)->whole_cost;
  SUNLinSolFree(ls);
  N_VDestroy(x), N_VDestroy(rhs);
  SUNMatDestroy(A);
  SUNContext_Free(&ctx);
  return out;
}

std::string ida_flag_message(int flag) {
  switch (flag) {
    case IDA_SUCCESS: return "success";
    case IDA_TSTOP_RETURN: return "reached the stop time";
    case IDA_ROOT_RETURN: return "found a root";
    case IDA_TOO_MUCH_WORK:
      return "too many internal steps before the next output time (raise solver.max_steps, "
             "or check for a very stiff or chattering model)";
    case IDA_TOO_MUCH_ACC: return "the requested accuracy cannot be reached (raise solver.rtol/atol)";
    case IDA_ERR_FAIL:
      return "repeated error-test failures (the solution is not smooth here: check parameters, "
             "or lower solver.max_step)";
    case IDA_CONV_FAIL:
      return "the Newton iteration did not converge repeatedly (check the Jacobian, stiffness "
             "values, or lower solver.max_step)";
    case IDA_LINIT_FAIL: return "the linear solver could not be initialised";
    case IDA_LSETUP_FAIL:
      return "the KLU factorization failed (singular Jacobian: a body or dof without stiffness "
             "or mass?)";
    case IDA_LSOLVE_FAIL: return "the KLU solve failed";
    case IDA_RES_FAIL: return "the residual failed unrecoverably";
    case IDA_REP_RES_ERR: return "the residual failed repeatedly (non-finite values)";
    case IDA_RTFUNC_FAIL: return "the root function failed";
    case IDA_CONSTR_FAIL: return "an inequality constraint could not be met";
    case IDA_FIRST_RES_FAIL: return "the first residual evaluation failed";
    case IDA_LINESEARCH_FAIL: return "the line search of the initial-condition solver failed";
    case IDA_NO_RECOVERY: return "the initial-condition solver could not recover from a residual error";
    case IDA_MEM_NULL: return "no IDA memory";
    case IDA_MEM_FAIL: return "out of memory";
    case IDA_ILL_INPUT: return "illegal input to IDA";
    case IDA_BAD_T: return "output time outside the integrated interval";
    default: return "IDA return code " + std::to_string(flag);
  }
}

void SolverOptions::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("solver.") + name + ": must be a finite value > 0, got " + num(v));
  };
  auto nonneg = [](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("solver.") + name + ": must be a finite value >= 0, got " + num(v));
  };
  positive(rtol, "rtol");
  positive(atol, "atol");
  positive(atol_rate, "atol_rate");
  positive(atol_rate_modal, "atol_rate_modal");
  positive(atol_multiplier, "atol_multiplier");
  nonneg(atol_rotation, "atol_rotation");
  if (error_norm != "max" && error_norm != "rms" && error_norm != "block")
    throw std::invalid_argument("solver.error_norm: must be 'max', 'block' or 'rms', got '" +
                                error_norm + "'");
  if (error_norm_block < 1) throw std::invalid_argument("solver.error_norm_block: must be >= 1");
  if (kinematic_elimination != "auto" && kinematic_elimination != "on" &&
      kinematic_elimination != "off")
    throw std::invalid_argument("solver.kinematic_elimination: must be 'auto', 'on' or 'off', got '" +
                                kinematic_elimination + "'");
  if (klu_ordering != "auto" && klu_ordering != "amd" && klu_ordering != "colamd")
    throw std::invalid_argument("solver.klu_ordering: must be 'auto', 'amd' or 'colamd', got '" +
                                klu_ordering + "'");
  nonneg(max_step, "max_step");
  nonneg(initial_step, "initial_step");
  if (max_steps < 1) throw std::invalid_argument("solver.max_steps: must be >= 1");
  if (max_order < 1 || max_order > 5) throw std::invalid_argument("solver.max_order: must be in 1..5");
  if (max_nonlinear_iterations < 1)
    throw std::invalid_argument("solver.max_nonlinear_iterations: must be >= 1");
  if (!(nonlinear_convergence_coef > 0) || !std::isfinite(nonlinear_convergence_coef))
    throw std::invalid_argument("solver.nonlinear_convergence_coef: must be > 0");
  if (jacobian_reuse_steps < 0)
    throw std::invalid_argument("solver.jacobian_reuse_steps: must be >= 0");
  if (!(step_hold_min > 0 && step_hold_min <= 1))
    throw std::invalid_argument("solver.step_hold_min: must be in (0, 1], got " + num(step_hold_min));
  if (!(delta_cj_setup >= 0 && delta_cj_setup < 1))
    throw std::invalid_argument("solver.delta_cj_setup: must be in [0, 1)");
  if (!std::isfinite(t0)) throw std::invalid_argument("solver.t0: must be finite");
  if (output_times.empty()) {
    if (!(t_end > t0) || !std::isfinite(t_end))
      throw std::invalid_argument("simulation.t_end: must be > t0 = " + num(t0) + " s, got " + num(t_end));
    positive(output_interval, "output_interval");
    if ((t_end - t0) / output_interval > 5e7)
      throw std::invalid_argument("simulation.output_interval: more than 5e7 output samples requested");
  } else {
    double prev = t0;
    for (double tt : output_times) {
      if (!std::isfinite(tt) || tt < prev)
        throw std::invalid_argument("output_times: must be finite, increasing and >= t0");
      prev = tt;
    }
  }
  if (static_max_iterations < 1) throw std::invalid_argument("solver.static_max_iterations: must be >= 1");
  positive(static_tolerance, "static_tolerance");
}

Integrator::Integrator(Model& model, SolverOptions options) : model_(model), opt_(std::move(options)) {
  opt_.validate();
  if (!model_.finalized()) model_.finalize();
}

namespace {
// KLU on the static matrix dF/dy's own pattern: the run's pattern also holds the entries only
// dF/dy' fills (the kinematic rows' displacement columns, the masses), zeros at cj = 0 that
// KLU's partial pivoting then steps around, with fill that grew with the contact's distance
// from the busbar's start (car on 1 km, strip at 500 m: 1.8 s per Newton iteration, 0.01 s
// at the start).
struct StaticLu {
  klu_l_common common;
  klu_l_symbolic* symbolic = nullptr;
  klu_l_numeric* numeric = nullptr;
  std::vector<SuiteSparse_long> p, i, p_old, i_old;
  std::vector<double> x;
  StaticLu() { klu_l_defaults(&common); }
  ~StaticLu() {
    if (numeric) klu_l_free_numeric(&numeric, &common);
    if (symbolic) klu_l_free_symbolic(&symbolic, &common);
  }
  bool factor(SUNMatrix A) {
    const auto n = static_cast<SuiteSparse_long>(SUNSparseMatrix_Columns(A));
    const sunindextype *ptr = SUNSparseMatrix_IndexPointers(A), *idx = SUNSparseMatrix_IndexValues(A);
    const double* val = SUNSparseMatrix_Data(A);
    p.assign(1, 0), i.clear(), x.clear();
    for (SuiteSparse_long c = 0; c < n; ++c) {
      for (sunindextype k = ptr[c]; k < ptr[c + 1]; ++k)
        if (val[k] != 0.0) i.push_back(idx[k]), x.push_back(val[k]);
      p.push_back(static_cast<SuiteSparse_long>(i.size()));
    }
    if (!symbolic || p != p_old || i != i_old) {  // (re)analyse where the nonzeros moved
      if (symbolic) klu_l_free_symbolic(&symbolic, &common);
      symbolic = klu_l_analyze(n, p.data(), i.data(), &common);
      p_old = p, i_old = i;
      if (!symbolic) return false;
    }
    if (numeric) klu_l_free_numeric(&numeric, &common);
    numeric = klu_l_factor(p.data(), i.data(), x.data(), symbolic, &common);
    return numeric != nullptr && common.status == KLU_OK;
  }
  bool solve(double* b) {
    return klu_l_solve(symbolic, numeric, static_cast<SuiteSparse_long>(p.size() - 1), 1, b,
                       &common) != 0;
  }
};

// Newton on F(t0, y, 0) = 0, with KLU on the static matrix's own pattern.
int newton_static(const Model& model, const SolverOptions& opt, double t0,
                  std::vector<double>& y, SolverStats* st, SUNMatrix A) {
  const auto tstart = Clock::now();
  const Index n = model.size();
  std::vector<double> zero(n, 0.0), r(n), dy(n), trial(n), rt(n);
  StaticLu lu;
  auto rnorm = [&](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
  };
  model.residual(t0, y.data(), zero.data(), r.data());
  // Chord steps: after a full Newton step the next iterations keep its factorization, a
  // Jacobian and a factorization less each (about 90 % of an iteration's cost on the car),
  // as long as each shrinks the update tenfold; else Newton again. Measured on the car's
  // preload calibration: 3-4 Newton iterations, 8-13 ms per solve, became 2-4 ms.
  bool chord = false;
  double previous_step = HUGE_VAL;
  for (int it = 1; it <= opt.static_max_iterations; ++it) {
    std::string err;
    if (!check_finite(model, r.data(), n, "static residual", t0, err)) throw std::runtime_error(err);
    if (!chord) {
      copy_pattern(model.pattern(), A);
      model.jacobian(t0, y.data(), zero.data(), 0.0, SUNSparseMatrix_Data(A));
      if (!lu.factor(A))
        throw std::runtime_error(
            "static equilibrium: the stiffness matrix is singular (a part of the model has no "
            "support: check end conditions, supports and oscillator springs)");
    }
    for (Index i = 0; i < n; ++i) dy[i] = -r[i];
    if (!lu.solve(dy.data())) throw std::runtime_error("static equilibrium: linear solve failed");
    // Backtracking keeps Newton from cycling across the contact kink.
    const double r0 = rnorm(r);
    double lambda = 1.0, r1 = 0;
    for (int k = 0; k < 12; ++k) {
      for (Index i = 0; i < n; ++i) trial[i] = y[i] + lambda * dy[i];
      model.residual(t0, trial.data(), zero.data(), rt.data());
      r1 = rnorm(rt);
      if (r1 <= r0 || r1 < 1e-12) break;
      lambda *= 0.5;
    }
    const double step = lambda * wrms(dy, y, opt.rtol, opt.atol);
    y.swap(trial);
    r.swap(rt);
    st->static_iterations = it;
    // converged; or stagnating at round-off: the residual no longer falls while the update is
    // far below the integrator's own error tolerance (fine meshes: K ~ EI / h^3)
    if (step < opt.static_tolerance || r1 == 0 || (r1 >= 0.5 * r0 && step < 1e-3)) {
      st->wall_static += seconds_since(tstart);
      return it;
    }
    chord = lambda == 1.0 && (!chord || step < 0.1 * previous_step);
    previous_step = step;
  }
  Index worst = 0;
  for (Index i = 0; i < n; ++i)
    if (std::abs(r[i]) > std::abs(r[worst])) worst = i;
  const std::string where = model.describe_unknown(worst);
  throw std::runtime_error("static equilibrium did not converge in " +
                           std::to_string(opt.static_max_iterations) +
                           " Newton iterations (max residual " + num(rnorm(r)) + ", at " +
                           where + ")");
}
// Consistent y' (differential unknowns) and algebraic unknowns at (t, y): Newton on
// F(t, y, y') = 0 in those unknowns, with dF/dy' in differential columns and dF/dy in algebraic
// ones (same pattern, so the run's KLU analysis serves). Rows that contain none of these
// unknowns (velocity- and position-level constraints of a mechanism) are conditions on the
// given y; they are replaced by their time derivative, dF_i/dy y' + dF_i/dt = 0 (the
// acceleration level), which is what determines the multipliers. pcsim's residuals are
// linear in y' and the multipliers, so one step normally suffices.
std::string consistent_init(const Model& model, const SolverOptions& opt, double t, double* y,
                            double* yp, const std::vector<double>& ids, SUNMatrix A,
                            SUNLinearSolver ls, N_Vector work) {
  const Index n = model.size();
  const Index nnz = model.pattern().nnz();
  const auto& colptr = model.pattern().colptr();
  const auto& rowidx = model.pattern().rowidx();
  std::vector<double> r(n), j0(nnz), j1(nnz), rp(n), rm(n);
  std::vector<char> derived(n, 1);  // row has no unknown of this problem
  const std::vector<int> kinds = model.unknown_kinds();
  const std::vector<double> atols = unknown_atols(model, kinds, opt);
  double* b = N_VGetArrayPointer(work);
  double previous = HUGE_VAL;
  for (int it = 0; it < 6; ++it) {
    model.residual(t, y, yp, r.data());
    std::string err;
    if (!check_finite(model, r.data(), n, "residual", t, err)) return err;
    model.jacobian(t, y, yp, 0.0, j0.data());
    model.jacobian(t, y, yp, 1.0, j1.data());
    std::fill(derived.begin(), derived.end(), 1);
    for (Index c = 0; c < n; ++c)
      for (Index k = colptr[c]; k < colptr[c + 1]; ++k) {
        const double v = ids[c] != 0.0 ? j1[k] - j0[k] : j0[k];
        if (v != 0.0) derived[rowidx[k]] = 0;
      }
    // dF/dt of the derived rows at fixed y, y' (prescribed motions), central difference
    const double h = 1e-7 * std::max(1.0, std::abs(t));
    model.residual(t + h, y, yp, rp.data());
    model.residual(t - h, y, yp, rm.data());
    double* a = SUNSparseMatrix_Data(A);
    copy_pattern(model.pattern(), A);
    for (Index i = 0; i < n; ++i)
      b[i] = derived[i] ? -(rp[i] - rm[i]) / (2 * h) : -r[i];
    for (Index c = 0; c < n; ++c)
      for (Index k = colptr[c]; k < colptr[c + 1]; ++k) {
        const Index i = rowidx[k];
        if (derived[i]) {
          a[k] = ids[c] != 0.0 ? j0[k] : 0.0;
          if (ids[c] != 0.0) b[i] -= j0[k] * yp[c];
        } else {
          a[k] = ids[c] != 0.0 ? j1[k] - j0[k] : j0[k];
        }
      }
    if (SUNLinSolSetup(ls, A) != 0)
      return "consistent initial values at t = " + num(t) +
             " s: singular system (a mass matrix or a constraint Jacobian is rank-deficient: "
             "a body without mass, or redundant joints?)";
    N_Vector x = N_VClone(work);
    const int sf = SUNLinSolSolve(ls, A, x, work, 0.0);
    const double* d = N_VGetArrayPointer(x);
    double norm = 0;
    for (Index i = 0; i < n; ++i) {
      double& v = ids[i] != 0.0 ? yp[i] : y[i];
      v += d[i];
      // the integrator's own per-kind absolute tolerances
      norm = std::max(norm, std::abs(d[i]) / (kind_rtol(kinds[i], opt) * std::abs(v) + atols[i]));
    }
    N_VDestroy(x);
    if (sf != 0) return "consistent initial values at t = " + num(t) + " s: linear solve failed";
    // converged; or, the problem being linear in these unknowns, stagnating at round-off
    if (norm < 1e-3 || (it > 0 && norm >= 0.5 * previous)) return "";
    previous = norm;
  }
  return "consistent initial values at t = " + num(t) + " s: Newton did not converge";
}

}  // namespace

int Integrator::solve_static(double t0, std::vector<double>& y, SolverStats* stats) {
  const Index n = model_.size();
  Sundials s;
  check(SUNContext_Create(nullptr, &s.ctx), "SUNContext_Create");
  s.A = SUNSparseMatrix(n, n, model_.pattern().nnz(), CSC_MAT, s.ctx);
  copy_pattern(model_.pattern(), s.A);
  SolverStats local;
  return newton_static(model_, opt_, t0, y, stats ? stats : &local, s.A);
}

Result Integrator::run(const ProgressFn& progress) {
  const FlushDenormals ftz;
  const auto twall = Clock::now();
  Result res;
  res.output_info = model_.output_info();
  SolverStats& st = res.stats;
  const Index n = model_.size();
  st.n_unknowns = n;
  st.jacobian_nnz = model_.pattern().nnz();
  const size_t nout = res.output_info.size();

  std::vector<double> times = opt_.output_times;
  if (times.empty()) {
    const long m = static_cast<long>(std::floor((opt_.t_end - opt_.t0) / opt_.output_interval + 1e-9));
    for (long k = 0; k <= m; ++k) times.push_back(opt_.t0 + k * opt_.output_interval);
    if (times.back() < opt_.t_end - 1e-12 * std::max(1.0, std::abs(opt_.t_end))) times.push_back(opt_.t_end);
  }
  const double t_first = opt_.t0, t_last = times.back();

  RunContext ctx;
  ctx.model = &model_;
  ctx.stats = &st;
  StepReport report;
  auto finish = [&](const std::string& status, const std::string& msg) {
    if (ctx.report) {  // most first
      st.step_groups.clear();
      for (size_t g = 0; g < report.names.size(); ++g)
        if (report.count[g] > 0) st.step_groups.push_back({report.names[g], report.count[g]});
      std::stable_sort(st.step_groups.begin(), st.step_groups.end(),
                       [](const auto& a, const auto& b) { return a.second > b.second; });
      st.order_steps = report.orders;
      ctx.report = nullptr;
    }
    // before the run's SUNDIALS context goes
    if (report.ele) N_VDestroy(report.ele), report.ele = nullptr;
    if (report.ewt) N_VDestroy(report.ewt), report.ewt = nullptr;
    res.status = status;
    res.message = msg;
    st.wall_total = seconds_since(twall);
    return res;
  };
  auto record = [&](double t, const double* y, const double* yp) {
    res.t.push_back(t);
    const size_t k = res.outputs.size();
    res.outputs.resize(k + nout);
    model_.evaluate_outputs(t, y, yp, res.outputs.data() + k);
    if (opt_.store_states) res.states.insert(res.states.end(), y, y + n);
    res.t_reached = t;
  };

  const std::vector<double> ids = model_.differential_ids();
  // blocks of the block norm: each component's runs of one unknown kind, cut into pieces of
  // at most error_norm_block unknowns of nearly equal size
  std::vector<sunindextype> block_ends;
  {
    const std::vector<int> kinds = model_.unknown_kinds();
    for (auto& c : model_.components()) {
      Index lo = c->offset();
      const Index end = c->offset() + c->size();
      while (lo < end) {
        Index hi = lo + 1;
        while (hi < end && block_kind(kinds[hi]) == block_kind(kinds[lo])) ++hi;
        const Index len = hi - lo;
        const Index pieces = (len + opt_.error_norm_block - 1) / opt_.error_norm_block;
        for (Index p = 1; p <= pieces; ++p) block_ends.push_back(lo + len * p / pieces);
        lo = hi;
      }
    }
  }
  struct BlockGuard {  // this run's table while it runs, then the caller's again
    explicit BlockGuard(const std::vector<sunindextype>* b)
        : previous(fast_nvector::set_norm_blocks(b)) {}
    ~BlockGuard() { fast_nvector::set_norm_blocks(previous); }
    const std::vector<sunindextype>* previous;
  } block_guard(&block_ends);
  Sundials s;
  try {
    check(SUNContext_Create(nullptr, &s.ctx), "SUNContext_Create");
    s.y = N_VNew_Serial(n, s.ctx);
    // fused vector operations: IDA's predictor and history updates in one pass over memory;
    // every vector of the run is a clone of y, so all use the same kernels (IDA dispatches
    // on the output vector: y' returned through a plain serial vector took the slow path)
    N_VEnableFusedOps_Serial(s.y, SUNTRUE);
    use_fast_nvector_ops(s.y, opt_.error_norm == "max"     ? ErrorNorm::kMax
                              : opt_.error_norm == "block" ? ErrorNorm::kBlock
                                                           : ErrorNorm::kRms);
    s.yp = N_VClone(s.y);
    s.id = N_VClone(s.y);
    std::memcpy(N_VGetArrayPointer(s.id), ids.data(), sizeof(double) * n);
    s.A = SUNSparseMatrix(n, n, model_.pattern().nnz(), CSC_MAT, s.ctx);
    copy_pattern(model_.pattern(), s.A);
    s.ls = make_klu(s.ctx, &st, opt_.klu_ordering, opt_.kinematic_elimination, ids);
    check(SUNLinSolInitialize(s.ls), "KLU initialise");
  } catch (const std::exception& e) {
    return finish("failed", std::string("solver set-up: ") + e.what());
  }

  // 1. Static equilibrium at t0.
  std::vector<double> y0 = model_.initial_guess();
  if (!opt_.initial_state.empty()) {
    if (opt_.initial_state.size() != y0.size())
      throw std::invalid_argument("initial_state: expected " + std::to_string(y0.size()) +
                                  " values, got " + std::to_string(opt_.initial_state.size()));
    for (double v : opt_.initial_state)
      if (!std::isfinite(v)) throw std::invalid_argument("initial_state: values must be finite");
    y0 = opt_.initial_state;
  }
  if (opt_.static_equilibrium) {
    try {
      newton_static(model_, opt_, t_first, y0, &st, s.A);
    } catch (const std::exception& e) {
      return finish("failed", std::string("at t = ") + num(t_first) + " s: " + e.what());
    }
  }

  // 2. Consistent y'(t0) and algebraic unknowns for that state.
  std::memcpy(N_VGetArrayPointer(s.y), y0.data(), sizeof(double) * n);
  N_VConst(0.0, s.yp);
  {
    N_Vector work = N_VClone(s.y);
    const std::string err = consistent_init(model_, opt_, t_first, N_VGetArrayPointer(s.y),
                                            N_VGetArrayPointer(s.yp), ids, s.A, s.ls, work);
    N_VDestroy(work);
    if (!err.empty()) return finish("failed", err);
  }

  try {
    s.ida = IDACreate(s.ctx);
    if (!s.ida) throw std::runtime_error("IDACreate failed");
    check(IDASetErrHandlerFn(s.ida, error_cb, &ctx), "IDASetErrHandlerFn");
    check(IDAInit(s.ida, residual_cb, t_first, s.y, s.yp), "IDAInit");
    s.atol = N_VClone(s.y);
    const std::vector<int> kinds = model_.unknown_kinds();
    double* av = N_VGetArrayPointer(s.atol);
    s.rtol.resize(n);
    const std::vector<double> atols = unknown_atols(model_, kinds, opt_);
    for (Index i = 0; i < n; ++i) av[i] = atols[i], s.rtol[i] = kind_rtol(kinds[i], opt_);
    ctx.rtol = s.rtol.data();
    ctx.atol = av;
    ctx.ida = s.ida;
    if (opt_.step_report) {
      report.ele = N_VClone(s.y);
      report.ewt = N_VClone(s.y);
      report.ids = &ids;
      report.group.assign(n, -1);
      std::map<std::string, int> index;
      for (auto& c : model_.components())
        for (Index l = 0; l < c->size(); ++l) {
          const Index i = c->offset() + l;
          if (ids[i] == 0.0) continue;  // algebraic: out of the error test
          const auto [it, added] =
              index.try_emplace(c->unknown_group(l), static_cast<int>(report.names.size()));
          if (added) report.names.push_back(it->first);
          report.group[i] = it->second;
        }
      report.count.assign(report.names.size(), 0);
      ctx.report = &report;
    }
    for (Index i = 0; i < n; ++i)
      if (kinds[i] == 2 && ids[i] == 0.0) ctx.multipliers.push_back(i);
    ctx.reuse_steps = opt_.jacobian_reuse_steps;
    check(IDAWFtolerances(s.ida, error_weights_cb), "IDAWFtolerances");
    check(IDASetUserData(s.ida, &ctx), "IDASetUserData");
    check(IDASetId(s.ida, s.id), "IDASetId");
    // algebraic unknowns (multipliers) stay out of the error test; without any, IDA's plain
    // norms are cheaper than its masked ones
    bool any_algebraic = false;
    for (double v : ids) any_algebraic = any_algebraic || v == 0.0;
    if (any_algebraic) check(IDASetSuppressAlg(s.ida, SUNTRUE), "IDASetSuppressAlg");
    check(IDASetMaxNumSteps(s.ida, opt_.max_steps), "IDASetMaxNumSteps");
    check(IDASetMaxOrd(s.ida, opt_.max_order), "IDASetMaxOrd");
    check(IDASetMaxNonlinIters(s.ida, opt_.max_nonlinear_iterations), "IDASetMaxNonlinIters");
    check(IDASetNonlinConvCoef(s.ida, opt_.nonlinear_convergence_coef), "IDASetNonlinConvCoef");
    check(IDASetDeltaCjLSetup(s.ida, opt_.delta_cj_setup), "IDASetDeltaCjLSetup");
    if (opt_.step_hold_min != 1.0)
      check(IDASetEtaFixedStepBounds(s.ida, opt_.step_hold_min, 2.0), "IDASetEtaFixedStepBounds");
    if (opt_.max_step > 0) check(IDASetMaxStep(s.ida, opt_.max_step), "IDASetMaxStep");
    if (opt_.initial_step > 0) check(IDASetInitStep(s.ida, opt_.initial_step), "IDASetInitStep");
    check(IDASetStopTime(s.ida, t_last), "IDASetStopTime");  // moved to events as they come
    check(IDASetLinearSolver(s.ida, s.ls, s.A), "IDASetLinearSolver");
    check(IDASetJacFn(s.ida, jacobian_cb), "IDASetJacFn");
    if (model_.n_roots() > 0) check(IDARootInit(s.ida, model_.n_roots(), roots_cb), "IDARootInit");
  } catch (const std::exception& e) {
    return finish("failed", std::string("solver set-up: ") + e.what());
  }

  double* y = N_VGetArrayPointer(s.y);
  double* yp = N_VGetArrayPointer(s.yp);
  res.y0.assign(y, y + n);

  // Statistics are per IDA (re)initialisation; sum them.
  auto harvest = [&]() {
    if (ctx.report) report_step(&ctx);  // the last step before a restart or the end
    long v = 0;
    IDAGetNumSteps(s.ida, &v), st.steps += v;
    IDAGetNumResEvals(s.ida, &v), st.residual_evals += v;
    IDAGetNumJacEvals(s.ida, &v), st.jacobian_evals += v;
    IDAGetNumNonlinSolvIters(s.ida, &v), st.nonlinear_iterations += v;
    IDAGetNumNonlinSolvConvFails(s.ida, &v), st.nonlinear_failures += v;
    IDAGetNumErrTestFails(s.ida, &v), st.error_test_failures += v;
    IDAGetNumLinSolvSetups(s.ida, &v), st.linear_setups += v;
    int q = 0;
    IDAGetLastOrder(s.ida, &q), st.last_order = q;
    realtype h = 0;
    IDAGetLastStep(s.ida, &h), st.last_step = h;
  };

  // the whole output grid at once: growing by doubling copied the outputs (169 signals on
  // the car) and faulted fresh pages in at every doubling
  res.t.reserve(times.size());
  res.outputs.reserve(times.size() * nout);
  if (opt_.store_states) res.states.reserve(times.size() * n);
  size_t k0 = 0;
  if (times.front() <= t_first) {
    record(t_first, y, yp);
    k0 = 1;
  }
  std::vector<int> rootsfound(model_.n_roots());
  double tcur = t_first, tstop = t_last;
  const double ttol = 1e-12 * std::max(1.0, std::abs(t_last));
  auto event_due = [&](double t) { return model_.next_event_time(t - ttol) <= t + ttol; };
  // The state a scheduled event's restart started from, kept for one retry (below).
  std::vector<double> y_event, yp_event;
  double t_event = 0;
  bool event_retry_open = false;
  // IDA restarted at t from (y, yp), with first step h0 (< 0: as last set). Its counters
  // start again: the callers harvest them first.
  auto reinit = [&](double t, double h0) {
    if (h0 >= 0) IDASetInitStep(s.ida, h0);
    const bool ok = IDAReInit(s.ida, t, s.y, s.yp) >= 0;
    report.counted = 0;
    ctx.partials_valid = false;
    st.reinits++;
    event_retry_open = false;
    return ok;
  };
  // A scheduled event changes the state (e.g. re-indexes the busbar window): apply it, then
  // restart IDA with consistent y' from there.
  auto apply_events = [&](double t) -> std::string {
    model_.apply_events(t, y, yp);
    harvest();
    N_Vector work = N_VClone(s.y);
    std::string err = consistent_init(model_, opt_, t, y, yp, ids, s.A, s.ls, work);
    N_VDestroy(work);
    // restart at the step size IDA was taking: its own first-step estimate from the new y'
    // can be tiny where the event leaves a few stiff rows accelerating, and below some size
    // the constrained multibody's Newton iteration no longer converges (ill-conditioned)
    // (the larger of the last and the next step: the last may be cut short by the stop time)
    realtype h_last = 0, h_next = 0;
    const double h = IDAGetLastStep(s.ida, &h_last) == IDA_SUCCESS &&
                             IDAGetCurrentStep(s.ida, &h_next) == IDA_SUCCESS
                         ? std::max(h_last, h_next)
                         : 0.0;
    if (err.empty() && !reinit(t, h > 0 ? h : -1.0)) err = "IDA restart failed";
    st.scheduled_events++;
    if (!err.empty()) return "restart after the event at t = " + num(t) + " s: " + err;
    y_event.assign(y, y + n), yp_event.assign(yp, yp + n), t_event = t;
    event_retry_open = true;
    return err;
  };
  for (size_t k = k0; k < times.size(); ++k) {
    const double tout = times[k];
    long switches = 0;  // root returns and restarts since the last output time
    while (true) {
      const double t_ev = model_.next_event_time(tcur);
      const double want = std::min(t_ev, t_last);
      if (want != tstop) {
        IDASetStopTime(s.ida, want);
        tstop = want;
      }
      realtype tret = tcur;
      const int flag = IDASolve(s.ida, tout, &tret, s.y, s.yp, IDA_NORMAL);
      if (event_retry_open) {  // closed once IDA got going after the event
        long steps_since_restart = 0;
        IDAGetNumSteps(s.ida, &steps_since_restart);
        event_retry_open = steps_since_restart <= kEventRetrySteps;
      }
      if (flag < 0 && event_retry_open) {
        // Failed right after an event's restart at the step IDA was taking: the event can
        // leave an initial layer of stiff, overdamped rows (e.g. the rotation of the window's
        // new end node on fine meshes, which decays in 1e-7 s) that no step near the last one
        // passes. Retry once from the event's state with the run's first step (0: IDA's own
        // estimate from y'), from which IDA resolves the layer and grows its steps again.
        harvest();
        std::copy(y_event.begin(), y_event.end(), y);
        std::copy(yp_event.begin(), yp_event.end(), yp);
        if (!reinit(t_event, opt_.initial_step))
          return finish("failed", "IDA restart at t = " + num(t_event) + " s failed");
        st.event_restart_retries++;
        tcur = t_event;
        tstop = std::nan("");  // set again before the next solve
        continue;
      }
      if (flag < 0) {
        realtype tfail = tret;
        IDAGetCurrentTime(s.ida, &tfail);
        harvest();
        std::string msg = "IDA stopped at t = " + num(tfail) + " s: " + ida_flag_message(flag);
        if (flag == IDA_ILL_INPUT && tfail == t_first)
          msg += " (the first step size underflowed to 0: the initial rates y'(0) overflow the "
                 "error norm; check forces, contact.gap0 and solver.atol)";
        if (!ctx.error.empty()) msg += "; " + ctx.error;
        {  // the unknown IDA's error test or corrector found hardest: where to look first
          N_Vector ele = N_VClone(s.y), ew = N_VClone(s.y);
          double largest = 0;
          const Index worst = largest_weighted_error(s.ida, ele, ew, ids, &largest);
          if (worst >= 0 && largest > 0)
            msg += "; largest local error estimate at " + model_.describe_unknown(worst);
          N_VDestroy(ele), N_VDestroy(ew);
        }
        if (!ctx.ida_message.empty()) msg += " [" + ctx.ida_message + "]";
        res.t_reached = res.t.empty() ? t_first : res.t.back();
        return finish("failed", msg);
      }
      tcur = tret;
      if (flag == IDA_ROOT_RETURN) {
        st.root_returns++;
        // Each restart resets IDA's own step count: bound the switches too, so that a
        // chattering contact (e.g. absurd contact damping) cannot run for ever.
        if (++switches > opt_.max_steps) {
          harvest();
          return finish("failed", "IDA stopped at t = " + num(tret) + " s: more than " +
                                      std::to_string(opt_.max_steps) +
                                      " contact switches before the next output time "
                                      "(chattering contact: check contact.damping and "
                                      "contact.stiffness, or raise solver.max_steps)");
        }
        IDAGetRootInfo(s.ida, rootsfound.data());
        for (int i = 0; i < model_.n_roots(); ++i)
          if (rootsfound[i] != 0) {
            auto [c, li] = model_.root_owner(i);
            res.events.push_back({tret, c ? c->root_event(li, rootsfound[i]) : "root",
                                  c ? c->name() : ""});
          }
        if (opt_.reinit_at_roots) {
          harvest();
          if (!reinit(tret, opt_.initial_step))  // as at the start (0: IDA's estimate)
            return finish("failed", "IDA restart at t = " + num(tret) + " s failed");
        }
        if (tret >= tout) break;
        continue;
      }
      if (tret < tout && event_due(tret)) {
        const std::string err = apply_events(tret);
        if (!err.empty()) return finish("failed", err);
        continue;
      }
      break;  // reached tout
    }
    record(tout, y, yp);
    if (k + 1 < times.size() && event_due(tout)) {
      const std::string err = apply_events(tout);
      if (!err.empty()) return finish("failed", err);
    }
    if (progress) {
      bool go = true;
      try {
        go = progress(tout, (tout - t_first) / (t_last - t_first));
      } catch (...) {
        go = false;
      }
      if (!go) {
        harvest();
        return finish("interrupted", "stopped by the caller at t = " + num(tout) + " s");
      }
    }
  }
  harvest();
  return finish("ok", "");
}

}  // namespace pcsim
