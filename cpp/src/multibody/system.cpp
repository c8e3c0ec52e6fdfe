#include "pcsim/multibody/system.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <tuple>
#include <type_traits>

#include "pcsim/multibody/dual.hpp"

namespace pcsim::mb {

namespace {
// largest element: a 6-row joint between two bodies with kMaxModes modes each
constexpr int kMaxBlock = 13 + 2 * kMaxModes;
constexpr int kMaxLocal = 2 * kMaxBlock + 12;
// the same for bodies of up to 6 modes (the pantograph's links)
constexpr int kMidModes = 6;
constexpr int kMidLocal = 2 * (13 + 2 * kMidModes) + 12;
// Jacobians by forward AD with the narrowest dual that holds the element's unknowns: the
// cost of an operation grows with the width (a rigid body has 14 unknowns, a joint between
// two rigid bodies up to 38, one with 6-mode flexible bodies up to kMidLocal, the widest
// kMaxLocal).
using AD16 = ad::Dual<double, 16>;
using AD40 = ad::Dual<double, 40>;
using AD62 = ad::Dual<double, kMidLocal>;
using AD = ad::Dual<double, kMaxLocal>;

int n_rows(JointType t) {
  switch (t) {
    case JointType::Spherical: return 3;
    case JointType::Revolute: return 5;
    case JointType::PointInPlane: return 1;
    case JointType::Fixed: return 6;
    case JointType::Prismatic: return 5;
    case JointType::Prescribed: return 6;
    case JointType::Driven: return 1;
    case JointType::Rotor: return 6;
  }
  return 0;
}

// Two unit vectors perpendicular to h (for the revolute's two axis conditions).
void perpendiculars(const V3<double>& h, V3<double>& f, V3<double>& g) {
  const V3<double> a = std::abs(h[0]) < 0.9 ? V3<double>{1, 0, 0} : V3<double>{0, 1, 0};
  f = cross(h, a);
  const double nf = std::sqrt(dot(f, f));
  f = scale(1.0 / nf, f);
  g = cross(h, f);
}

V3<double> unit(const V3<double>& v, const char* what) {
  const double n = std::sqrt(dot(v, v));
  if (!(n > 0) || !std::isfinite(n)) throw std::invalid_argument(std::string(what) + " must be a nonzero vector");
  return scale(1.0 / n, v);
}

using M3d = M3<double>;
M3d zero3() { return M3d{{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}}; }
// sum of m a x b over points, from E = sum m a b^T
V3<double> cross_sum(const M3d& E) {
  return {E[1][2] - E[2][1], E[2][0] - E[0][2], E[0][1] - E[1][0]};
}

// Inertia shape integrals of one body (Shabana ch. 5), computed once. Sums over the mass
// points (translation) and over the nodes' rotary inertia:
//   m, Sx = sum m x, Sbar_j = sum m phi_j, Exx = sum m x x^T, Exp_j = sum m x phi_j^T,
//   Epp_jl = sum m phi_j phi_l^T, Jrot = sum I_n, IPsi_j = sum I_n psi_j,
//   Mff_jl = tr Epp_jl + sum psi_j^T I_n psi_l (the modal mass).
struct Invariants {
  int nf = 0;
  double m = 0;
  V3<double> Sx{0, 0, 0};
  std::vector<V3<double>> Sbar, IPsi;
  M3d Exx = zero3(), Jrot = zero3();
  std::vector<M3d> Exp, Epp;          // Epp[j * nf + l]
  std::vector<V3<double>> csEpp;      // cross_sum(Epp[l * nf + j]) at [l * nf + j]
  std::vector<double> Mff, K, D;      // nf x nf
  std::vector<double> Kg;             // kLoadCases x nf x nf, or empty
  std::array<bool, kLoadCases> has_case{};  // load case k has a nonzero matrix
};

Invariants invariants(const BodyParams& b) {
  Invariants I;
  const FlexibleData& f = b.flex;
  const int nf = I.nf = f.n_modes;
  I.Sbar.assign(nf, {0, 0, 0});
  I.IPsi.assign(nf, {0, 0, 0});
  I.Exp.assign(nf, zero3());
  I.Epp.assign(nf * nf, zero3());
  I.csEpp.assign(nf * nf, {0, 0, 0});
  I.Mff.assign(nf * nf, 0.0);
  if (f.empty()) {  // rigid body given by mass and inertia about its centre of mass
    I.m = b.mass;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) I.Jrot[i][k] = b.inertia[3 * i + k];
    return I;
  }
  auto phi = [&](const std::vector<double>& v, size_t n, int i, int j) { return v[(n * 3 + i) * nf + j]; };
  for (size_t n = 0; n < f.point_mass.size(); ++n) {
    const double m = f.point_mass[n];
    const V3<double>& x = f.point_x[n];
    I.m += m;
    for (int i = 0; i < 3; ++i) {
      I.Sx[i] += m * x[i];
      for (int k = 0; k < 3; ++k) I.Exx[i][k] += m * x[i] * x[k];
    }
    for (int j = 0; j < nf; ++j)
      for (int i = 0; i < 3; ++i) {
        I.Sbar[j][i] += m * phi(f.point_phi, n, i, j);
        for (int k = 0; k < 3; ++k) I.Exp[j][i][k] += m * x[i] * phi(f.point_phi, n, k, j);
        for (int l = 0; l < nf; ++l)
          for (int k = 0; k < 3; ++k)
            I.Epp[j * nf + l][i][k] += m * phi(f.point_phi, n, i, j) * phi(f.point_phi, n, k, l);
      }
  }
  for (size_t n = 0; n < f.node_x.size(); ++n) {
    const auto& In = f.node_inertia[n];
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) I.Jrot[i][k] += In[3 * i + k];
    for (int j = 0; j < nf; ++j)
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) {
          I.IPsi[j][i] += In[3 * i + k] * phi(f.node_psi, n, k, j);
          for (int l = 0; l < nf; ++l)
            I.Mff[j * nf + l] += phi(f.node_psi, n, i, j) * In[3 * i + k] * phi(f.node_psi, n, k, l);
        }
  }
  for (int j = 0; j < nf; ++j)
    for (int l = 0; l < nf; ++l) {
      const M3d& E = I.Epp[j * nf + l];
      I.Mff[j * nf + l] += E[0][0] + E[1][1] + E[2][2];
      I.csEpp[j * nf + l] = cross_sum(E);
    }
  I.K = f.stiffness;
  I.D = f.damping;
  I.Kg = f.geometric;
  if (!I.Kg.empty())
    for (int c = 0; c < kLoadCases; ++c)
      for (int k = 0; k < nf * nf; ++k) I.has_case[c] = I.has_case[c] || I.Kg[c * nf * nf + k] != 0.0;
  return I;
}

// Kinematic state of a body block in scalar T: q = [r, p, q_f], u = [v, w, u_f].
template <class T>
struct Pose {
  bool moving = false;
  int nf = 0;
  V3<T> r{T(0.0), T(0.0), T(0.0)};
  V4<T> p{T(1.0), T(0.0), T(0.0), T(0.0)};
  // the identity, rotation(p) of the p above, written out (no products on wide duals)
  M3<T> A{{{T(1.0), T(0.0), T(0.0)}, {T(0.0), T(1.0), T(0.0)}, {T(0.0), T(0.0), T(1.0)}}};
  const T* qf = nullptr;
};

// rot(p): the rotation matrix of the Euler parameters p. The members are initialised from
// q in place, not assigned over defaults: on the joints' wide duals each default costs as
// much as the copy over it.
template <class T, class Rot>
Pose<T> pose_with(bool moving, int nf, const T* q, Rot rot) {
  if (!moving) {
    Pose<T> ps;
    ps.nf = nf;
    return ps;
  }
  return Pose<T>{true, nf, V3<T>{q[0], q[1], q[2]}, V4<T>{q[3], q[4], q[5], q[6]},
                 rot(V4<T>{q[3], q[4], q[5], q[6]}), q + 7};
}
template <class T>
Pose<T> pose_of(bool moving, int nf, const T* q) {
  return pose_with(moving, nf, q, [](const V4<T>& p) { return rotation(p); });
}

// A marker on a (possibly flexible) body: its position in the body frame s(q_f), the modal
// shapes of that position (phi) and of its small rotation (psi), each [3][nf].
struct MarkerShape {
  V3<double> s0{0, 0, 0};
  std::vector<double> phi, psi;
};

MarkerShape marker_shape(const BodyParams* b, const Marker& m) {
  MarkerShape ms;
  ms.s0 = m.s;
  if (b == nullptr || m.node < 0) return ms;
  const FlexibleData& f = b->flex;
  if (m.node >= static_cast<int>(f.node_x.size()))
    throw std::invalid_argument("body '" + b->name + "': marker node " + std::to_string(m.node) +
                                " does not exist (" + std::to_string(f.node_x.size()) + " nodes)");
  // a point at offset s from the node, carried by the node's cross section: its elastic
  // displacement is phi q + (psi q) x s, i.e. shapes phi_j + psi_j x s
  const int nf = f.n_modes;
  ms.s0 = add(f.node_x[m.node], m.s);
  ms.phi.assign(f.node_phi.begin() + m.node * 3 * nf, f.node_phi.begin() + (m.node + 1) * 3 * nf);
  ms.psi.assign(f.node_psi.begin() + m.node * 3 * nf, f.node_psi.begin() + (m.node + 1) * 3 * nf);
  for (int j = 0; j < nf; ++j) {
    const V3<double> psi{ms.psi[j], ms.psi[nf + j], ms.psi[2 * nf + j]};
    const V3<double> d = cross(psi, m.s);
    for (int i = 0; i < 3; ++i) ms.phi[i * nf + j] += d[i];
  }
  return ms;
}

template <class T>
V3<T> shape_times(const std::vector<double>& sh, int nf, const T* q) {
  V3<T> v{T(0.0), T(0.0), T(0.0)};
  if (sh.empty()) return v;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < nf; ++j) ad::add_scaled(v[i], sh[i * nf + j], q[j]);
  return v;
}

