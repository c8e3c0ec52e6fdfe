#pragma once
// Loads that travel along the busbar: a constant moving force, and a chain of lumped masses
// (the simplest pantograph) that touches the busbar through a unilateral penalty contact.
#include <string>
#include <vector>

#include "pcsim/busbar/busbar.hpp"
#include "pcsim/contact/contact_body.hpp"

namespace pcsim {

// Constant force F (+y) at x(t) = x0 + speed t, distributed with the Hermite shape functions.
class MovingForce : public Component {
 public:
  MovingForce(std::string name, const Busbar& beam, double x0, double speed, double force);
  Index size() const override { return 0; }
  void residual(double t, const double* y, const double* yp, double* r) const override;
  std::vector<OutputInfo> outputs() const override;
  void evaluate_outputs(double t, const double* y, const double* yp, double* out) const override;

 private:
  const Busbar& beam_;
  double x0_, speed_, force_;
  mutable SurfacePoint surf_;  // the busbar's point, refilled in place at every residual
};

struct OscillatorParams {
  std::vector<double> masses;        // kg; the last one touches the busbar
  std::vector<double> stiffness;     // N/m; [0] base-mass0, [i] mass(i-1)-mass(i)
  std::vector<double> damping;       // N s/m, same layout
  std::vector<double> static_force;  // N (+y, toward the busbar) on each mass
  double x0 = 0;                     // m, position along the busbar at t = 0
  double speed = 0;                  // m/s
};

// Unknowns [y_0..y_{n-1}, u_0..u_{n-1}]; rows y' - u = 0 and m u' + spring/damper - s = 0.
class Oscillator : public Component, public ContactBody {
 public:
  Oscillator(std::string name, OscillatorParams p);
  void unknown_kinds(int* kind) const override {
    for (Index i = 0; i < size(); ++i) kind[i] = i < size() / 2 ? 0 : 1;
  }
  Index size() const override { return 2 * n_; }
  std::string describe_unknown(Index local) const override {
    const bool vel = local >= n_;
    return name() + " mass " + std::to_string((vel ? local - n_ : local) + 1) +
           (vel ? " velocity" : " displacement");
  }
  void linear_part(Triplets& a0, Triplets& a1) const override;
  void residual(double t, const double* y, const double* yp, double* r) const override;
  std::vector<OutputInfo> outputs() const override;
  void evaluate_outputs(double t, const double* y, const double* yp, double* out) const override;

  void contact_point(double t, const double* y, ContactPoint& cp) const override;
  void contact_structure(ContactPoint& cp) const override;
  double contact_x(double t) const override { return p_.x0 + p_.speed * t; }
  double contact_speed() const override { return p_.speed; }

 private:
  OscillatorParams p_;
  Index n_;
};

struct ContactParams {
  double stiffness = 50e3;  // N/m, penalty stiffness
  double damping = 0;       // N s/m
  double gap0 = 0;          // m, unloaded gap (penetration = y_body - w(x) - gap0)
};

// Unilateral penalty contact between a ContactBody and the busbar:
//   F = max(0, k d + c d')  if d > 0, else 0,  d = y_body - w(x_c) - gap0,
// pushing the busbar in +y and the body in -y. The busbar dofs of every element that x_c may
// visit are in the pattern, so KLU's symbolic analysis is done once.
class PenaltyContact : public Component {
 public:
  PenaltyContact(std::string name, const Busbar& beam, const ContactBody& body, ContactParams p);
  // For a body with more than one row or two columns (a multibody strip), one algebraic
  // unknown, the contact force lambda, with the row lambda - F(y) = 0: the body and busbar
  // rows then depend on lambda alone, so that of the rows and columns the moving contact
  // makes dense in the fixed pattern (every busbar unknown it may visit) there is one each,
  // not one per body unknown (measured on a study case: KLU's L + U 25 % smaller, 33 % less
  // core time). A lumped oscillator (1 row, 2 columns) keeps the direct form: there the
  // extra unknown cost steps.
  Index size() const override { return force_unknown_ ? 1 : 0; }
  void differential_ids(double* id) const override {
    if (force_unknown_) id[0] = 0.0;
  }
  void unknown_kinds(int* kind) const override {
    if (force_unknown_) kind[0] = 2;
  }
  void pattern(PatternBuilder& pb) const override;
  void residual(double t, const double* y, const double* yp, double* r) const override;
  void jacobian(double t, const double* y, const double* yp, double cj,
                JacobianSink& J) const override;
  int n_roots() const override { return p_.damping > 0 ? 2 : 1; }
  void roots(double t, const double* y, const double* yp, double* g) const override;
  std::string root_event(int i, int direction) const override;
  std::vector<OutputInfo> outputs() const override;
  void evaluate_outputs(double t, const double* y, const double* yp, double* out) const override;

  // Penetration, its rate and the force at (t, y).
  struct State {
    bool on_beam = false;
    const SurfacePoint* surf = nullptr;  // the busbar's point, valid until the next evaluate
    const ContactPoint* body = nullptr;  // the body's point, valid until the next evaluate
    double d = 0, ddot = 0, force = 0;
    bool active = false;  // in contact and pressing
    // Jacobian branch: also at the switch itself (d = 0), so that Newton started from an
    // untouched state sees the contact stiffness (the residual is continuous there).
    bool active_jacobian = false;
  };
  // gradients: the body's (for the Jacobian); the residual, roots and outputs need none
  State evaluate(double t, const double* y, bool gradients = false) const;

 private:
  const Busbar& beam_;
  const ContactBody& body_;
  ContactParams p_;
  mutable ContactPoint current_;  // the body's point, refilled by evaluate() in place
  mutable SurfacePoint surf_;     // the busbar's point, likewise
  bool force_unknown_ = false;
  void pattern_direct(PatternBuilder& pb) const;
  void residual_direct(double t, const double* y, double* r) const;
  void jacobian_direct(double t, const double* y, JacobianSink& J) const;
};

}  // namespace pcsim
