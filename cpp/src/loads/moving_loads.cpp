#include "pcsim/loads/moving_loads.hpp"

#include <cmath>
#include <stdexcept>

namespace pcsim {

namespace {
bool finite_nonneg(double v) { return std::isfinite(v) && v >= 0; }
}  // namespace

// ---------------------------------------------------------------- MovingForce
MovingForce::MovingForce(std::string name, const Busbar& beam, double x0, double speed,
                         double force)
    : Component(std::move(name)), beam_(beam), x0_(x0), speed_(speed), force_(force) {
  if (!std::isfinite(x0) || !std::isfinite(speed) || !std::isfinite(force))
    throw std::invalid_argument("moving force: x0, speed and force must be finite");
}

void MovingForce::residual(double t, const double*, const double*, double* r) const {
  if (!beam_.surface(x0_ + speed_ * t, surf_)) return;
  for (size_t k = 0; k < surf_.iv.size(); ++k) r[surf_.iv[k]] -= force_ * surf_.N[k];
}

std::vector<OutputInfo> MovingForce::outputs() const {
  return {{name() + "_x", "m", "position of the moving force along the busbar"}};
}

void MovingForce::evaluate_outputs(double t, const double*, const double*, double* out) const {
  out[0] = x0_ + speed_ * t;
}

// ---------------------------------------------------------------- Oscillator
Oscillator::Oscillator(std::string name, OscillatorParams p)
    : Component(std::move(name)), p_(std::move(p)), n_(static_cast<Index>(p_.masses.size())) {
  if (n_ < 1) throw std::invalid_argument("oscillator: needs at least one mass");
  if (p_.stiffness.size() != p_.masses.size() || p_.damping.size() != p_.masses.size() ||
      p_.static_force.size() != p_.masses.size())
    throw std::invalid_argument(
        "oscillator: masses, stiffness, damping and static_force must have the same length");
  for (Index i = 0; i < n_; ++i) {
    if (!(p_.masses[i] > 0) || !std::isfinite(p_.masses[i]))
      throw std::invalid_argument("oscillator: masses must be > 0");
    if (!finite_nonneg(p_.stiffness[i]) || !finite_nonneg(p_.damping[i]))
      throw std::invalid_argument("oscillator: stiffness and damping must be finite and >= 0");
    if (!std::isfinite(p_.static_force[i]))
      throw std::invalid_argument("oscillator: static_force must be finite");
  }
  if (!std::isfinite(p_.x0) || !std::isfinite(p_.speed))
    throw std::invalid_argument("oscillator: x0 and speed must be finite");
}

void Oscillator::linear_part(Triplets& a0, Triplets& a1) const {
  const Index oy = offset(), ou = offset() + n_;
  for (Index i = 0; i < n_; ++i) {
    a1.add(oy + i, oy + i, 1.0);
    a0.add(oy + i, ou + i, -1.0);
    a1.add(ou + i, ou + i, p_.masses[i]);
  }
  // element i joins mass i-1 (or the fixed base for i = 0) to mass i
  for (Index i = 0; i < n_; ++i) {
    const double k = p_.stiffness[i], c = p_.damping[i];
    a0.add(ou + i, oy + i, k);
    a0.add(ou + i, ou + i, c);
    if (i > 0) {
      a0.add(ou + i, oy + i - 1, -k);
      a0.add(ou + i, ou + i - 1, -c);
      a0.add(ou + i - 1, oy + i - 1, k);
      a0.add(ou + i - 1, ou + i - 1, c);
      a0.add(ou + i - 1, oy + i, -k);
      a0.add(ou + i - 1, ou + i, -c);
    }
  }
}

void Oscillator::residual(double, const double*, const double*, double* r) const {
  const Index ou = offset() + n_;
  for (Index i = 0; i < n_; ++i) r[ou + i] -= p_.static_force[i];
}

void Oscillator::contact_structure(ContactPoint& cp) const {
  // the last mass: position and velocity unknowns, its momentum row
  cp.cols = {offset() + n_ - 1, offset() + 2 * n_ - 1};
  cp.rows = {offset() + 2 * n_ - 1};
  cp.dpos = {1.0, 0.0};
  cp.dvel = {0.0, 1.0};
  cp.gen = {1.0};
  cp.dgen = {0.0, 0.0};
}

void Oscillator::contact_point(double, const double* y, ContactPoint& cp) const {
  if (cp.cols.empty()) contact_structure(cp);
  cp.pos = y[offset() + n_ - 1];
  cp.vel = y[offset() + 2 * n_ - 1];
}

std::vector<OutputInfo> Oscillator::outputs() const {
  std::vector<OutputInfo> o;
  for (Index i = 0; i < n_; ++i) {
    const std::string k = std::to_string(i);
    o.push_back({name() + "_y" + k, "m", "lateral displacement of mass " + k});
    o.push_back({name() + "_v" + k, "m/s", "lateral velocity of mass " + k});
    o.push_back({name() + "_a" + k, "m/s^2", "lateral acceleration of mass " + k});
  }
  return o;
}

void Oscillator::evaluate_outputs(double, const double* y, const double* yp, double* out) const {
  const Index oy = offset(), ou = offset() + n_;
  for (Index i = 0; i < n_; ++i) {
    out[3 * i] = y[oy + i];
    out[3 * i + 1] = y[ou + i];
    out[3 * i + 2] = yp[ou + i];
  }
}

// ---------------------------------------------------------------- PenaltyContact
PenaltyContact::PenaltyContact(std::string name, const Busbar& beam, const ContactBody& body,
                               ContactParams p)
    : Component(std::move(name)), beam_(beam), body_(body), p_(p) {
  if (!(p_.stiffness > 0) || !std::isfinite(p_.stiffness))
    throw std::invalid_argument("contact: stiffness must be > 0");
  if (!finite_nonneg(p_.damping)) throw std::invalid_argument("contact: damping must be >= 0");
  if (!std::isfinite(p_.gap0)) throw std::invalid_argument("contact: gap0 must be finite");
  if (beam_.modal() && p_.damping > 0)
    throw std::invalid_argument(
        "contact: damping must be 0 on a modal busbar (the rate of its static correction is "
        "not modelled)");
  // only the counts of rows and columns here: the body's unknowns may still move when the
  // model assigns offsets, so the structure itself is read again in pattern()
  ContactPoint cp;
  body_.contact_structure(cp);
  // the modal busbar's static correction R F needs F as an unknown
  force_unknown_ = cp.rows.size() > 1 || cp.cols.size() > 2 || beam_.modal();
}

PenaltyContact::State PenaltyContact::evaluate(double t, const double* y, bool gradients) const {
  State s;
  s.on_beam = beam_.surface(body_.contact_x(t), surf_);
  s.surf = &surf_;
  const double c = body_.contact_speed();
  double w = 0, wdot = 0;
  if (s.on_beam) {
    const SurfacePoint& sp = surf_;
    w = sp.w0;
    wdot = c * sp.w0_slope;
    // material derivative: the contact point moves along the beam
    for (size_t k = 0; k < sp.iy.size(); ++k) {
      w += sp.N[k] * y[sp.iy[k]];
      wdot += sp.N[k] * y[sp.iv[k]] + c * sp.dN[k] * y[sp.iy[k]];
    }
    if (sp.R != 0) w += sp.R * y[offset()];  // static correction (damping 0: no rate needed)
  }
  if (current_.cols.empty()) body_.contact_structure(current_);
  if (gradients)
    body_.contact_point(t, y, current_);
  else
    body_.contact_values(t, y, current_);
  s.body = &current_;
  s.d = current_.pos - w - p_.gap0;
  s.ddot = current_.vel - wdot;
  if (s.on_beam && s.d >= 0) {
    const double f = p_.stiffness * s.d + p_.damping * s.ddot;
    s.active = s.d > 0 && f > 0;
    s.active_jacobian = f >= 0;
    s.force = s.active ? f : 0.0;
  }
  return s;
}

void PenaltyContact::pattern(PatternBuilder& pb) const {
  if (!force_unknown_) return pattern_direct(pb);
  ContactPoint cp;
  body_.contact_structure(cp);
  current_ = cp;  // offsets are final once the pattern is built
  const Index lam = offset();
  pb.add(lam, lam);
  for (Index c : cp.cols) pb.add(lam, c);
  for (Index r : cp.rows) {
    pb.add(r, lam);
    for (Index c : cp.cols) pb.add(r, c);  // moment arms: lambda d gen / d q
  }
  std::vector<Index> iy, iv;
  beam_.surface_unknowns(iy, iv);
  for (size_t k = 0; k < iy.size(); ++k) {
    pb.add(lam, iy[k]);
    pb.add(lam, iv[k]);
    pb.add(iv[k], lam);
  }
}

void PenaltyContact::residual(double t, const double* y, const double*, double* r) const {
  if (!force_unknown_) return residual_direct(t, y, r);
  const State s = evaluate(t, y);
  const Index lam = offset();
  const double f = y[lam];
  r[lam] += f - s.force;
  if (!s.on_beam) return;
  for (size_t k = 0; k < s.body->rows.size(); ++k) r[s.body->rows[k]] += f * s.body->gen[k];
  const SurfacePoint& sp = *s.surf;
  for (size_t k = 0; k < sp.iv.size(); ++k) r[sp.iv[k]] -= f * sp.N[k];
}

void PenaltyContact::jacobian(double t, const double* y, const double*, double,
                              JacobianSink& J) const {
  if (!force_unknown_) return jacobian_direct(t, y, J);
  const State s = evaluate(t, y, true);
  const Index lam = offset();
  const double f = y[lam];
  const ContactPoint& b = *s.body;
  const SurfacePoint& sp = *s.surf;
  const size_t nb = b.cols.size();
  const double k = p_.stiffness, c = p_.damping, v = body_.contact_speed();
  // d(lambda - F)/d lambda: F = k (pos - w - R lambda - gap0) with the static correction
  J.add(lam, lam, 1.0 + (s.active_jacobian ? k * sp.R : 0.0));
  if (s.on_beam) {
    for (size_t q = 0; q < b.rows.size(); ++q) {
      J.add(b.rows[q], lam, b.gen[q]);
      for (size_t j = 0; j < nb; ++j)
        if (b.dgen[q * nb + j] != 0.0) J.add(b.rows[q], b.cols[j], f * b.dgen[q * nb + j]);
    }
    for (size_t i = 0; i < sp.iv.size(); ++i) J.add(sp.iv[i], lam, -sp.N[i]);
  }
  if (!s.active_jacobian) return;
  // -dF/d(unknown) on the lambda row, for the body's and the busbar's unknowns
  for (size_t j = 0; j < nb; ++j) J.add(lam, b.cols[j], -(k * b.dpos[j] + c * b.dvel[j]));
  for (size_t i = 0; i < sp.iy.size(); ++i) {
    J.add(lam, sp.iy[i], k * sp.N[i] + c * v * sp.dN[i]);
    J.add(lam, sp.iv[i], c * sp.N[i]);
  }
}

void PenaltyContact::pattern_direct(PatternBuilder& pb) const {
  ContactPoint cp;
  body_.contact_structure(cp);
  current_ = cp;  // offsets are final once the pattern is built
  for (Index r : cp.rows)
    for (Index c : cp.cols) pb.add(r, c);
  std::vector<Index> iy, iv;
  beam_.surface_unknowns(iy, iv);
  for (size_t k = 0; k < iy.size(); ++k) {
    for (Index r : cp.rows) {
      pb.add(r, iy[k]);
      pb.add(r, iv[k]);
    }
    for (Index c : cp.cols) pb.add(iv[k], c);
  }
  // beam-beam couplings stay inside one element: already in the beam's own pattern.
}

void PenaltyContact::residual_direct(double t, const double* y, double* r) const {
  const State s = evaluate(t, y);
  if (!s.active) return;
  for (size_t k = 0; k < s.body->rows.size(); ++k) r[s.body->rows[k]] += s.force * s.body->gen[k];
  const SurfacePoint& sp = *s.surf;
  for (size_t k = 0; k < sp.iv.size(); ++k) r[sp.iv[k]] -= s.force * sp.N[k];
}

void PenaltyContact::jacobian_direct(double t, const double* y, JacobianSink& J) const {
  const State s = evaluate(t, y, true);
  if (!s.active_jacobian) return;
  const double k = p_.stiffness, c = p_.damping, v = body_.contact_speed();
  const ContactPoint& b = *s.body;
  const SurfacePoint& sp = *s.surf;
  // dF/d(unknown) for the body's and the element's unknowns
  std::vector<Index> col;
  std::vector<double> dF;
  for (size_t j = 0; j < b.cols.size(); ++j) {
    col.push_back(b.cols[j]);
    dF.push_back(k * b.dpos[j] + c * b.dvel[j]);
  }
  for (size_t i = 0; i < sp.iy.size(); ++i) {
    col.push_back(sp.iy[i]), dF.push_back(-k * sp.N[i] - c * v * sp.dN[i]);
    col.push_back(sp.iv[i]), dF.push_back(-c * sp.N[i]);
  }
  const size_t nb = b.cols.size();
  for (size_t j = 0; j < col.size(); ++j) {
    for (size_t q = 0; q < b.rows.size(); ++q) {
      double v_rq = b.gen[q] * dF[j];
      if (j < nb) v_rq += s.force * b.dgen[q * nb + j];  // moment arm changes with the body
      J.add(b.rows[q], col[j], v_rq);
    }
    for (size_t i = 0; i < sp.iv.size(); ++i) J.add(sp.iv[i], col[j], -sp.N[i] * dF[j]);
  }
}

void PenaltyContact::roots(double t, const double* y, const double*, double* g) const {
  const State s = evaluate(t, y);
  g[0] = s.d;
  if (p_.damping > 0) g[1] = p_.stiffness * s.d + p_.damping * s.ddot;
}

std::string PenaltyContact::root_event(int i, int direction) const {
  if (i == 0) return direction < 0 ? "contact_loss" : "contact_start";
  return direction < 0 ? "contact_force_zero" : "contact_force_positive";
}

std::vector<OutputInfo> PenaltyContact::outputs() const {
  return {{"contact_force", "N", "strip-busbar contact force (" + name() + ")"},
          {name() + "_penetration", "m", "penetration of the strip into the busbar"},
          {name() + "_x", "m", "contact point position along the busbar"}};
}

void PenaltyContact::evaluate_outputs(double t, const double* y, const double*,
                                      double* out) const {
  const State s = evaluate(t, y);
  out[0] = s.force;
  out[1] = s.d;
  out[2] = body_.contact_x(t);
}

}  // namespace pcsim