// Marker position in the body frame and the world direction of a body-frame vector h at the
// marker (rotated by the body and the marker's small elastic rotation).
template <class T>
V3<T> marker_s(const MarkerShape& ms, const Pose<T>& b) {
  V3<T> s = cast3<T>(ms.s0);
  if (b.moving && b.nf) s = add(s, shape_times(ms.phi, b.nf, b.qf));
  return s;
}
// World directions of body-frame vectors at one marker: the marker's small elastic rotation
// psi q_f is formed once for all of them (a joint asks for two to six).
template <class T>
struct MarkerDirections {
  MarkerDirections(const MarkerShape& ms, const Pose<T>& b)
      : b_(b), flex_(b.moving && b.nf && !ms.psi.empty()) {
    if (flex_) th_ = shape_times(ms.psi, b.nf, b.qf);
  }
  V3<T> operator()(const V3<double>& h) const {
    V3<T> hh = cast3<T>(h);
    if (flex_) hh = add(hh, cross(th_, hh));
    return mul(b_.A, hh);
  }

 private:
  const Pose<T>& b_;
  bool flex_;
  V3<T> th_;
};

// A body's marker as a joint's Phi sees it: its world position and the world directions of
// body-frame vectors at it. PoseView forms them on the pose's own scalars (any dual).
template <class T>
struct PoseView {
  PoseView(const Pose<T>& pose, const MarkerShape& ms) : pose_(pose), ms_(ms) {}
  V3<T> position() const { return add(pose_.r, mul(pose_.A, marker_s(ms_, pose_))); }
  MarkerDirections<T> directions() const { return MarkerDirections<T>(ms_, pose_); }

 private:
  Pose<T> pose_;
  const MarkerShape& ms_;
};

// The residual's view (doubles in, the joint's kQ-wide duals over the q's of both bodies
// out): the values on doubles and the derivatives by the body's own q's (slots first ..
// first + 7 + nf) in closed form, d/dr = I, d/dp_k = (dA/dp_k) x, d/dq_f = A times the
// marker's shapes. Each is the sum the product rule forms on the wide duals, with the terms
// it adds as zeros left out and the others in the same order: the same numbers, without
// carrying kQ slots, most of them zero, through every product of the marker kinematics
// (the joints were a quarter of a rigid-flexible run: perf, 2026-12-24).
template <int kQ>
struct FastView {
  using D = ad::Dual<double, kQ>;
  FastView(bool moving, int nf, const double* q, const MarkerShape& ms, int first)
      : moving_(moving), nf_(moving ? nf : 0), first_(first), ms_(ms) {
    if (moving_) {
      using D4 = ad::Dual<double, 4>;
      const M3<D4> A4 = rotation(V4<D4>{D4::variable(q[3], 0), D4::variable(q[4], 1),
                                        D4::variable(q[5], 2), D4::variable(q[6], 3)});
      r_ = {q[0], q[1], q[2]};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          A_[i][j] = A4[i][j].v;
          for (int k = 0; k < 4; ++k) dA_[k][i][j] = A4[i][j].d[k];
        }
    }
    s_ = ms.s0;
    if (nf_) s_ = add(s_, shape_times(ms.phi, nf_, q + 7));
    flex_ = nf_ && !ms.psi.empty();
    if (flex_) th_ = shape_times(ms.psi, nf_, q + 7);
  }
  V3<D> position() const {
    const V3<double> P = add(r_, mul(A_, s_));
    V3<D> out{D(P[0]), D(P[1]), D(P[2])};
    if (!moving_) return out;
    for (int i = 0; i < 3; ++i) out[i].d[first_ + i] = 1.0;
    rotate_slots(s_, out);
    if (ms_.phi.empty()) return out;  // a marker off the FE nodes: no elastic displacement
    for (int j = 0; j < nf_; ++j) {
      const V3<double> c = mul(A_, V3<double>{ms_.phi[j], ms_.phi[nf_ + j], ms_.phi[2 * nf_ + j]});
      for (int i = 0; i < 3; ++i) out[i].d[first_ + 7 + j] = c[i];
    }
    return out;
  }
  struct Directions {
    const FastView& b;
    V3<D> operator()(const V3<double>& h) const {
      V3<double> hh = h;
      if (b.flex_) hh = add(hh, cross(b.th_, hh));
      const V3<double> w = mul(b.A_, hh);
      V3<D> out{D(w[0]), D(w[1]), D(w[2])};
      if (!b.moving_) return out;
      b.rotate_slots(hh, out);
      if (b.flex_)
        for (int j = 0; j < b.nf_; ++j) {
          const int nf = b.nf_;
          const V3<double> psi{b.ms_.psi[j], b.ms_.psi[nf + j], b.ms_.psi[2 * nf + j]};
          const V3<double> c = mul(b.A_, cross(psi, h));
          for (int i = 0; i < 3; ++i) out[i].d[b.first_ + 7 + j] = c[i];
        }
      return out;
    }
  };
  Directions directions() const { return Directions{*this}; }

 private:
  // the Euler parameters' slots of A x: (dA/dp_k) x
  void rotate_slots(const V3<double>& x, V3<D>& out) const {
    for (int k = 0; k < 4; ++k)
      for (int i = 0; i < 3; ++i)
        out[i].d[first_ + 3 + k] = dA_[k][i][0] * x[0] + dA_[k][i][1] * x[1] + dA_[k][i][2] * x[2];
  }
  bool moving_;
  int nf_;
  int first_;
  const MarkerShape& ms_;
  V3<double> r_{0.0, 0.0, 0.0};
  M3<double> A_{{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}};
  M3<double> dA_[4]{};
  V3<double> s_{0.0, 0.0, 0.0};
  bool flex_ = false;
  V3<double> th_{0.0, 0.0, 0.0};
};

}  // namespace

class Element {
 public:
  virtual ~Element() = default;
  std::vector<Index> idx;  // global unknowns = rows of the element, in local order
  // Structural nonzeros of the element's Jacobian, row-major over idx (set in build_elements)
  std::vector<char> structure;
  virtual void eval(double t, const double* y, const double* yp, double* r) const = 0;
  virtual void eval(double t, const AD16* y, const AD16* yp, AD16* r) const = 0;
  virtual void eval(double t, const AD40* y, const AD40* yp, AD40* r) const = 0;
  virtual void eval(double t, const AD62* y, const AD62* yp, AD62* r) const = 0;
  virtual void eval(double t, const AD* y, const AD* yp, AD* r) const = 0;
  // True if which unknowns the residual depends on never switches with the state (no branch
  // on an unknown): its Jacobian's structure can then be found once, by probing.
  virtual bool fixed_structure() const { return false; }
  // Otherwise: whether local row a may ever be nonzero (it then depends on every unknown).
  virtual bool row_written(int /*a*/) const { return true; }
};

namespace {

template <class Derived>
class ElementT : public Element {
 public:
  void eval(double t, const double* y, const double* yp, double* r) const override {
    static_cast<const Derived*>(this)->template run<double>(t, y, yp, r);
  }
  void eval(double t, const AD16* y, const AD16* yp, AD16* r) const override {
    static_cast<const Derived*>(this)->template run<AD16>(t, y, yp, r);
  }
  void eval(double t, const AD40* y, const AD40* yp, AD40* r) const override {
    static_cast<const Derived*>(this)->template run<AD40>(t, y, yp, r);
  }
  void eval(double t, const AD62* y, const AD62* yp, AD62* r) const override {
    static_cast<const Derived*>(this)->template run<AD62>(t, y, yp, r);
  }
  void eval(double t, const AD* y, const AD* yp, AD* r) const override {
    static_cast<const Derived*>(this)->template run<AD>(t, y, yp, r);
  }
};

template <class S>
M3<S> cast33(const M3d& M) {
  M3<S> R;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) R[i][k] = S(M[i][k]);
  return R;
}
template <class S>
M3<S> transpose(const M3<S>& M) {
  M3<S> R;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) R[i][k] = M[k][i];
  return R;
}

