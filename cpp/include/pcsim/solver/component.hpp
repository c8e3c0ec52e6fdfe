#pragma once
// A model component owns a slice [offset, offset + size) of the DAE unknowns y and contributes
//   F(t, y, y') = A0 y + A1 y' + f(t, y, y')
// where A0, A1 are constant (declared once, at assembly) and f is the nonlinear / time-dependent
// rest. Components may add to any row (a contact adds forces to two bodies' momentum rows).
#include <cmath>
#include <string>
#include <vector>

#include "pcsim/solver/sparse.hpp"

namespace pcsim {

struct OutputInfo {
  std::string name;
  std::string unit;
  std::string description;
};

class Component {
 public:
  explicit Component(std::string name) : name_(std::move(name)) {}
  virtual ~Component() = default;
  Component(const Component&) = delete;
  Component& operator=(const Component&) = delete;

  const std::string& name() const { return name_; }
  Index offset() const { return offset_; }
  void set_offset(Index off) { offset_ = off; }

  // Number of unknowns owned.
  virtual Index size() const = 0;
  // IDA ids of the owned unknowns: 1 differential, 0 algebraic. Default: all differential.
  virtual void differential_ids(double* id) const;
  // Kind of each owned unknown for the error weights: 0 position level (m, rad), 1 velocity
  // level (m/s, rad/s), 2 multiplier (out of the error test; weighs only in Newton's
  // convergence test), 3 orientation parameter (a body's Euler parameter), 4 angular velocity
  // (SolverOptions::atol_rotation), 5 a flexible body's modal rate (velocity level, with
  // SolverOptions::atol_rate_modal). Default: all position level.
  virtual void unknown_kinds(int* kind) const;
  // The lever of each owned unknown (m): the length that turns an error in it into a
  // displacement error, for an unknown whose own unit is not a displacement's (a beam node's
  // rotation: the deflection it moves); 0: none (the default, left as the caller filled it).
  // With SolverOptions::lever_tolerances its absolute tolerance is atol_i / lever.
  virtual void unknown_levers(double* /*lever*/) const {}
  // Initial guess of the owned unknowns for the static solve (default 0).
  virtual void initial_guess(double* y) const;
  // Constant matrices: a0 receives dF/dy terms, a1 dF/dy' terms (global indices).
  virtual void linear_part(Triplets& /*a0*/, Triplets& /*a1*/) const {}
  // Structural entries the nonlinear part f may write into the Jacobian, over the whole run.
  virtual void pattern(PatternBuilder& /*p*/) const {}
  // r += f(t, y, y').
  virtual void residual(double /*t*/, const double* /*y*/, const double* /*yp*/,
                        double* /*r*/) const {}
  // J += df/dy + cj df/dy'.
  virtual void jacobian(double /*t*/, const double* /*y*/, const double* /*yp*/, double /*cj*/,
                        JacobianSink& /*J*/) const {}
  // Root functions (IDA rootfinding): g[0..n_roots()).
  virtual int n_roots() const { return 0; }
  virtual void roots(double /*t*/, const double* /*y*/, const double* /*yp*/,
                     double* /*g*/) const {}
  // Name of the event when root i crosses in `direction` (+1 rising, -1 falling).
  virtual std::string root_event(int /*i*/, int /*direction*/) const { return "root"; }
  // Scheduled discrete events (e.g. the busbar window moving on): the next event time after t
  // (infinity if none), and the event itself, which may change the owned unknowns in place.
  // The integrator stops exactly there, applies it and restarts IDA.
  virtual double next_event_time(double /*t*/) const { return HUGE_VAL; }
  virtual void apply_event(double /*t*/, double* /*y*/, double* /*yp*/) {}
  // What the owned unknown `local` (and its residual row) is, for messages.
  virtual std::string describe_unknown(Index local) const {
    return name() + " unknown " + std::to_string(local);
  }
  // The group the owned unknown `local` belongs to in the solver's step report
  // (SolverOptions::step_report): one name for the unknowns of one physical kind, e.g. every
  // node's rotation rate of a busbar. Default: the unknown itself.
  virtual std::string unknown_group(Index local) const { return describe_unknown(local); }
  // Named outputs sampled at output times.
  virtual std::vector<OutputInfo> outputs() const { return {}; }
  virtual void evaluate_outputs(double /*t*/, const double* /*y*/, const double* /*yp*/,
                                double* /*out*/) const {}

 private:
  std::string name_;
  Index offset_ = 0;
};

}  // namespace pcsim