// Generalized inertia forces of one body from its invariants: [F_v (world); F_w (body);
// F_f (modal)] for accelerations (vd, wd, ufd) and velocities (v, w, uf) at q; the kinetic
// energy is 1/2 u^T M(q) u with M the derivative of these with respect to the accelerations.
// NM: the size of the per-mode work arrays (>= I.nf; bodies of up to 6 modes use 6, so
// that the wider limit does not make them zero twice the stack per call).
template <int NM, class S>
void inertia_forces(const Invariants& I, const M3<S>& A, const S* qf, const V3<S>& w,
                    const S* uf, const V3<S>& vd, const V3<S>& wd, const S* ufd, const V3<S>& g,
                    S* F, bool geometric = true) {
  const int nf = I.nf;
  const V3<S> a0 = mul_t(A, vd), gb = mul_t(A, g);
  V3<S> Sv = cast3<S>(I.Sx), Sbu{S(0.0), S(0.0), S(0.0)}, Sbud = Sbu, IPsiU = Sbu;
  M3<S> Ess = cast33<S>(I.Exx), P = cast33<S>(zero3());
  std::array<M3<S>, NM> G;
  for (int j = 0; j < nf; ++j) {
    Sv = add(Sv, scale(qf[j], cast3<S>(I.Sbar[j])));
    Sbu = add(Sbu, scale(uf[j], cast3<S>(I.Sbar[j])));
    Sbud = add(Sbud, scale(ufd[j], cast3<S>(I.Sbar[j])));
    IPsiU = add(IPsiU, scale(uf[j], cast3<S>(I.IPsi[j])));
    G[j] = cast33<S>(I.Exp[j]);  // G_j = sum m s phi_j^T = Exp_j + sum_l q_l Epp_lj
    for (int l = 0; l < nf; ++l)
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) G[j][a][c] = G[j][a][c] + qf[l] * S(I.Epp[l * nf + j][a][c]);
  }
  for (int j = 0; j < nf; ++j)
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) {
        Ess[a][c] = Ess[a][c] + qf[j] * (S(I.Exp[j][a][c]) + G[j][c][a]);
        P[a][c] = P[a][c] + uf[j] * G[j][c][a];
      }
  const S trE = Ess[0][0] + Ess[1][1] + Ess[2][2];
  M3<S> J;
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 3; ++c) J[a][c] = (a == c ? trE : S(0.0)) - Ess[a][c] + S(I.Jrot[a][c]);
  std::array<V3<S>, NM> Ib;  // sum m s x phi_j, plus the rotary sum I_n psi_j
  for (int j = 0; j < nf; ++j) {
    const V3<S> cs{G[j][1][2] - G[j][2][1], G[j][2][0] - G[j][0][2], G[j][0][1] - G[j][1][0]};
    Ib[j] = add(cs, cast3<S>(I.IPsi[j]));
  }
  const S m(I.m);
  // F_v = A [m a0 + wd x S + Sbar ufd + w x (w x S) + 2 w x Sbar uf - m g_b]
  V3<S> Fb = add(scale(m, sub(a0, gb)), add(cross(wd, Sv), Sbud));
  Fb = add(Fb, add(cross(w, cross(w, Sv)), scale(S(2.0), cross(w, Sbu))));
  const V3<S> Fv = mul(A, Fb);
  // F_w = S x (a0 - g_b) + J wd + sum Ib_j ufd_j + w x (J w) + 2 (w tr P - P w) + w x IPsi uf
  V3<S> Fw = add(cross(Sv, sub(a0, gb)), mul(J, wd));
  for (int j = 0; j < nf; ++j) Fw = add(Fw, scale(ufd[j], Ib[j]));
  const S trP = P[0][0] + P[1][1] + P[2][2];
  Fw = add(Fw, cross(w, mul(J, w)));
  Fw = add(Fw, scale(S(2.0), sub(scale(trP, w), mul(P, w))));
  Fw = add(Fw, cross(w, IPsiU));
  for (int k = 0; k < 3; ++k) F[k] = Fv[k], F[3 + k] = Fw[k];
  // F_f_j = Sbar_j.(a0 - g_b) + Ib_j.wd + Mff ufd + w^T G_j w - |w|^2 tr G_j
  //         + 2 w . sum_l uf_l (sum m phi_l x phi_j) + K q + D uf
  const S ww = dot(w, w);
  for (int j = 0; j < nf; ++j) {
    S f = dot(cast3<S>(I.Sbar[j]), sub(a0, gb)) + dot(Ib[j], wd);
    f = f + dot(w, mul(G[j], w)) - ww * (G[j][0][0] + G[j][1][1] + G[j][2][2]);
    V3<S> c{S(0.0), S(0.0), S(0.0)};
    for (int l = 0; l < nf; ++l) {
      f = f + S(I.Mff[j * nf + l]) * ufd[l] + S(I.K[j * nf + l]) * qf[l] + S(I.D[j * nf + l]) * uf[l];
      c = add(c, scale(uf[l], cast3<S>(I.csEpp[l * nf + j])));
    }
    F[6 + j] = f + S(2.0) * dot(w, c);
  }
  // geometric stiffening: sum_k c_k K_k q_f with the inertia-load coefficients (see
  // system.hpp); the load on a unit mass at x is -(abar + alpha x x + w x (w x x)), so a
  // unit c_k is that field's k-th term; K_k from the anchored body's axial force
  if (!geometric || I.Kg.empty()) return;
  const V3<S> ab = sub(a0, gb);
  const std::array<S, kLoadCases> c{ab[0], ab[1], ab[2], wd[0], wd[1], wd[2], w[0] * w[0],
                                    w[1] * w[1], w[2] * w[2], w[0] * w[1], w[1] * w[2], w[2] * w[0]};
  for (int k = 0; k < kLoadCases; ++k) {
    if (!I.has_case[k]) continue;
    const double* Kk = I.Kg.data() + k * nf * nf;
    for (int j = 0; j < nf; ++j) {
      S s(0.0);
      for (int l = 0; l < nf; ++l) s = s + S(Kk[j * nf + l]) * qf[l];
      F[6 + j] = F[6 + j] + c[k] * s;
    }
  }
}

// The Euler normalisation |p|^2 - 1: the body's residual row and the drift output alike.
template <class S>
S euler_normalisation(const S& p0, const S& p1, const S& p2, const S& p3) {
  return p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3 - S(1.0);
}

// Equations of one body: kinematic rows, its Newton-Euler (and modal) equations and its
// Euler normalisation. Local unknowns: q (7 + nf), u (6 + nf), mu_n (1).
class BodyElement : public ElementT<BodyElement> {
 public:
  bool fixed_structure() const override { return true; }
  BodyElement(const BodyParams& b, const V3<double>& g) : I_(invariants(b)), g_(g) {}
  template <class S>
  void run(double, const S* y, const S* yp, S* r) const {
    const int nf = I_.nf, U = 7 + nf;
    const V4<S> p{y[3], y[4], y[5], y[6]};
    const V3<S> w{y[U + 3], y[U + 4], y[U + 5]};
    const S mun = y[U + 6 + nf];
    for (int k = 0; k < 3; ++k) r[k] = yp[k] - y[U + k];
    const V4<S> pd = p_dot(p, w);
    for (int k = 0; k < 4; ++k) r[3 + k] = yp[3 + k] - pd[k] + S(2.0) * p[k] * mun;
    for (int j = 0; j < nf; ++j) r[7 + j] = yp[7 + j] - y[U + 6 + j];
    const V3<S> vd{yp[U], yp[U + 1], yp[U + 2]}, wd{yp[U + 3], yp[U + 4], yp[U + 5]};
    if (nf <= kMidModes)
      inertia_forces<kMidModes>(I_, rotation(p), y + 7, w, y + U + 6, vd, wd, yp + U + 6,
                                cast3<S>(g_), r + U);
    else
      inertia_forces<kMaxModes>(I_, rotation(p), y + 7, w, y + U + 6, vd, wd, yp + U + 6,
                                cast3<S>(g_), r + U);
    r[U + 6 + nf] = euler_normalisation(p[0], p[1], p[2], p[3]);
  }
  const Invariants& inv() const { return I_; }

 private:
  Invariants I_;
  V3<double> g_;
};

// Joint: position constraints Phi (m rows), their multipliers, and the reactions on both
// bodies. Local unknowns: body i's block if it moves, body j's block if it moves, lambda (m),
// mu (m).
class JointElement : public ElementT<JointElement> {
 public:
  bool fixed_structure() const override { return true; }
  JointElement(const JointParams& jp, const BodyParams* bi, const BodyParams* bj)
      : jp_(jp), m_(n_rows(jp.type)) {
    mi_ = bi != nullptr;
    mj_ = bj != nullptr;
    nfi_ = mi_ ? bi->flex.n_modes : 0;
    nfj_ = mj_ ? bj->flex.n_modes : 0;
    si_ = marker_shape(bi, jp.i);
    sj_ = marker_shape(bj, jp.j);
    if (jp.type == JointType::Revolute || jp.type == JointType::Rotor) {
      hi_ = unit(jp.axis_i, "revolute axis_i");
      perpendiculars(unit(jp.axis_j, "revolute axis_j"), fj_, gj_);
    }
    if (jp.type == JointType::Rotor) {
      V3<double> g;
      perpendiculars(hi_, fi_, g);
      if (!(std::isfinite(jp.offset) && std::isfinite(jp.speed) && std::isfinite(jp.ramp_time) &&
            jp.ramp_time >= 0))
        throw std::invalid_argument("joint '" + jp.name +
                                    "': rotor offset and speed must be finite, ramp_time >= 0");
    }
    if (jp.type == JointType::PointInPlane) nj_ = unit(jp.axis_j, "point-in-plane normal");
    if (jp.type == JointType::Driven) nj_ = unit(jp.axis_j, "driven axis");
    if (jp.type == JointType::Prismatic) perpendiculars(unit(jp.axis_j, "prismatic axis"), fj_, gj_);
    if (jp.type == JointType::Fixed || jp.type == JointType::Prismatic ||
        jp.type == JointType::Prescribed) {
      // body i's axes as seen from body j at t0: the three orientation conditions keep
      // (A_i x_i) . (A_j y_j) = 0, (A_i y_i) . (A_j z_j) = 0, (A_i z_i) . (A_j x_j) = 0 with
      // (x_j, y_j, z_j) = columns of the relative rotation
      const M3<double> R = rotation(jp.rel_orientation);
      for (int k = 0; k < 3; ++k) rel_[k] = {R[0][k], R[1][k], R[2][k]};
    }
  }
  int bi() const { return mi_ ? 13 + 2 * nfi_ : 0; }
  int bj() const { return mj_ ? 13 + 2 * nfj_ : 0; }
  int n_local() const { return bi() + bj() + 2 * m_; }

  // Three conditions that fix the relative orientation (satisfied at the reference).
  template <class D, class DI, class DJ>
  void orientation(const DI& di, const DJ& dj, D* out) const {
    const V3<double> ex{1, 0, 0}, ey{0, 1, 0}, ez{0, 0, 1};
    const V3<D> xi = di(ex), yi = di(ey), zi = di(ez);
    const V3<D> yj = dj(rel_[1]), zj = dj(rel_[2]), xj = dj(rel_[0]);
    out[0] = dot(xi, yj);
    out[1] = dot(yi, zj);
    out[2] = dot(zi, xj);
  }

  // bi, bj: the markers' views (PoseView, FastView)
  template <class D, class BI, class BJ>
  void phi(const BI& bi, const BJ& bj, const D& t, D* out) const {
    const V3<D> Pi = bi.position();
    V3<D> Pj = bj.position();
    if (jp_.type == JointType::Prescribed)
      for (int k = 0; k < 3; ++k)
        Pj[k] = Pj[k] + D(jp_.amplitude[k]) *
                            sin(D(2 * M_PI * jp_.frequency[k]) * t + D(jp_.phase[k]));
    const V3<D> d = sub(Pi, Pj);
    switch (jp_.type) {
      case JointType::Spherical:
        for (int k = 0; k < 3; ++k) out[k] = d[k];
        break;
      case JointType::Revolute:
      case JointType::Rotor: {
        for (int k = 0; k < 3; ++k) out[k] = d[k];
        const auto di = bi.directions();
        const auto dj = bj.directions();
        const V3<D> h = di(hi_);
        const V3<D> F = dj(fj_), G = dj(gj_);
        out[3] = dot(h, F);
        out[4] = dot(h, G);
        if (jp_.type == JointType::Rotor) {
          // f_i at angle theta from f_j about the axis: sin(angle - theta) = 0
          const V3<D> f = di(fi_);
          const D th = rotor_angle(t);
          out[5] = dot(f, G) * cos(th) - dot(f, F) * sin(th);
        }
        break;
      }
      case JointType::PointInPlane:
        out[0] = dot(bj.directions()(nj_), d);
        break;
      case JointType::Driven:
        out[0] = dot(bj.directions()(nj_), d) - D(jp_.offset) - D(jp_.speed) * t;
        break;
      case JointType::Fixed:
      case JointType::Prescribed:
        for (int k = 0; k < 3; ++k) out[k] = d[k];
        orientation(bi.directions(), bj.directions(), out + 3);
        break;
      case JointType::Prismatic: {
        const auto dj = bj.directions();
        out[0] = dot(dj(fj_), d);
        out[1] = dot(dj(gj_), d);
        orientation(bi.directions(), dj, out + 2);
        break;
      }
    }
  }

  // Rotor angle: the spin-up of Kane, Ryan & Banerjee (1987), theta' rising smoothly (zero
  // angular acceleration at both ends of the ramp) from 0 to `speed` over `ramp_time`
  template <class D>
  D rotor_angle(const D& t) const {
    const double T = jp_.ramp_time, w = jp_.speed;
    if (!(T > 0) || ad::value(t) >= T) return D(jp_.offset) + D(w) * (t - D(T / 2));
    const double c = T / (2 * M_PI);
    return D(jp_.offset) + D(w / T) * (t * t * D(0.5) + D(c * c) * (cos(t * D(1.0 / c)) - D(1.0)));
  }

  template <class S>
  void run(double t, const S* y, const S* yp, S* r) const {
    // inner duals over the q's of both bodies and t (for Phi_t of driven joints), in the
    // narrowest of a few widths that holds them: the unused slots cost as much as the used
    // ones (a body on the ground needs 8, two rigid bodies 15, a rigid body and a link of
    // 4 or 5 modes 19 or 20, two such links 23 or 25)
    const int n = (mi_ ? 7 + nfi_ : 0) + (mj_ ? 7 + nfj_ : 0) + 1;
    if (n <= 8)
      run_q<S, 8>(t, y, yp, r);
    else if (n <= 15)
      run_q<S, 15>(t, y, yp, r);
    else if (n <= 20)
      run_q<S, 20>(t, y, yp, r);
    else if (n <= 2 * (7 + 4) + 1)
      run_q<S, 2 * (7 + 4) + 1>(t, y, yp, r);
    else if (n <= 2 * (7 + kMidModes) + 1)
      run_q<S, 2 * (7 + kMidModes) + 1>(t, y, yp, r);
    else
      run_q<S, 2 * (7 + kMaxModes) + 1>(t, y, yp, r);
  }
  // Phi and its q- and t-derivatives (inner duals, width kQ) with the outer scalar S.
  // For the residual (S = double) Phi is evaluated on the inner duals, from the markers'
  // positions and directions with their q-derivatives in closed form (FastView). For a
  // Jacobian (S a dual over the element's local unknowns) evaluating Phi on Dual<S, kQ>
  // carried the outer derivatives of every local unknown (up to 40 or more) through the
  // whole joint geometry, although Phi depends on the q's alone: that was 8.5 ms of the
  // rigid study case's 8.7 ms Jacobian (measured: 3.3 ms with this). Instead Phi is
  // evaluated on doubles with the second level over the q's alone (width nq < kQ), and the
  // derivatives by the local unknowns follow by the chain rule, d/dy_n = sum_j d/dq_j *
  // dq_j/dy_n: still AD, nothing written by hand, and with the Jacobian's unit seeds the
  // very same numbers.
  template <class S, int kQ>
  void phi_q(double t, const S* y, ad::Dual<S, kQ>* ph) const {
    using D = ad::Dual<S, kQ>;
    const int nqi = mi_ ? 7 + nfi_ : 0, nqj = mj_ ? 7 + nfj_ : 0;
    const int oi = 0, oj = bi(), tvar = nqi + nqj;
    if constexpr (std::is_same_v<S, double>) {
      phi(FastView<kQ>(mi_, nfi_, y + oi, si_, 0), FastView<kQ>(mj_, nfj_, y + oj, sj_, nqi),
          D::variable(S(t), tvar), ph);
    } else {
      // the layout of Dual<S, kQ> with S narrowed to the q's (t is no unknown): every
      // operation acts slot by slot, so the q slots get the same values, bit for bit
      using In = ad::Dual<double, kQ - 1>;
      using H = ad::Dual<In, kQ>;
      std::array<H, 7 + kMaxModes> qi, qj;
      for (int k = 0; k < nqi; ++k) qi[k] = H::variable(In::variable(ad::value(y[oi + k]), k), k);
      for (int k = 0; k < nqj; ++k)
        qj[k] = H::variable(In::variable(ad::value(y[oj + k]), nqi + k), nqi + k);
      H h[6];
      phi(PoseView<H>(pose_of<H>(mi_, nfi_, qi.data()), si_),
          PoseView<H>(pose_of<H>(mj_, nfj_, qj.data()), sj_), H::variable(In(t), tvar), h);
      static_assert(std::is_same_v<decltype(ad::value(S{})), double>,
                    "S: a first-order dual over doubles");
      constexpr int N = static_cast<int>(std::tuple_size_v<decltype(S{}.d)>);
      for (int c = 0; c < m_; ++c) {
        ph[c] = D(S(h[c].v.v));
        for (int i = 0; i < kQ; ++i) ph[c].d[i] = S(h[c].d[i].v);
      }
      for (int j = 0; j < nqi + nqj; ++j) {
        const S& q = j < nqi ? y[oi + j] : y[oj + j - nqi];
        for (int n = 0; n < N; ++n) {
          const double s = q.d[n];
          if (s == 0.0) continue;  // the Jacobian's seeds: one nonzero per q
          for (int c = 0; c < m_; ++c) {
            ph[c].v.d[n] += h[c].v.d[j] * s;
            for (int i = 0; i < kQ; ++i) ph[c].d[i].d[n] += h[c].d[i].d[j] * s;
          }
        }
      }
    }
  }
  template <class S, int kQ>
  void run_q(double t, const S* y, const S*, S* r) const {
    using D = ad::Dual<S, kQ>;
    const int nqi = mi_ ? 7 + nfi_ : 0, nqj = mj_ ? 7 + nfj_ : 0;
    const int oi = 0, oj = bi(), ol = bi() + bj(), om = ol + m_, tvar = nqi + nqj;
    D ph[6];
    phi_q<S, kQ>(t, y, ph);
    for (int k = 0; k < n_local(); ++k) r[k] = S(0.0);
    // q' of each moving body, T(q) u = [v; p_dot(p, w); u_f]
    auto qdot = [&](int o, int nf, std::array<S, 7 + kMaxModes>& qd) {
      const int U = o + 7 + nf;
      const V4<S> p{y[o + 3], y[o + 4], y[o + 5], y[o + 6]};
      const V4<S> pd = p_dot(p, V3<S>{y[U + 3], y[U + 4], y[U + 5]});
      for (int k = 0; k < 3; ++k) qd[k] = y[U + k];
      for (int k = 0; k < 4; ++k) qd[3 + k] = pd[k];
      for (int j = 0; j < nf; ++j) qd[7 + j] = y[U + 6 + j];
    };
    std::array<S, 7 + kMaxModes> qdi{}, qdj{};
    if (mi_) qdot(oi, nfi_, qdi);
    if (mj_) qdot(oj, nfj_, qdj);
    for (int c = 0; c < m_; ++c) {
      const S mu = y[om + c];
      S rate = ph[c].d[tvar];  // Phi_t
      for (int k = 0; k < nqi; ++k) {
        r[oi + k] += ph[c].d[k] * mu;  // Phi_q^T mu on the q rows
        rate += ph[c].d[k] * qdi[k];
      }
      for (int k = 0; k < nqj; ++k) {
        r[oj + k] += ph[c].d[nqi + k] * mu;
        rate += ph[c].d[nqi + k] * qdj[k];
      }
      r[ol + c] = rate;      // velocity level: Phi_q T u
      r[om + c] = ph[c].v;   // position level
    }
    // reactions (Phi_q T)^T lambda on the u rows: translational and modal parts as they are,
    // rotational part through 1/2 Lbar(p)
    auto react = [&](int o, int nf, int shift) {
      std::array<S, 7 + kMaxModes> g{};
      for (int c = 0; c < m_; ++c)
        for (int k = 0; k < 7 + nf; ++k) g[k] += ph[c].d[shift + k] * y[ol + c];
      const int U = o + 7 + nf;
      for (int k = 0; k < 3; ++k) r[U + k] += g[k];
      const V4<S> p{y[o + 3], y[o + 4], y[o + 5], y[o + 6]};
      const V3<S> tq = half_L(p, V4<S>{g[3], g[4], g[5], g[6]});
      for (int k = 0; k < 3; ++k) r[U + 3 + k] += tq[k];
      for (int j = 0; j < nf; ++j) r[U + 6 + j] += g[7 + j];
    };
    if (mi_) react(oi, nfi_, 0);
    if (mj_) react(oj, nfj_, nqi);
  }

  // Phi alone on doubles (local unknowns as in run): the constraint_violation output's, at
  // every output time, without the q-derivatives and reactions of the residual's evaluation
  void violation(double t, const double* y, double* out) const {
    phi(PoseView<double>(pose_of<double>(mi_, nfi_, y), si_),
        PoseView<double>(pose_of<double>(mj_, nfj_, y + bi()), sj_), t, out);
  }

  int rows() const { return m_; }
  bool moving_i() const { return mi_; }
  bool moving_j() const { return mj_; }

 private:
  JointParams jp_;
  int m_;
  bool mi_ = false, mj_ = false;
  int nfi_ = 0, nfj_ = 0;
  MarkerShape si_, sj_;
  V3<double> hi_{}, fi_{}, fj_{}, gj_{}, nj_{};
  std::array<V3<double>, 3> rel_{};
};

// World position and velocity of a marker from a body block [q, u].
template <class S>
void marker_state(const MarkerShape& ms, bool moving, int nf, const S* blk, V3<S>& P, V3<S>& Pd,
                  V3<S>& s, M3<S>& A) {
  const Pose<S> b = pose_of<S>(moving, nf, blk);
  s = marker_s(ms, b);
  A = b.A;
  P = add(b.r, mul(b.A, s));
  Pd = {S(0.0), S(0.0), S(0.0)};
  if (!moving) return;
  const int U = 7 + nf;
  const V3<S> w{blk[U + 3], blk[U + 4], blk[U + 5]};
  V3<S> rel = cross(w, s);
  if (nf) rel = add(rel, shape_times(ms.phi, nf, blk + U + 6));
  Pd = add(V3<S>{blk[U], blk[U + 1], blk[U + 2]}, mul(b.A, rel));
}

// r[u rows of the block] -= generalized force of a world force F at the marker.
template <class S>
void apply_force(const MarkerShape& ms, int nf, const V3<S>& s, const M3<S>& A, const V3<S>& F,
                 S* r_u) {
  const V3<S> Fb = mul_t(A, F);
  const V3<S> n = cross(s, Fb);  // body-frame moment about the frame origin
  for (int k = 0; k < 3; ++k) r_u[k] -= F[k], r_u[3 + k] -= n[k];
  if (ms.phi.empty()) return;
  for (int j = 0; j < nf; ++j) {
    S g(0.0);
    for (int k = 0; k < 3; ++k) g = g + S(ms.phi[k * nf + j]) * Fb[k];
    r_u[6 + j] -= g;
  }
}

// Force element on the u rows of one or two bodies. Local unknowns: body i's block, body j's.
class ForceElement : public ElementT<ForceElement> {
 public:
  bool fixed_structure() const override { return true; }
  ForceElement(const ForceParams& f, const BodyParams* bi, const BodyParams* bj) : f_(f) {
    mi_ = bi != nullptr;
    mj_ = bj != nullptr && !f.point_force;
    nfi_ = mi_ ? bi->flex.n_modes : 0;
    nfj_ = mj_ ? bj->flex.n_modes : 0;
    si_ = marker_shape(bi, f.i);
    sj_ = marker_shape(mj_ ? bj : nullptr, f.j);
  }
  void set_preload(double preload) { f_.preload = preload; }
  int bi() const { return mi_ ? 13 + 2 * nfi_ : 0; }
  int bj() const { return mj_ ? 13 + 2 * nfj_ : 0; }
  int n_local() const { return bi() + bj(); }
  template <class S>
  void run(double, const S* y, const S*, S* r) const {
    for (int k = 0; k < n_local(); ++k) r[k] = S(0.0);
    const int oi = 0, oj = bi();
    V3<S> Pi, Pdi, sI, Pj, Pdj, sJ;
    M3<S> Ai, Aj;
    marker_state(si_, mi_, nfi_, y + oi, Pi, Pdi, sI, Ai);
    marker_state(sj_, mj_, nfj_, y + oj, Pj, Pdj, sJ, Aj);
    V3<S> Fi;  // world force on marker i (the opposite acts on marker j)
    if (f_.point_force) {
      Fi = cast3<S>(f_.force);
    } else if (f_.bushing) {
      const V3<S> rel = mul_t(Aj, sub(Pi, Pj));
      const V3<S> d = sub(rel, cast3<S>(f_.offset));
      V3<S> dd = mul_t(Aj, sub(Pdi, Pdj));
      if (mj_) {
        const int U = oj + 7 + nfj_;
        dd = sub(dd, cross(V3<S>{y[U + 3], y[U + 4], y[U + 5]}, rel));
      }
      V3<S> Fb;
      for (int k = 0; k < 3; ++k)
        Fb[k] = S(f_.preload3[k]) - S(f_.k3[k]) * d[k] - S(f_.c3[k]) * dd[k];
      Fi = mul(Aj, Fb);
    } else {
      const V3<S> d = sub(Pi, Pj);
      const V3<S> dd = sub(Pdi, Pdj);
      const S l = sqrt(dot(d, d));
      const S ld = dot(d, dd) / l;
      const S f = S(f_.stiffness) * (l - S(f_.free_length)) + S(f_.damping) * ld + S(f_.preload);
      Fi = scale(-f / l, d);  // tension pulls i toward j
    }
    if (mi_) apply_force(si_, nfi_, sI, Ai, Fi, r + oi + 7 + nfi_);
    if (mj_) apply_force(sj_, nfj_, sJ, Aj, scale(S(-1.0), Fi), r + oj + 7 + nfj_);
  }
  bool moving_i() const { return mi_; }
  bool moving_j() const { return mj_; }

 private:
  ForceParams f_;
  bool mi_ = false, mj_ = false;
  int nfi_ = 0, nfj_ = 0;
  MarkerShape si_, sj_;
};

template <class S>
void profile_at(const Profile* pr, const S& x, S& h, S& dh) {
  h = S(0.0), dh = S(0.0);
  if (pr == nullptr) return;
  const double u = (ad::value(x) - pr->x0) / pr->dx;
  const long n = static_cast<long>(pr->values.size());
  if (!(u > 0)) {
    h = S(pr->values.front());
    return;
  }
  if (u >= n - 1) {
    h = S(pr->values.back());
    return;
  }
  const long k = static_cast<long>(u);
  const S t = (x - S(pr->x0 + k * pr->dx)) / S(pr->dx);
  const S t2 = t * t, t3 = t2 * t;
  const double y0 = pr->values[k], y1 = pr->values[k + 1];
  const double m0 = pr->slopes[k] * pr->dx, m1 = pr->slopes[k + 1] * pr->dx;
  h = S(y0) * (S(2.0) * t3 - S(3.0) * t2 + S(1.0)) + S(m0) * (t3 - S(2.0) * t2 + t) +
      S(y1) * (S(-2.0) * t3 + S(3.0) * t2) + S(m1) * (t3 - t2);
  dh = (S(y0) * (S(6.0) * t2 - S(6.0) * t) + S(m0) * (S(3.0) * t2 - S(4.0) * t + S(1.0)) +
        S(y1) * (S(-6.0) * t2 + S(6.0) * t) + S(m1) * (S(3.0) * t2 - S(2.0) * t)) / S(pr->dx);
}

// Tire forces of one wheel on its body. Local unknowns: the body block.
class TireElement : public ElementT<TireElement> {
 public:
  // the wheel's u rows and, on a flexible girder, the two force rows; never the q rows
  bool row_written(int a) const override { return (a >= 7 && a < 13) || a == 15 || a == 17; }
  // linked: the surface is carried by a flexible girder; local unknowns 13..17 are then its
  // displacement along the tire's normal at the contact, that displacement's material rate,
  // the tire's force along the girder's deflection direction `own`, the surface's velocity
  // along `other` (the other bending plane, tangential to the surface: it enters the slip),
  // and the tire's force along `other` (rows of the girder coupling; this element writes the
  // two force components, negated, into the force rows).
  TireElement(const TireParams& tp, const Profile* pr, bool linked = false,
              V3<double> own = {0, 0, 0}, V3<double> other = {0, 0, 0})
      : tp_(tp), pr_(pr), linked_(linked), own_(own), other_(other) {}
  template <class S>
  void forces(const S* y, tire::UaContactKinematics<S>& k, tire::UaTireForces<S>& f,
              V3<S>& Fw, V3<S>& Mw, V3<S>& arm, M3<S>& A) const {
    const Pose<S> b = pose_of<S>(true, 0, y);
    A = b.A;
    const V3<S> s = cast3<S>(tp_.wheel.s);
    const V3<S> w{y[10], y[11], y[12]};
    tire::UaContactInput<S> c;
    c.centre = add(b.r, mul(b.A, s));
    c.velocity = add(V3<S>{y[7], y[8], y[9]}, mul(b.A, cross(w, s)));
    if (linked_) c.velocity = sub(c.velocity, scale(y[16], cast3<S>(other_)));  // vs the face
    c.axis = mul(b.A, cast3<S>(tp_.axis));
    c.carrier_omega = mul(b.A, w);
    c.normal = tp_.normal;
    c.track = tp_.track;
    S h, dh;
    profile_at(pr_, S(dot(cast3<S>(tp_.track), c.centre) + S(tp_.profile_shift)), h, dh);
    c.height = S(tp_.surface) + h;
    c.slope = dh;
    if (linked_) c.height = c.height + y[13], c.height_rate = y[14];
    k = tire::ua_contact_kinematics(tp_.law, c);
    // free rolling: the spin that makes the tread speed equal the contact point's
    c.spin = k.V_x / k.R_e;
    k = tire::ua_contact_kinematics(tp_.law, c);
    f = tire::ua_tire(tp_.law, k.input);
    Fw = add(add(scale(f.Fx + f.Frr, k.x), scale(f.Fy, k.y)), scale(f.Fz, k.n));
    Mw = scale(f.Mz, k.n);
    arm = mul_t(b.A, sub(k.point, b.r));
  }
  template <class S>
  void run(double, const S* y, const S*, S* r) const {
    for (int q = 0; q < 13; ++q) r[q] = S(0.0);
    tire::UaContactKinematics<S> k;
    tire::UaTireForces<S> f;
    V3<S> Fw, Mw, arm;
    M3<S> A;
    forces(y, k, f, Fw, Mw, arm, A);
    const V3<S> n = add(cross(arm, mul_t(A, Fw)), mul_t(A, Mw));
    for (int q = 0; q < 3; ++q) r[7 + q] -= Fw[q], r[10 + q] -= n[q];
    if (linked_) {
      r[13] = r[14] = r[16] = S(0.0);
      r[15] = -dot(Fw, cast3<S>(own_));
      r[17] = -dot(Fw, cast3<S>(other_));
    }
  }
  bool linked() const { return linked_; }

 private:
  TireParams tp_;
  const Profile* pr_;
  bool linked_;
  V3<double> own_, other_;
};

void check_flex(const BodyParams& b) {
  const FlexibleData& f = b.flex;
  const std::string who = "body '" + b.name + "': flex.";
  const int nf = f.n_modes;
  if (nf < 0 || nf > kMaxModes)
    throw std::invalid_argument(who + "n_modes must be in [0, " + std::to_string(kMaxModes) + "]");
  const size_t np = f.point_mass.size(), nn = f.node_x.size();
  if (np == 0) throw std::invalid_argument(who + "point_mass: a flexible body needs mass points");
  auto need = [&](size_t got, size_t want, const char* what) {
    if (got != want)
      throw std::invalid_argument(who + what + ": expected " + std::to_string(want) +
                                  " values, got " + std::to_string(got));
  };
  need(f.point_x.size(), np, "point_x");
  need(f.point_phi.size(), np * 3 * nf, "point_phi");
  need(f.node_phi.size(), nn * 3 * nf, "node_phi");
  need(f.node_psi.size(), nn * 3 * nf, "node_psi");
  need(f.node_inertia.size(), nn, "node_inertia");
  need(f.stiffness.size(), nf * nf, "stiffness");
  need(f.damping.size(), nf * nf, "damping");
  if (!f.q0.empty()) need(f.q0.size(), nf, "q0");
  if (!f.geometric.empty()) need(f.geometric.size(), kLoadCases * nf * nf, "geometric");
  if (!f.u0.empty()) need(f.u0.size(), nf, "u0");
  for (double m : f.point_mass)
    if (!(m > 0) || !std::isfinite(m)) throw std::invalid_argument(who + "point_mass: must be > 0");
  auto finite = [&](const std::vector<double>& v, const char* what) {
    for (double x : v)
      if (!std::isfinite(x)) throw std::invalid_argument(who + what + ": must be finite");
  };
  finite(f.point_phi, "point_phi");
  finite(f.node_phi, "node_phi");
  finite(f.node_psi, "node_psi");
  finite(f.stiffness, "stiffness");
  finite(f.damping, "damping");
  finite(f.geometric, "geometric");
  for (auto& x : f.point_x) finite({x[0], x[1], x[2]}, "point_x");
  for (auto& x : f.node_x) finite({x[0], x[1], x[2]}, "node_x");
  for (auto& I : f.node_inertia) finite(std::vector<double>(I.begin(), I.end()), "node_inertia");
  for (int j = 0; j < nf; ++j)
    if (!(f.stiffness[j * nf + j] >= 0) || !(f.damping[j * nf + j] >= 0))
      throw std::invalid_argument(who + "stiffness/damping: diagonal must be >= 0");
}

}  // namespace

MultibodySystem::MultibodySystem(std::string name, V3<double> gravity)
    : Component(std::move(name)), gravity_(gravity) {}
MultibodySystem::~MultibodySystem() = default;

int MultibodySystem::add_body(const BodyParams& b) {
  if (b.flex.empty()) {
    if (b.flex.n_modes != 0)
      throw std::invalid_argument("body '" + b.name + "': flex.n_modes > 0 needs mass points and nodes");
    if (!(b.mass > 0) || !std::isfinite(b.mass))
      throw std::invalid_argument("body '" + b.name + "': mass must be > 0");
    for (double v : b.inertia)
      if (!std::isfinite(v)) throw std::invalid_argument("body '" + b.name + "': inertia must be finite");
    if (!(b.inertia[0] > 0 && b.inertia[4] > 0 && b.inertia[8] > 0))
      throw std::invalid_argument("body '" + b.name + "': principal inertias must be > 0");
  } else {
    check_flex(b);
  }
  const double pn = std::sqrt(b.p0[0] * b.p0[0] + b.p0[1] * b.p0[1] + b.p0[2] * b.p0[2] + b.p0[3] * b.p0[3]);
  if (std::abs(pn - 1) > 1e-9)
    throw std::invalid_argument("body '" + b.name + "': Euler parameters p0 must have unit norm");
  bodies_.push_back(b);
  block_.push_back(n_block_);
  n_block_ += 13 + 2 * b.flex.n_modes;
  elements_.clear();
  return n_bodies() - 1;
}

int MultibodySystem::add_joint(const JointParams& j) {
  for (int b : {j.i.body, j.j.body})
    if (b != kGround && (b < 0 || b >= n_bodies()))
      throw std::invalid_argument("joint '" + j.name + "': unknown body index " + std::to_string(b));
  if (j.i.body == j.j.body) throw std::invalid_argument("joint '" + j.name + "': joins a body to itself");
  if (j.type == JointType::Driven && !(std::isfinite(j.speed) && std::isfinite(j.offset)))
    throw std::invalid_argument("joint '" + j.name + "': speed and offset must be finite");
  // validates the markers (node indices) now rather than at assembly
  JointElement probe(j, j.i.body == kGround ? nullptr : &bodies_[j.i.body],
                     j.j.body == kGround ? nullptr : &bodies_[j.j.body]);
  joints_.push_back(j);
  n_constraints_ += n_rows(j.type);
  elements_.clear();
  return static_cast<int>(joints_.size()) - 1;
}

int MultibodySystem::add_force(const ForceParams& f) {
  for (int b : {f.i.body, f.j.body})
    if (b != kGround && (b < 0 || b >= n_bodies()))
      throw std::invalid_argument("force '" + f.name + "': unknown body index " + std::to_string(b));
  if (f.stiffness < 0 || f.damping < 0)
    throw std::invalid_argument("force '" + f.name + "': stiffness and damping must be >= 0");
  for (int k = 0; k < 3; ++k)
    if (!(f.k3[k] >= 0) || !(f.c3[k] >= 0) || !std::isfinite(f.k3[k]) || !std::isfinite(f.c3[k]))
      throw std::invalid_argument("force '" + f.name + "': k3 and c3 must be finite and >= 0");
  if (f.bushing && f.point_force)
    throw std::invalid_argument("force '" + f.name + "': bushing and point_force exclude each other");
  ForceElement probe(f, f.i.body == kGround ? nullptr : &bodies_[f.i.body],
                     f.j.body == kGround ? nullptr : &bodies_[f.j.body]);
  forces_.push_back(f);
  elements_.clear();
  return static_cast<int>(forces_.size()) - 1;
}

int MultibodySystem::add_sensor(const SensorParams& s) {
  if (s.at.body < 0 || s.at.body >= n_bodies())
    throw std::invalid_argument("sensor '" + s.name + "': must be on a body of the system");
  marker_shape(&bodies_[s.at.body], s.at);
  sensors_.push_back(s);
  return static_cast<int>(sensors_.size()) - 1;
}

int MultibodySystem::add_profile(double x0, double dx, const std::vector<double>& values) {
  if (!std::isfinite(x0) || !(dx > 0) || !std::isfinite(dx))
    throw std::invalid_argument("profile: x0 must be finite and dx > 0");
  if (values.size() < 3) throw std::invalid_argument("profile: needs at least 3 samples");
  for (double v : values)
    if (!std::isfinite(v)) throw std::invalid_argument("profile: values must be finite");
  Profile p;
  p.x0 = x0, p.dx = dx, p.values = values;
  const size_t n = values.size();
  p.slopes.resize(n);
  // np.gradient(values, dx, edge_order=2)
  for (size_t k = 1; k + 1 < n; ++k) p.slopes[k] = (values[k + 1] - values[k - 1]) / (2 * dx);
  p.slopes[0] = (-3 * values[0] + 4 * values[1] - values[2]) / (2 * dx);
  p.slopes[n - 1] = (3 * values[n - 1] - 4 * values[n - 2] + values[n - 3]) / (2 * dx);
  profiles_.push_back(std::move(p));
  elements_.clear();
  return static_cast<int>(profiles_.size()) - 1;
}

void MultibodySystem::link_tire_surface(int tire, const Component* owner, Index local,
                                        V3<double> own, V3<double> other) {
  if (tire < 0 || tire >= static_cast<int>(tires_.size()))
    throw std::invalid_argument("link_tire_surface: unknown tire " + std::to_string(tire));
  if (tire_links_.size() < tires_.size()) tire_links_.resize(tires_.size());
  tire_links_[tire] = {owner, local, unit(own, "link direction"), unit(other, "link direction")};
  elements_.clear();
}

int MultibodySystem::add_tire(const TireParams& t) {
  if (t.wheel.body < 0 || t.wheel.body >= n_bodies())
    throw std::invalid_argument("tire '" + t.name + "': wheel must be on a body of the system");
  if (n_modes(t.wheel.body) != 0 || !bodies_[t.wheel.body].flex.empty())
    throw std::invalid_argument("tire '" + t.name + "': the wheel's body must be rigid");
  if (t.profile < -1 || t.profile >= static_cast<int>(profiles_.size()))
    throw std::invalid_argument("tire '" + t.name + "': unknown profile " + std::to_string(t.profile));
  if (!std::isfinite(t.surface) || !std::isfinite(t.profile_shift))
    throw std::invalid_argument("tire '" + t.name + "': surface and profile_shift must be finite");
  const V3<double> n = unit(t.normal, "tire normal"), x = unit(t.track, "tire track");
  if (std::abs(dot(n, x)) > 1e-9)
    throw std::invalid_argument("tire '" + t.name + "': track must be orthogonal to normal");
  unit(t.axis, "tire axis");
  try {
    tire::validate(t.law);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("tire '" + t.name + "': " + e.what());
  }
  TireParams c = t;
  c.normal = n, c.track = x, c.axis = unit(t.axis, "tire axis");
  tires_.push_back(c);
  elements_.clear();
  return static_cast<int>(tires_.size()) - 1;
}

int MultibodySystem::force_index(const std::string& name) const {
  for (size_t k = 0; k < forces_.size(); ++k)
    if (forces_[k].name == name) return static_cast<int>(k);
  return -1;
}

void MultibodySystem::set_force_preload(int force, double preload) {
  if (force < 0 || force >= static_cast<int>(forces_.size()))
    throw std::invalid_argument("set_force_preload: unknown force index " + std::to_string(force));
  if (!std::isfinite(preload))
    throw std::invalid_argument("force '" + forces_[force].name + "': preload must be finite");
  forces_[force].preload = preload;
  // the built element too: its structure does not depend on the preload
  if (!elements_.empty() && force < static_cast<int>(force_elements_.size()) &&
      force_elements_[force] != nullptr)
    static_cast<ForceElement*>(force_elements_[force])->set_preload(preload);
}

double MultibodySystem::force_preload(int force) const {
  if (force < 0 || force >= static_cast<int>(forces_.size()))
    throw std::invalid_argument("force_preload: unknown force index " + std::to_string(force));
  return forces_[force].preload;
}

std::string MultibodySystem::describe_unknown(Index local) const {
  static const char* q_names[7] = {"x", "y", "z", "e0", "e1", "e2", "e3"};
  static const char* u_names[6] = {"v_x", "v_y", "v_z", "w_x", "w_y", "w_z"};
  for (int b = 0; b < n_bodies(); ++b) {
    const Index k = local - block_[b];
    if (k < 0 || k >= block_size(b)) continue;
    const int nq = 7 + n_modes(b);
    const std::string body = name() + " body '" + bodies_[b].name + "' ";
    if (k < nq) return body + (k < 7 ? q_names[k] : "mode " + std::to_string(k - 7)) +
                       " (kinematic row)";
    const Index ku = k - nq;
    return body + (ku < 6 ? u_names[ku] : "mode rate " + std::to_string(ku - 6)) +
           " (momentum row)";
  }
  const Index c = local - n_block_;
  if (c < 2 * n_constraints_) return name() + " constraint row " + std::to_string(c % n_constraints_);
  return name() + " Euler-parameter normalisation of body " +
         std::to_string(c - 2 * n_constraints_);
}

Index MultibodySystem::size() const { return n_block_ + 2 * n_constraints_ + n_bodies(); }

void MultibodySystem::differential_ids(double* id) const {
  for (Index k = 0; k < size(); ++k) id[k] = k < n_block_ ? 1.0 : 0.0;
}

void MultibodySystem::unknown_kinds(int* kind) const {
  for (Index k = 0; k < size(); ++k) kind[k] = 2;
  for (int b = 0; b < n_bodies(); ++b) {
    const int nq = 7 + n_modes(b);
    // q = (r, e, q_f), u = (v, w, u_f): e orientation (3), w angular velocity (4), u_f
    // modal rates (5)
    for (int k = 0; k < block_size(b); ++k)
      kind[block_[b] + k] = k < nq ? (k >= 3 && k < 7 ? 3 : 0)
                                   : (k >= nq + 6 ? 5 : (k >= nq + 3 ? 4 : 1));
  }
}

void MultibodySystem::initial_guess(double* y) const {
  std::fill(y, y + size(), 0.0);
  for (int b = 0; b < n_bodies(); ++b) {
    const auto& B = bodies_[b];
    const int nf = n_modes(b), U = 7 + nf;
    double* q = y + block_[b];
    for (int k = 0; k < 3; ++k) q[k] = B.r0[k], q[U + k] = B.v0[k], q[U + 3 + k] = B.w0[k];
    for (int k = 0; k < 4; ++k) q[3 + k] = B.p0[k];
    for (int j = 0; j < nf; ++j) {
      if (!B.flex.q0.empty()) q[7 + j] = B.flex.q0[j];
      if (!B.flex.u0.empty()) q[U + 6 + j] = B.flex.u0[j];
    }
  }
}

namespace {
// f(Type<ADn>{}) with the narrowest local dual that holds an element of n unknowns
template <class T>
struct Type {
  using type = T;
};
template <class F>
decltype(auto) with_local_duals(size_t n, F&& f) {
  if (n <= 16) return f(Type<AD16>{});
  if (n <= 40) return f(Type<AD40>{});
  if (n <= static_cast<size_t>(kMidLocal)) return f(Type<AD62>{});
  return f(Type<AD>{});
}

// The structural nonzeros of an element's Jacobian, nz[a * n + k] for row a and unknown k:
// its automatic-differentiation partials by y and by y' at two generic points (pseudo-random
// with a fixed seed, so the pattern is the same every run), where a partial that is not
// identically zero is nonzero (so is a NaN; in a row with an infinite entry every nonzero
// one counts). Full local blocks made KLU factor the half of them that are structurally
// zero (a joint's position rows do not depend on the velocities, a body's kinematic rows on
// no velocity but their own).
template <class ADn>
std::vector<char> structural_entries(const Element& e) {
  const int n = static_cast<int>(e.idx.size());
  std::vector<char> nz(static_cast<size_t>(n) * n, 0);
  std::mt19937 gen(20261223);
  std::uniform_real_distribution<double> mag(0.5, 1.5);
  std::vector<ADn> yl(n), ypl(n), rl(n);
  std::vector<double> yv(n), ypv(n);
  for (int probe = 0; probe < 2; ++probe) {
    for (int k = 0; k < n; ++k) {
      yv[k] = (gen() & 1 ? 1.0 : -1.0) * mag(gen);
      ypv[k] = (gen() & 1 ? 1.0 : -1.0) * mag(gen);
    }
    for (int by_rate = 0; by_rate < 2; ++by_rate) {
      for (int k = 0; k < n; ++k) {
        yl[k] = by_rate ? ADn(yv[k]) : ADn::variable(yv[k], k);
        ypl[k] = by_rate ? ADn::variable(ypv[k], k) : ADn(ypv[k]);
      }
      e.eval(0.37 + probe, yl.data(), ypl.data(), rl.data());
      for (int a = 0; a < n; ++a) {
        // below 1e-13 of the row's largest: the round-off of an identically zero partial
        // (e.g. 1e-19 against 1), which would make the pattern depend on the machine
        double big = 0;
        for (int k = 0; k < n; ++k) big = std::max(big, std::abs(rl[a].d[k]));
        for (int k = 0; k < n; ++k) {
          const double d = rl[a].d[k];
          if (d != 0.0 && (!std::isfinite(d) || !std::isfinite(big) || std::abs(d) > 1e-13 * big))
            nz[a * n + k] = 1;
        }
      }
    }
  }
  return nz;
}
}  // namespace

void MultibodySystem::build_elements() const {
  if (built_offset_ == offset() && !elements_.empty()) return;
  elements_.clear();
  const Index nb = n_bodies(), lam0 = offset() + n_block_, mu0 = lam0 + n_constraints_,
              mun0 = mu0 + n_constraints_;
  auto body_idx = [&](int b, std::vector<Index>& v) {
    for (int k = 0; k < block_size(b); ++k) v.push_back(offset() + block_[b] + k);
  };
  auto body_ptr = [&](int b) { return b == kGround ? nullptr : &bodies_[b]; };
  for (int b = 0; b < nb; ++b) {
    auto e = std::make_unique<BodyElement>(bodies_[b], gravity_);
    body_idx(b, e->idx);
    e->idx.push_back(mun0 + b);
    elements_.push_back(std::move(e));
  }
  Index c0 = 0;
  for (auto& jp : joints_) {
    auto e = std::make_unique<JointElement>(jp, body_ptr(jp.i.body), body_ptr(jp.j.body));
    if (e->moving_i()) body_idx(jp.i.body, e->idx);
    if (e->moving_j()) body_idx(jp.j.body, e->idx);
    for (int c = 0; c < e->rows(); ++c) e->idx.push_back(lam0 + c0 + c);
    for (int c = 0; c < e->rows(); ++c) e->idx.push_back(mu0 + c0 + c);
    c0 += e->rows();
    elements_.push_back(std::move(e));
  }
  force_elements_.assign(forces_.size(), nullptr);
  for (size_t k = 0; k < forces_.size(); ++k) {
    const auto& fp = forces_[k];
    auto e = std::make_unique<ForceElement>(fp, body_ptr(fp.i.body), body_ptr(fp.j.body));
    if (e->moving_i()) body_idx(fp.i.body, e->idx);
    if (e->moving_j()) body_idx(fp.j.body, e->idx);
    if (!e->idx.empty()) {
      force_elements_[k] = e.get();
      elements_.push_back(std::move(e));
    }
  }
  for (size_t i = 0; i < tires_.size(); ++i) {
    const auto& tp = tires_[i];
    const bool linked = i < tire_links_.size() && tire_links_[i].owner != nullptr;
    const TireLink lk = linked ? tire_links_[i] : TireLink{};
    auto e = std::make_unique<TireElement>(tp, tp.profile >= 0 ? &profiles_[tp.profile] : nullptr,
                                           linked, lk.own, lk.other);
    body_idx(tp.wheel.body, e->idx);
    if (linked)
      for (int k = 0; k < 5; ++k) e->idx.push_back(lk.owner->offset() + lk.local + k);
    elements_.push_back(std::move(e));
  }
  for (auto& e : elements_) {
    const size_t n = e->idx.size();
    if (n > static_cast<size_t>(kMaxLocal)) throw std::logic_error("element too large");
    if (!e->fixed_structure()) {  // tires: contact on or off changes what they depend on
      e->structure.assign(n * n, 0);
      for (size_t a = 0; a < n; ++a)
        if (e->row_written(static_cast<int>(a))) std::fill_n(e->structure.begin() + a * n, n, 1);
      continue;
    }
    e->structure = with_local_duals(n, [&](auto ad) {
      return structural_entries<typename decltype(ad)::type>(*e);
    });
  }
  built_offset_ = offset();
}

void MultibodySystem::pattern(PatternBuilder& p) const {
  build_elements();
  for (auto& e : elements_) {
    const int n = static_cast<int>(e->idx.size());
    for (int a = 0; a < n; ++a)
      for (int k = 0; k < n; ++k)
        if (e->structure[a * n + k] && e->idx[a] >= 0 && e->idx[k] >= 0) p.add(e->idx[a], e->idx[k]);
  }
}

void MultibodySystem::residual(double t, const double* y, const double* yp, double* r) const {
  build_elements();
  double yl[kMaxLocal], ypl[kMaxLocal], rl[kMaxLocal];
  for (auto& e : elements_) {
    const size_t n = e->idx.size();
    for (size_t k = 0; k < n; ++k) yl[k] = y[e->idx[k]], ypl[k] = yp[e->idx[k]];
    e->eval(t, yl, ypl, rl);
    for (size_t k = 0; k < n; ++k) r[e->idx[k]] += rl[k];
  }
}

namespace {
template <class ADn>
void element_jacobian(const Element& e, double t, const double* y, const double* yp, double cj,
                      JacobianSink& J) {
  const int n = static_cast<int>(e.idx.size());
  std::vector<ADn> yl(n), ypl(n), rl(n);  // wide duals: keep off the stack
  for (int k = 0; k < n; ++k) {
    yl[k] = ADn::variable(y[e.idx[k]], k);
    ypl[k] = ADn(yp[e.idx[k]]);
    ypl[k].d[k] = cj;  // seeds dF/dy + cj dF/dy' in one pass
  }
  e.eval(t, yl.data(), ypl.data(), rl.data());
  // outside the structure a partial is round-off of an identically zero one
  for (int a = 0; a < n; ++a)
    for (int k = 0; k < n; ++k)
      if (rl[a].d[k] != 0.0 && e.structure[a * n + k])
        J.add(e.idx[a], e.idx[k], rl[a].d[k]);
}
}  // namespace

void MultibodySystem::jacobian(double t, const double* y, const double* yp, double cj,
                               JacobianSink& J) const {
  build_elements();
  for (auto& e : elements_) {
    with_local_duals(e->idx.size(), [&](auto ad) {
      element_jacobian<typename decltype(ad)::type>(*e, t, y, yp, cj, J);
    });
  }
}

std::vector<double> MultibodySystem::position_constraints(const double* y, double t) const {
  build_elements();
  // the joints' Phi on doubles alone and the Euler normalisations: a full element evaluation
  // (inertia forces, Phi's q-derivatives, reactions) at every output time was 8 % of a
  // rigid-flexible car run at 1 ms outputs
  std::vector<double> out(n_constraints_ + n_bodies());
  double yl[kMaxLocal];
  Index c0 = 0;
  // elements are ordered bodies, joints, forces, tires (build_elements)
  for (size_t i = bodies_.size(); i < bodies_.size() + joints_.size(); ++i) {
    const auto& e = static_cast<const JointElement&>(*elements_[i]);
    for (size_t k = 0; k < e.idx.size(); ++k) yl[k] = y[e.idx[k]];
    e.violation(t, yl, out.data() + c0);
    c0 += e.rows();
  }
  for (size_t i = 0; i < bodies_.size(); ++i) {
    const auto& ix = elements_[i]->idx;
    out[c0 + i] = euler_normalisation(y[ix[3]], y[ix[4]], y[ix[5]], y[ix[6]]);
  }
  return out;
}

double MultibodySystem::constraint_violation(const double* y, double t) const {
  double worst = 0;
  for (double v : position_constraints(y, t)) worst = std::max(worst, std::abs(v));
  return worst;
}

std::vector<double> MultibodySystem::mass_matrix(int b, const double* y) const {
  if (b < 0 || b >= n_bodies()) throw std::invalid_argument("mass_matrix: unknown body");
  build_elements();  // the first n_bodies() elements are the bodies, with their invariants
  const Invariants& I = static_cast<const BodyElement&>(*elements_[b]).inv();
  const int nf = I.nf, n = 6 + nf;
  using D1 = ad::Dual<double, 6 + kMaxModes>;
  const double* q = y + q_index(b);
  const M3<D1> A = rotation(V4<D1>{D1(q[3]), D1(q[4]), D1(q[5]), D1(q[6])});
  std::array<D1, kMaxModes> qf, uf, ufd;
  for (int j = 0; j < nf; ++j) qf[j] = D1(q[7 + j]), uf[j] = D1(0.0), ufd[j] = D1::variable(0.0, 6 + j);
  const V3<D1> vd{D1::variable(0.0, 0), D1::variable(0.0, 1), D1::variable(0.0, 2)};
  const V3<D1> wd{D1::variable(0.0, 3), D1::variable(0.0, 4), D1::variable(0.0, 5)};
  const V3<D1> z{D1(0.0), D1(0.0), D1(0.0)};
  std::array<D1, 6 + kMaxModes> F;
  // the mass matrix proper: the geometric stiffness's acceleration-dependent load terms
  // (stiffness, not inertia) are left out
  inertia_forces<kMaxModes>(I, A, qf.data(), z, uf.data(), vd, wd, ufd.data(), z, F.data(), false);
  std::vector<double> M(n * n);
  for (int a = 0; a < n; ++a)
    for (int c = 0; c < n; ++c) M[a * n + c] = F[a].d[c];
  return M;
}

double MultibodySystem::kinetic_energy(const double* y) const {
  double T = 0;
  for (int b = 0; b < n_bodies(); ++b) {
    const std::vector<double> M = mass_matrix(b, y);
    const int n = 6 + n_modes(b);
    const double* u = y + u_index(b);
    for (int a = 0; a < n; ++a)
      for (int c = 0; c < n; ++c) T += 0.5 * u[a] * M[a * n + c] * u[c];
  }
  return T;
}

std::vector<OutputInfo> MultibodySystem::outputs() const {
  std::vector<OutputInfo> o;
  const char* qn[7] = {"x", "y", "z", "e0", "e1", "e2", "e3"};
  for (int b = 0; b < n_bodies(); ++b) {
    const auto& B = bodies_[b];
    const std::string what = B.flex.empty() ? "COM position " : "frame origin ";
    for (int k = 0; k < 7; ++k)
      o.push_back({name() + "_" + B.name + "_" + qn[k], k < 3 ? "m" : "-",
                   (k < 3 ? what : std::string("Euler parameter ")) + qn[k] + " of " + B.name});
    for (int j = 0; j < n_modes(b); ++j)
      o.push_back({name() + "_" + B.name + "_q" + std::to_string(j + 1), "-",
                   "modal coordinate " + std::to_string(j + 1) + " of " + B.name});
  }
  o.push_back({name() + "_constraint_violation", "m", "largest |Phi| of joints and normalisations"});
  for (auto& t : tires_) {
    o.push_back({name() + "_" + t.name + "_Fz", "N", "normal force of tire " + t.name});
    o.push_back({name() + "_" + t.name + "_Fy", "N", "lateral force of tire " + t.name});
    o.push_back({name() + "_" + t.name + "_delta", "m", "deflection of tire " + t.name});
  }
  const char* ax[3] = {"x", "y", "z"};
  for (auto& s : sensors_)
    for (int kind = 0; kind < 3; ++kind)
      for (int k = 0; k < 3; ++k) {
        const char* unit = kind == 0 ? "m" : kind == 1 ? "m/s" : "m/s^2";
        const char* q = kind == 0 ? "position" : kind == 1 ? "velocity" : "acceleration";
        const char* pre = kind == 0 ? "" : kind == 1 ? "v" : "a";
        o.push_back({name() + "_" + s.name + "_" + pre + ax[k], unit,
                     std::string("world ") + q + " " + ax[k] + " of sensor " + s.name});
      }
  return o;
}

void MultibodySystem::evaluate_outputs(double t, const double* y, const double* yp, double* out) const {
  int o = 0;
  for (int b = 0; b < n_bodies(); ++b)
    for (int k = 0; k < 7 + n_modes(b); ++k) out[o++] = y[q_index(b) + k];
  out[o++] = constraint_violation(y, t);
  const size_t first_tire = elements_.size() - tires_.size();  // tires come last
  for (size_t i = 0; i < tires_.size(); ++i) {
    const auto& e = static_cast<const TireElement&>(*elements_[first_tire + i]);
    tire::UaContactKinematics<double> k;
    tire::UaTireForces<double> f;
    V3<double> Fw, Mw, arm;
    M3<double> A;
    double yl[18];
    for (size_t j = 0; j < e.idx.size() && j < 18; ++j) yl[j] = y[e.idx[j]];
    e.forces(yl, k, f, Fw, Mw, arm, A);
    out[o++] = f.Fz, out[o++] = f.Fy, out[o++] = k.input.delta;
  }
  for (auto& sn : sensors_) {
    // acceleration by differentiating the velocity along (y, y'): one dual direction
    const int b = sn.at.body, n = block_size(b);
    using D1 = ad::Dual<double, 1>;
    std::vector<D1> blk(n);
    for (int k = 0; k < n; ++k) {
      blk[k] = D1(y[q_index(b) + k]);
      blk[k].d[0] = yp[q_index(b) + k];
    }
    const MarkerShape ms = marker_shape(&bodies_[b], sn.at);
    V3<D1> P, Pd, s;
    M3<D1> A;
    marker_state(ms, true, n_modes(b), blk.data(), P, Pd, s, A);
    for (int k = 0; k < 3; ++k) out[o + k] = P[k].v, out[o + 3 + k] = Pd[k].v, out[o + 6 + k] = Pd[k].d[0];
    o += 9;
  }
}

struct MarkerContactShape {
  MarkerShape ms;
};

MarkerContact::MarkerContact(const MultibodySystem& system, Marker marker, double x0, double speed)
    : system_(system), marker_(marker), x0_(x0), speed_(speed) {
  if (marker.body < 0 || marker.body >= system.n_bodies())
    throw std::invalid_argument("contact marker: must be on a body of the system");
  if (!std::isfinite(x0) || !std::isfinite(speed))
    throw std::invalid_argument("contact marker: x0 and speed must be finite");
  shape_ = std::make_shared<const MarkerContactShape>(
      MarkerContactShape{marker_shape(&system.body(marker.body), marker)});
}

void MarkerContact::contact_structure(ContactPoint& cp) const {
  const int b = marker_.body, n = system_.block_size(b), nu = 6 + system_.n_modes(b);
  const Index q0 = system_.q_index(b), u0 = system_.u_index(b);
  cp.cols.clear();
  cp.rows.clear();
  for (int k = 0; k < n; ++k) cp.cols.push_back(q0 + k);
  for (int k = 0; k < nu; ++k) cp.rows.push_back(u0 + k);
  cp.dpos.assign(n, 0.0);
  cp.dvel.assign(n, 0.0);
  cp.gen.assign(nu, 0.0);
  cp.dgen.assign(nu * n, 0.0);
}

namespace {
// The marker's lateral position, velocity and reaction, with their derivatives over the body
// block if D is a dual (of width >= the block), on doubles (values only: the residual's) if
// D is double, the duals' values being these very numbers.
template <class D, int N>
void marker_contact_point(const MultibodySystem& system_, const Marker& marker_,
                          const MarkerShape& ms, const double* y, ContactPoint& cp) {
  constexpr bool gradients = !std::is_same_v<D, double>;
  const int b = marker_.body, nf = system_.n_modes(b), n = system_.block_size(b), nu = 6 + nf;
  const double* blk = y + system_.q_index(b);
  std::array<D, N> x;
  for (int k = 0; k < n; ++k) {
    if constexpr (gradients)
      x[k] = D::variable(blk[k], k);
    else
      x[k] = blk[k];
  }
  V3<D> P, Pd, s;
  M3<D> A;
  marker_state(ms, true, nf, x.data(), P, Pd, s, A);
  // reaction -F e_y at the marker: r_u += F [e_y; s x A^T e_y; phi^T A^T e_y]
  std::array<D, 6 + kMaxModes> gen;
  for (auto& g : gen) g = D(0.0);
  apply_force(ms, nf, s, A, V3<D>{D(0.0), D(-1.0), D(0.0)}, gen.data());
  cp.pos = ad::value(P[1]);
  cp.vel = ad::value(Pd[1]);
  for (int r = 0; r < nu; ++r) cp.gen[r] = ad::value(gen[r]);
  if constexpr (gradients) {
    for (int k = 0; k < n; ++k) {
      cp.dpos[k] = P[1].d[k];
      cp.dvel[k] = Pd[1].d[k];
    }
    for (int r = 0; r < nu; ++r)
      for (int k = 0; k < n; ++k) cp.dgen[r * n + k] = gen[r].d[k];
  }
}
}  // namespace

void MarkerContact::contact_point(double, const double* y, ContactPoint& cp) const {
  const int n = system_.block_size(marker_.body);
  if (static_cast<int>(cp.cols.size()) != n) contact_structure(cp);
  if (n <= 13 + 2 * kMidModes)
    marker_contact_point<ad::Dual<double, 13 + 2 * kMidModes>, 13 + 2 * kMidModes>(
        system_, marker_, shape_->ms, y, cp);
  else
    marker_contact_point<ad::Dual<double, kMaxBlock>, kMaxBlock>(system_, marker_, shape_->ms, y,
                                                                 cp);
}

void MarkerContact::contact_values(double, const double* y, ContactPoint& cp) const {
  if (static_cast<int>(cp.cols.size()) != system_.block_size(marker_.body)) contact_structure(cp);
  marker_contact_point<double, kMaxBlock>(system_, marker_, shape_->ms, y, cp);
}

}  // namespace pcsim::mb
