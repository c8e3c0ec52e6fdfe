#include "pcsim/busbar/busbar.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>

namespace pcsim {

namespace {
// Consistent mass of a Hermite element (dofs v_i, theta_i, v_j, theta_j).
void element_mass(double m, double l, double Me[4][4]) {
  const double mm = m * l / 420.0, l2 = l * l;
  const double v[4][4] = {{156 * mm, 22 * l * mm, 54 * mm, -13 * l * mm},
                          {22 * l * mm, 4 * l2 * mm, 13 * l * mm, -3 * l2 * mm},
                          {54 * mm, 13 * l * mm, 156 * mm, -22 * l * mm},
                          {-13 * l * mm, -3 * l2 * mm, -22 * l * mm, 4 * l2 * mm}};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) Me[i][j] = v[i][j];
}

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// r += D x (D n x n, row-major) by Eigen's blocked product: a plain dot-product loop is one
// serial chain of additions (not reordered without -ffast-math), several times slower on a
// window's ~200 modes
void add_product(double* r, const std::vector<double>& D, const double* x, Index n) {
  Eigen::Map<Eigen::VectorXd>(r, n).noalias() +=
      Eigen::Map<const RowMajorMatrix>(D.data(), n, n) * Eigen::Map<const Eigen::VectorXd>(x, n);
}

// D += c pa pb^T (n x n, row-major): a nodal coupling c between two dofs in modal coordinates
void add_outer(std::vector<double>& D, const double* pa, const double* pb, double c, Index n) {
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) D[i * n + j] += pa[i] * c * pb[j];
}
}  // namespace

void hermite(double xi, double l, std::array<double, 4>& N, std::array<double, 4>& dN) {
  const double x2 = xi * xi, x3 = x2 * xi;
  N = {1 - 3 * x2 + 2 * x3, l * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, l * (x3 - x2)};
  dN = {(-6 * xi + 6 * x2) / l, 1 - 4 * xi + 3 * x2, (6 * xi - 6 * x2) / l, 3 * x2 - 2 * xi};
}

double BracketLine::value(double x) const {
  if (y.empty()) return 0.0;
  const double u = (x - x0) / dx;
  if (!(u > 0)) return y.front();
  const size_t k = static_cast<size_t>(u);
  if (k + 1 >= y.size()) return y.back();
  const double f = u - static_cast<double>(k);
  return (1 - f) * y[k] + f * y[k + 1];
}

double BracketLine::slope(double x) const {
  if (y.size() < 2) return 0.0;
  const double u = (x - x0) / dx;
  if (!(u > 0) || u >= static_cast<double>(y.size() - 1)) return 0.0;  // flat continuation
  const size_t k = static_cast<size_t>(u);
  return (y[k + 1] - y[k]) / dx;
}

namespace {
std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

Busbar::Busbar(std::string name, BusbarParams p) : Component(std::move(name)), p_(std::move(p)) {
  const auto& x = p_.node_x;
  if (x.size() < 2) throw std::invalid_argument("busbar: needs at least one element (2 nodes)");
  for (size_t i = 0; i + 1 < x.size(); ++i)
    if (!(x[i + 1] > x[i]) || !std::isfinite(x[i + 1]))
      throw std::invalid_argument("busbar: node positions must be finite and strictly increasing");
  if (!(p_.EI > 0) || !std::isfinite(p_.EI)) throw std::invalid_argument("busbar: EI must be > 0");
  if (!(p_.mass_per_length > 0) || !std::isfinite(p_.mass_per_length))
    throw std::invalid_argument("busbar: mass_per_length must be > 0");
  if (p_.rayleigh_alpha < 0 || p_.rayleigh_beta < 0)
    throw std::invalid_argument("busbar: Rayleigh coefficients must be >= 0");

  const Index nn = n_nodes();
  std::vector<bool> fixed(2 * nn, false);
  auto apply_end = [&](BeamEnd e, Index node) {
    if (e == BeamEnd::Pinned || e == BeamEnd::Clamped) fixed[2 * node] = true;
    if (e == BeamEnd::Clamped) fixed[2 * node + 1] = true;
  };
  apply_end(p_.left_end, 0);
  apply_end(p_.right_end, nn - 1);
  const double tol = 1e-9 * (x.back() - x.front());
  support_at_node_.assign(x.size(), -1);
  for (auto& s : p_.supports) {
    auto it = std::lower_bound(x.begin(), x.end(), s.x - tol);
    if (it == x.end() || std::abs(*it - s.x) > tol)
      throw std::invalid_argument("busbar: support at x = " + fmt(s.x) +
                                  " m is not at a mesh node");
    if (s.stiffness < 0 || s.damping < 0 || s.mass < 0 || s.rotational_stiffness < 0)
      throw std::invalid_argument("busbar: support at x = " + fmt(s.x) +
                                  " m has a negative stiffness, damping or mass");
    Index node = it - x.begin();
    support_node_.push_back(node);
    support_at_node_[node] = static_cast<Index>(support_node_.size()) - 1;
    if (s.rigid) fixed[2 * node] = true;
  }
  const auto& w = p_.window;
  if (w.enabled) {
    const double l0 = x[1] - x[0], len = x.back() - x.front();
    for (size_t i = 0; i + 1 < x.size(); ++i)
      if (std::abs(x[i + 1] - x[i] - l0) > 1e-9 * len)
        throw std::invalid_argument("busbar window: needs a uniform mesh");
    shift_nodes_ = static_cast<Index>(std::llround(w.shift_length / l0));
    if (!(w.shift_length > 0) || std::abs(shift_nodes_ * l0 - w.shift_length) > 1e-9 * len ||
        shift_nodes_ >= nn - 1)
      throw std::invalid_argument(
          "busbar window: the shift must be a whole number of elements, shorter than the window");
    if (!(w.speed > 0) || !std::isfinite(w.speed))
      throw std::invalid_argument("busbar window: the load speed must be > 0");
    if (w.lag < 0 || w.max_shifts < 0 || !std::isfinite(w.start))
      throw std::invalid_argument("busbar window: lag and max_shifts must be >= 0");
    const double len_w = x.back() - x.front();
    if (!(w.sponge_back >= 0 && w.sponge_front >= 0 && w.sponge_damping >= 0) ||
        !std::isfinite(w.sponge_damping) || w.sponge_back + w.sponge_front > len_w)
      throw std::invalid_argument(
          "busbar window: sponge lengths and damping must be >= 0, the layers inside the window");
    if (!(w.static_end_length >= 0) || !std::isfinite(w.static_end_length) ||
        !(w.line_length >= 0) || !std::isfinite(w.line_length))
      throw std::invalid_argument(
          "busbar window: the static ends' length and the line length must be >= 0");
    // periodicity: every support shifted by one window step lands on an identical support
    for (auto& s : p_.supports) {
      const double xs = s.x + w.shift_length;
      if (xs > x.back() + tol) continue;
      bool found = false;
      for (auto& q : p_.supports)
        found = found || (std::abs(q.x - xs) <= tol && q.stiffness == s.stiffness &&
                          q.damping == s.damping && q.mass == s.mass &&
                          q.rotational_stiffness == s.rotational_stiffness && q.rigid == s.rigid);
      if (!found)
        throw std::invalid_argument("busbar window: supports are not periodic with the shift length");
    }
    origin_ = w.start;
  }
  const auto& bl = p_.brackets;
  if (!bl.empty()) {
    if (!(bl.dx > 0) || !std::isfinite(bl.dx) || !std::isfinite(bl.x0))
      throw std::invalid_argument("busbar: bracket line needs a finite x0 and dx > 0");
    for (double v : bl.y)
      if (!std::isfinite(v)) throw std::invalid_argument("busbar: bracket line values must be finite");
  }
  free_.assign(2 * nn, -1);
  for (Index d = 0; d < 2 * nn; ++d)
    if (!fixed[d]) free_[d] = n_free_++, dof_of_free_.push_back(d);
  if (n_free_ == 0) throw std::invalid_argument("busbar: every dof is fixed");
  setup_sponges();
  update_brackets();
  update_static_ends();
  setup_modes();
}

void Busbar::setup_modes() {
  const auto& m = p_.modes;
  if (m.empty()) return;
  const Index n = static_cast<Index>(m.omega.size()), nn = n_nodes();
  if (m.damping.size() != static_cast<size_t>(n * n) ||
      m.shapes.size() != static_cast<size_t>(n_free_ * n) ||
      m.static_y.size() != static_cast<size_t>(n_free_) ||
      m.flexibility.size() != static_cast<size_t>(16 * n_elements()))
    throw std::invalid_argument(
        "busbar modes: expected " + std::to_string(n) + " x " + std::to_string(n) +
        " dampings, " + std::to_string(n_free_) +
        " x " + std::to_string(n) + " shapes, " + std::to_string(n_free_) + " static values and " +
        std::to_string(16 * n_elements()) + " flexibility entries");
  for (Index i = 0; i < n; ++i)
    if (!(m.omega[i] > 0) || !std::isfinite(m.omega[i]) || !(m.damping[i * n + i] >= 0))
      throw std::invalid_argument("busbar modes: mode " + std::to_string(i + 1) +
                                  ": omega must be > 0 and finite, its damping >= 0");
  for (const auto* v : {&m.damping, &m.shapes, &m.static_y, &m.flexibility})
    for (double a : *v)
      if (!std::isfinite(a)) throw std::invalid_argument("busbar modes: values must be finite");
  if (m.quasi_static < 0 || m.quasi_static > n)
    throw std::invalid_argument("busbar modes: quasi_static must be in [0, " + std::to_string(n) + "]");
  n_modes_ = n;
  dense_damping_ = false;
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j) dense_damping_ = dense_damping_ || (i != j && m.damping[i * n + j] != 0);
  node_shapes_.assign(2 * nn * n, 0.0);
  node_static_.assign(2 * nn, 0.0);
  for (Index d = 0; d < 2 * nn; ++d) {
    if (free_[d] < 0) {
      node_static_[d] = fixed_value(d);
      continue;
    }
    node_static_[d] = m.static_y[free_[d]];
    for (Index i = 0; i < n; ++i) node_shapes_[d * n + i] = m.shapes[free_[d] * n + i];
  }
  if (!p_.window.enabled) return;
  // the layers in modal coordinates, sum over their elements of Phi_e^T C_e Phi_e, as
  // Phi_L^T (C_L Phi_L) over each layer's node dofs L: one dense product (element by element,
  // 16 rank-one updates of n x n each, it took 0.5 s for a 60-span window's 220 modes)
  mw_ = ModalWindow{};
  for (const bool front : {false, true}) {
    auto& D = front ? mw_.sponge_front : mw_.sponge_back;
    D.assign(n * n, 0.0);
    std::vector<Index> dofs, local(2 * nn, -1);
    for (const auto& se : sponge_)
      if (se.front == front)
        for (int a = 0; a < 4; ++a)
          if (local[2 * se.element + a] < 0) {
            local[2 * se.element + a] = static_cast<Index>(dofs.size());
            dofs.push_back(2 * se.element + a);
          }
    if (dofs.empty()) continue;
    const Index nl = static_cast<Index>(dofs.size());
    RowMajorMatrix phi(nl, n), cphi = RowMajorMatrix::Zero(nl, n);
    for (Index k = 0; k < nl; ++k)
      phi.row(k) = Eigen::Map<const Eigen::RowVectorXd>(&node_shapes_[dofs[k] * n], n);
    for (const auto& se : sponge_)
      if (se.front == front)
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b)
            cphi.row(local[2 * se.element + a]) += se.C[a][b] * phi.row(local[2 * se.element + b]);
    Eigen::Map<RowMajorMatrix>(D.data(), n, n).noalias() = phi.transpose() * cphi;
  }
  mw_.interior_front = interior_static_end(true);
  mw_.interior_back = interior_static_end(false);
  update_modal_window();
}

Busbar::StaticEnd Busbar::interior_static_end(bool front) const {
  const auto& w = p_.window;
  if (!w.enabled || !(w.static_end_length > 0)) return StaticEnd{};
  for (const auto& sp : p_.supports)
    if (sp.rigid) return StaticEnd{};  // as update_static_ends: springs only
  const Index full = std::max<Index>(1, std::llround(w.static_end_length / element_length(0)));
  return front ? condense(n_nodes() - 1, +1, full) : condense(0, -1, full);
}

std::array<double, 4> Busbar::interior_static_end_stiffness(bool front) const {
  const StaticEnd se = interior_static_end(front);
  std::array<double, 4> S{0, 0, 0, 0};
  if (se.on)
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) S[2 * a + b] = se.S[a][b];
  return S;
}

void Busbar::update_modal_window() {
  const Index n = n_modes_, nn = n_nodes();
  // w_s: the window's static rest on its brackets and static ends as they are now
  std::vector<double> u(2 * nn, 0.0);
  for (Index d = 0; d < 2 * nn; ++d)
    if (free_[d] < 0) u[d] = fixed_value(d);
  static_rest(0, u);
  node_static_ = u;
  // the layers on now
  const bool back_on = origin_ > 0, front_on = shifts_ < p_.window.max_shifts;
  mw_.damping.assign(n * n, 0.0);
  for (Index k = 0; k < n * n; ++k)
    mw_.damping[k] = (back_on ? mw_.sponge_back[k] : 0.0) + (front_on ? mw_.sponge_front[k] : 0.0) +
                     (dense_damping_ ? p_.modes.damping[k] : 0.0);
  // no layer on (or no layers at all): the residual and the Jacobian skip the block
  mw_.damping_on = std::any_of(mw_.damping.begin(), mw_.damping.end(), [](double c) { return c != 0.0; });
  // static ends shorter than the interior ones (the line's ends within reach), or none
  mw_.stiffness.assign(n * n, 0.0);
  mw_.stiffness_on = false;
  const std::pair<const StaticEnd*, const StaticEnd*> ends[2] = {
      {&front_end_, &mw_.interior_front}, {&back_end_, &mw_.interior_back}};
  for (const auto& [now, interior] : ends) {
    const Index node = interior->on ? interior->node : now->node;
    double dS[2][2];
    bool any = false;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        dS[a][b] = (now->on ? now->S[a][b] : 0.0) - (interior->on ? interior->S[a][b] : 0.0);
        any = any || dS[a][b] != 0.0;
      }
    if (!any) continue;
    mw_.stiffness_on = true;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        add_outer(mw_.stiffness, &node_shapes_[(2 * node + a) * n],
                  &node_shapes_[(2 * node + b) * n], dS[a][b], n);
  }
}

void Busbar::modal_to_nodal(const double* eta, const double* base, std::vector<double>& u) const {
  const Index n = n_modes_, nn = n_nodes();
  u.assign(2 * nn, 0.0);
  for (Index d = 0; d < 2 * nn; ++d) {
    double v = base ? base[d] : 0.0;
    if (free_[d] >= 0) {
      const double* phi = &node_shapes_[d * n];
      for (Index k = 0; k < n; ++k) v += phi[k] * eta[k];
    }
    u[d] = v;
  }
}

void Busbar::nodal_to_modal(const std::vector<double>& x, double* eta) const {
  const Index n = n_modes_, nn = n_nodes();
  std::vector<double> mx(2 * nn, 0.0);  // M x on the free dofs
  for (Index e = 0; e < n_elements(); ++e) {
    double Me[4][4];
    element_mass(p_.mass_per_length, element_length(e), Me);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        if (free_[2 * e + j] >= 0) mx[2 * e + i] += Me[i][j] * x[2 * e + j];
  }
  for (size_t k = 0; k < p_.supports.size(); ++k) {
    const Index d = 2 * support_node_[k];
    if (free_[d] >= 0) mx[d] += p_.supports[k].mass * x[d];
  }
  for (Index k = 0; k < n; ++k) eta[k] = 0.0;
  for (Index d = 0; d < 2 * nn; ++d) {
    if (free_[d] < 0) continue;
    const double* phi = &node_shapes_[d * n];
    for (Index k = 0; k < n; ++k) eta[k] += phi[k] * mx[d];
  }
}

bool Busbar::surface(double x_line, SurfacePoint& sp) const {
  Index e;
  double xi;
  sp.on = locate(x_line, e, xi);
  sp.w0 = sp.w0_slope = sp.R = 0;
  if (!sp.on || !modal()) sp.iy.clear(), sp.iv.clear(), sp.N.clear(), sp.dN.clear();
  if (!sp.on) return false;
  std::array<double, 4> N, dN;
  hermite(xi, element_length(e), N, dN);
  if (!modal()) {
    for (int i = 0; i < 4; ++i) {
      const Index d = 2 * e + i, ky = y_index(d);
      if (ky < 0) {  // fixed dof: at its bracket (static), or zero
        sp.w0 += N[i] * fixed_value(d);
        sp.w0_slope += dN[i] * fixed_value(d);
        continue;
      }
      sp.iy.push_back(ky), sp.iv.push_back(v_index(d)), sp.N.push_back(N[i]), sp.dN.push_back(dN[i]);
    }
    return true;
  }
  const Index n = n_modes_;
  if (static_cast<Index>(sp.iy.size()) != n || sp.iy[0] != offset()) {
    sp.iy.resize(n), sp.iv.resize(n);
    for (Index k = 0; k < n; ++k) sp.iy[k] = offset() + k, sp.iv[k] = offset() + n + k;
  }
  sp.N.assign(n, 0.0), sp.dN.assign(n, 0.0);
  const double* G = &p_.modes.flexibility[16 * e];
  for (int i = 0; i < 4; ++i) {
    const Index d = 2 * e + i;
    sp.w0 += N[i] * node_static_[d];
    sp.w0_slope += dN[i] * node_static_[d];
    const double* phi = &node_shapes_[d * n];
    for (Index k = 0; k < n; ++k) sp.N[k] += N[i] * phi[k], sp.dN[k] += dN[i] * phi[k];
    for (int j = 0; j < 4; ++j) sp.R += N[i] * G[4 * i + j] * N[j];
  }
  return true;
}

void Busbar::surface_unknowns(std::vector<Index>& iy, std::vector<Index>& iv) const {
  iy.clear(), iv.clear();
  if (modal()) {
    for (Index k = 0; k < n_modes_; ++k) iy.push_back(offset() + k), iv.push_back(offset() + n_modes_ + k);
    return;
  }
  for (Index d = 0; d < 2 * n_nodes(); ++d)
    if (y_index(d) >= 0) iy.push_back(y_index(d)), iv.push_back(v_index(d));
}

void Busbar::update_brackets() {
  bracket_y_.assign(p_.supports.size(), 0.0);
  bracket_slope_.assign(p_.supports.size(), 0.0);
  fixed_value_.clear();
  fixed_load_.clear();
  if (p_.brackets.empty()) return;
  for (size_t s = 0; s < p_.supports.size(); ++s) {
    const double x = origin_ + p_.supports[s].x;
    bracket_y_[s] = p_.brackets.value(x);
    bracket_slope_[s] = p_.brackets.slope(x);
  }
  // fixed dofs (pinned/clamped ends, rigid supports) sit at their bracket
  const Index nn = n_nodes();
  fixed_value_.assign(2 * nn, 0.0);
  bool any = false;
  for (Index d = 0; d < 2 * nn; ++d) {
    if (free_[d] >= 0) continue;
    const double x = origin_ + p_.node_x[d / 2];
    fixed_value_[d] = d % 2 == 0 ? p_.brackets.value(x) : p_.brackets.slope(x);
    any = any || fixed_value_[d] != 0.0;
  }
  if (!any) return;
  // their elastic forces on the free dofs, constant: the stiffness columns of the fixed dofs
  fixed_load_.assign(n_free_, 0.0);
  for (Index e = 0; e < n_elements(); ++e) {
    double Ke[4][4];
    element_stiffness(e, Ke);
    for (int i = 0; i < 4; ++i) {
      const Index fi = free_[2 * e + i];
      if (fi < 0) continue;
      for (int j = 0; j < 4; ++j)
        if (free_[2 * e + j] < 0) fixed_load_[fi] -= Ke[i][j] * fixed_value_[2 * e + j];
    }
  }
}

void Busbar::element_stiffness(Index e, double Ke[4][4]) const {
  const double l = element_length(e), l2 = l * l;
  const double k = p_.EI / (l2 * l);
  const double v[4][4] = {{12 * k, 6 * l * k, -12 * k, 6 * l * k},
                          {6 * l * k, 4 * l2 * k, -6 * l * k, 2 * l2 * k},
                          {-12 * k, -6 * l * k, 12 * k, -6 * l * k},
                          {6 * l * k, 2 * l2 * k, -6 * l * k, 4 * l2 * k}};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) Ke[i][j] = v[i][j];
}

void Busbar::setup_sponges() {
  const auto& w = p_.window;
  sponge_.clear();
  if (!w.enabled || w.sponge_damping == 0) return;
  const double x_lo = p_.node_x.front(), x_hi = p_.node_x.back();
  for (Index e = 0; e < n_elements(); ++e) {
    // ramp at the element's midpoint; the layers move with the window
    const double xm = 0.5 * (p_.node_x[e] + p_.node_x[e + 1]);
    SpongeElement s{e, false, {}};
    double r = 0;
    if (w.sponge_back > 0 && xm < x_lo + w.sponge_back) {
      r = (x_lo + w.sponge_back - xm) / w.sponge_back;
    } else if (w.sponge_front > 0 && xm > x_hi - w.sponge_front) {
      r = (xm - (x_hi - w.sponge_front)) / w.sponge_front;
      s.front = true;
    } else {
      continue;
    }
    element_mass(p_.mass_per_length, element_length(e), s.C);
    for (auto& row : s.C)
      for (double& c : row) c *= w.sponge_damping * r * r;
    sponge_.push_back(s);
  }
}

template <class F>
void Busbar::for_each_active_sponge(F&& f) const {
  // a layer absorbs only where the window's end is not the busbar's own end
  const bool back_on = origin_ > 0, front_on = shifts_ < p_.window.max_shifts;
  for (const auto& s : sponge_) {
    if (!(s.front ? front_on : back_on)) continue;
    Index v[4];
    for (int i = 0; i < 4; ++i) v[i] = v_index(2 * s.element + i);
    f(v, s.C);
  }
}

void Busbar::residual(double, const double* y, const double*, double* r) const {
  if (modal()) {  // the brackets' offsets and the static ends' loads are in w_s
    const Index n = n_modes_, o = offset();
    if (const auto* D = modal_dense_damping()) add_product(r + o + n, *D, y + o + n, n);
    if (const auto* S = modal_dense_stiffness()) add_product(r + o + n, *S, y + o, n);
    return;
  }
  if (!p_.brackets.empty()) {  // the brackets' offsets: the support springs' other ends
    for (size_t s = 0; s < p_.supports.size(); ++s) {
      const Index node = support_node_[s];
      const Index rv = v_index(2 * node), rt = v_index(2 * node + 1);
      if (rv >= 0) r[rv] -= p_.supports[s].stiffness * bracket_y_[s];
      if (rt >= 0) r[rt] -= p_.supports[s].rotational_stiffness * bracket_slope_[s];
    }
    for (size_t i = 0; i < fixed_load_.size(); ++i) r[offset() + n_free_ + i] -= fixed_load_[i];
  }
  for (const StaticEnd* se : {&front_end_, &back_end_}) {
    if (!se->on) continue;
    const Index d = 2 * se->node;
    const double u[2] = {free_[d] >= 0 ? y[y_index(d)] : fixed_value(d),
                         free_[d + 1] >= 0 ? y[y_index(d + 1)] : fixed_value(d + 1)};
    for (int a = 0; a < 2; ++a)
      if (free_[d + a] >= 0) r[v_index(d + a)] += se->S[a][0] * u[0] + se->S[a][1] * u[1] - se->g[a];
  }
  for_each_active_sponge([&](const Index* v, const double (*C)[4]) {
    for (int i = 0; i < 4; ++i) {
      if (v[i] < 0) continue;
      double f = 0;
      for (int j = 0; j < 4; ++j)
        if (v[j] >= 0) f += C[i][j] * y[v[j]];
      r[v[i]] += f;
    }
  });
}

void Busbar::jacobian(double, const double*, const double*, double, JacobianSink& J) const {
  if (modal()) {
    const Index n = n_modes_, o = offset();
    const auto *D = modal_dense_damping(), *S = modal_dense_stiffness();
    if (!D && !S) return;
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < n; ++j) {
        if (!modal_coupling_in_jacobian(i, j)) continue;
        if (D) J.add(o + n + i, o + n + j, (*D)[i * n + j]);
        if (S) J.add(o + n + i, o + j, (*S)[i * n + j]);
      }
    return;
  }
  for (const StaticEnd* se : {&front_end_, &back_end_}) {
    if (!se->on) continue;
    const Index d = 2 * se->node;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        if (free_[d + a] >= 0 && free_[d + b] >= 0) J.add(v_index(d + a), y_index(d + b), se->S[a][b]);
  }
  for_each_active_sponge([&](const Index* v, const double (*C)[4]) {
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        if (v[i] >= 0 && v[j] >= 0) J.add(v[i], v[j], C[i][j]);
  });
}

void Busbar::differential_ids(double* id) const {
  Component::differential_ids(id);
  if (modal())  // a quasi-static mode's rate: no inertia, algebraic
    for (Index k = n_modes_ - p_.modes.quasi_static; k < n_modes_; ++k) id[n_modes_ + k] = 0.0;
}

const std::vector<double>* Busbar::modal_dense_damping() const {
  if (p_.window.enabled) return mw_.damping_on ? &mw_.damping : nullptr;
  return dense_damping_ ? &p_.modes.damping : nullptr;
}

const std::vector<double>* Busbar::modal_dense_stiffness() const {
  return p_.window.enabled && mw_.stiffness_on ? &mw_.stiffness : nullptr;
}

void Busbar::pattern(PatternBuilder& p) const {
  // the FE form's terms lie in its linear part; the modal form's dense blocks: the damping
  // (the window's, or a dense modal damping out of the linear part) and a window's stiffness
  const bool window = p_.window.enabled;
  if (!modal() || !(window || dense_damping_)) return;
  const Index n = n_modes_, o = offset();
  for (Index i = 0; i < n; ++i)
    for (Index j = 0; j < n; ++j)
      if (modal_coupling_in_jacobian(i, j)) {
        p.add(o + n + i, o + n + j);
        if (window) p.add(o + n + i, o + j);
      }
}

bool Busbar::modal_coupling_in_jacobian(Index i, Index j) const {
  const Index dynamic = n_modes_ - p_.modes.quasi_static;
  return p_.modes.exact_jacobian || i == j || i >= dynamic || j >= dynamic;
}

void Busbar::linear_part(Triplets& a0, Triplets& a1) const {
  if (modal()) {  // eta' - eta_dot = 0;  eta_dot' + C_m eta_dot + omega^2 eta = 0 (+ loads)
    const Index n = n_modes_, o = offset();
    for (Index i = 0; i < n; ++i) {
      a1.add(o + i, o + i, 1.0);
      a0.add(o + i, o + n + i, -1.0);
      if (i < n - p_.modes.quasi_static) a1.add(o + n + i, o + n + i, 1.0);
      a0.add(o + n + i, o + i, p_.modes.omega[i] * p_.modes.omega[i]);
      // a diagonal damping here; a dense one in the residual (dense_damping_)
      if (!dense_damping_ && p_.modes.damping[i * n + i] != 0)
        a0.add(o + n + i, o + n + i, p_.modes.damping[i * n + i]);
    }
    return;
  }
  const Index nf = n_free_;
  const Index oy = offset(), ov = offset() + nf;
  for (Index i = 0; i < nf; ++i) {  // kinematic rows Y' - V
    a1.add(oy + i, oy + i, 1.0);
    a0.add(oy + i, ov + i, -1.0);
  }
  const double m = p_.mass_per_length;
  const double a = p_.rayleigh_alpha, b = p_.rayleigh_beta;
  for (Index e = 0; e < n_elements(); ++e) {
    double Ke[4][4], Me[4][4];
    element_stiffness(e, Ke);
    element_mass(m, element_length(e), Me);
    const Index dofs[4] = {2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3};
    for (int i = 0; i < 4; ++i) {
      const Index ri = v_index(dofs[i]);
      if (ri < 0) continue;
      for (int j = 0; j < 4; ++j) {
        const Index cy = y_index(dofs[j]), cv = v_index(dofs[j]);
        if (cy < 0) continue;  // fixed dof: its value is zero
        a0.add(ri, cy, Ke[i][j]);
        a1.add(ri, cv, Me[i][j]);
        if (a != 0 || b != 0) a0.add(ri, cv, a * Me[i][j] + b * Ke[i][j]);
      }
    }
  }
  for (size_t s = 0; s < p_.supports.size(); ++s) {
    const auto& sp = p_.supports[s];
    const Index node = support_node_[s];
    const Index rv = v_index(2 * node), rt = v_index(2 * node + 1);
    if (rv >= 0) {
      if (sp.stiffness != 0) a0.add(rv, y_index(2 * node), sp.stiffness);
      if (sp.damping != 0) a0.add(rv, rv, sp.damping);
      if (sp.mass != 0) a1.add(rv, rv, sp.mass);
    }
    if (rt >= 0 && sp.rotational_stiffness != 0)
      a0.add(rt, y_index(2 * node + 1), sp.rotational_stiffness);
  }
}

void Busbar::update_static_ends() {
  front_end_ = back_end_ = StaticEnd{};
  const auto& w = p_.window;
  if (!w.enabled || !(w.static_end_length > 0)) return;
  for (const auto& sp : p_.supports)
    if (sp.rigid) return;
  const double l = element_length(0);
  const Index n = std::max<Index>(1, std::llround(w.static_end_length / l));
  auto room = [&](double len) { return static_cast<Index>(std::floor(len / l + 1e-9)); };
  const Index n_front = w.line_length > 0 ? std::min(n, room(w.line_length - x_end())) : n;
  const Index n_back = std::min(n, room(x_begin()));  // the line starts at 0
  front_end_ = condense(n_nodes() - 1, +1, n_front);
  back_end_ = condense(0, -1, n_back);
}

Busbar::StaticEnd Busbar::condense(Index node, int dir, Index n_el) const {
  // Node by node from the far (free) end: with S, g the part beyond node i + 1 at rest, node
  // i + 1 follows node i as u_{i+1} = A^-1 (g' - K21 u_i), A = K22 + S + D_{i+1}, so the part
  // beyond node i acts on it with (K11 - K12 A^-1 K21) u_i + K12 A^-1 g'.
  StaticEnd se;
  se.node = node;
  if (n_el <= 0) return se;
  const double l = element_length(0);
  double Ke[4][4];
  element_stiffness(0, Ke);
  Eigen::Matrix4d K;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) K(i, j) = Ke[i][j];
  // chain node i is window node node + dir * i: the element's left node ahead, its right behind
  const int a = dir > 0 ? 0 : 2, b = 2 - a;
  const Eigen::Matrix2d K11 = K.block<2, 2>(a, a), K12 = K.block<2, 2>(a, b),
                        K21 = K.block<2, 2>(b, a), K22 = K.block<2, 2>(b, b);
  Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  const Index s = shift_nodes_, last = n_nodes() - 1;
  for (Index i = n_el; i >= 1; --i) {
    const Index j = node + dir * i;
    Index jj = j;  // the window node with the same support (the busbar is periodic with s)
    if (jj > last) jj -= s * ((jj - last + s - 1) / s);
    if (jj < 0) jj += s * ((-jj + s - 1) / s);
    Eigen::Matrix2d Si = S;
    Eigen::Vector2d gi = g;
    if (const Index k = support_at_node_[jj]; k >= 0) {
      const auto& sp = p_.supports[k];
      const double x = origin_ + p_.node_x.front() + static_cast<double>(j) * l;
      Si(0, 0) += sp.stiffness, Si(1, 1) += sp.rotational_stiffness;
      gi(0) += sp.stiffness * p_.brackets.value(x);
      gi(1) += sp.rotational_stiffness * p_.brackets.slope(x);
    }
    const Eigen::Matrix2d Ainv = (K22 + Si).inverse();
    S = K11 - K12 * Ainv * K21;
    g = -K12 * Ainv * gi;
  }
  se.on = true;
  for (int i = 0; i < 2; ++i) {
    se.g[i] = g(i);
    for (int j = 0; j < 2; ++j) se.S[i][j] = S(i, j);
  }
  return se;
}

bool Busbar::locate(double x_line, Index& element, double& xi) const {
  const auto& nx = p_.node_x;
  double x = x_line - origin_;
  const double tol = 1e-12 * (nx.back() - nx.front());
  if (!(x >= nx.front() - tol && x <= nx.back() + tol)) return false;
  x = std::min(std::max(x, nx.front()), nx.back());
  auto it = std::upper_bound(nx.begin(), nx.end(), x);
  element = std::min<Index>(static_cast<Index>(it - nx.begin()) - 1, n_elements() - 1);
  xi = (x - nx[element]) / element_length(element);
  return true;
}

double Busbar::deflection(double x, const double* y) const {
  // x on the line; the modal form's without the residual flexibility's R F (a probe does not
  // know the contact force)
  SurfacePoint sp;
  if (!surface(x, sp)) return 0.0;
  double w = sp.w0;
  for (size_t k = 0; k < sp.iy.size(); ++k) w += sp.N[k] * y[sp.iy[k]];
  return w;
}

std::string Busbar::describe_unknown(Index local) const {
  if (modal()) {
    const bool vel = local >= n_modes_;
    const Index k = vel ? local - n_modes_ : local;
    return name() + " mode " + std::to_string(k + 1) + " (" +
           fmt(p_.modes.omega[k] / (2 * M_PI)) + " Hz)" + (vel ? " rate" : "");
  }
  const bool vel = local >= n_free_;
  const Index f = vel ? local - n_free_ : local;
  if (f < 0 || f >= n_free_) return Component::describe_unknown(local);
  const Index d = dof_of_free_[f];
  return name() + (d % 2 == 0 ? " v" : " theta") + " at x = " + fmt(origin_ + p_.node_x[d / 2]) +
         " m" + (vel ? " (momentum row)" : "");
}

void Busbar::unknown_levers(double* lever) const {
  if (modal()) return;
  for (Index f = 0; f < n_free_; ++f) {
    const Index d = dof_of_free_[f], node = d / 2;
    if (d % 2 == 0) continue;
    const double l = std::max(node > 0 ? element_length(node - 1) : 0.0,
                              node < n_elements() ? element_length(node) : 0.0);
    lever[f] = lever[n_free_ + f] = 4.0 / 27.0 * l;
  }
}

std::string Busbar::unknown_group(Index local) const {
  if (modal()) return describe_unknown(local);  // each mode on its own
  const bool vel = local >= n_free_;
  const Index f = vel ? local - n_free_ : local;
  if (f < 0 || f >= n_free_) return Component::unknown_group(local);
  const bool v = dof_of_free_[f] % 2 == 0;
  return name() + (v ? (vel ? " deflection rates" : " deflections")
                     : (vel ? " rotation rates" : " rotations"));
}

std::vector<OutputInfo> Busbar::outputs() const {
  std::vector<OutputInfo> o;
  for (size_t i = 0; i < p_.probes.size(); ++i)
    o.push_back({name() + "_deflection_" + std::to_string(i), "m",
                 "deflection of " + name() + " at x = " + fmt(p_.probes[i]) + " m"});
  return o;
}

void Busbar::evaluate_outputs(double, const double* y, const double*, double* out) const {
  Index e;
  double xi;
  for (size_t i = 0; i < p_.probes.size(); ++i)
    out[i] = locate(p_.probes[i], e, xi) ? deflection(p_.probes[i], y) : std::nan("");
}

double Busbar::next_event_time(double t) const {
  const auto& w = p_.window;
  if (!w.enabled || shifts_ >= w.max_shifts) return HUGE_VAL;
  const double te = (origin_ + w.lag + w.shift_length - w.x0) / w.speed;
  return te > t ? te : HUGE_VAL;
}

void Busbar::apply_event(double, double* y, double* yp) {
  // Re-index: node i of the new window is node i + shift_nodes_ of the old one; the busbar
  // entering at the front starts at rest (zero rates), its deflection set once the brackets
  // are at the new position.
  const Index nn = n_nodes(), s = shift_nodes_;
  if (modal()) {
    // the nodal state (deflection, rate, acceleration), re-indexed like the FE form's, then
    // projected onto the modes about the new window's w_s
    const Index n = n_modes_, o = offset();
    std::vector<double> u, v, a;
    modal_to_nodal(y + o, node_static_.data(), u);
    modal_to_nodal(y + o + n, nullptr, v);
    modal_to_nodal(yp + o + n, nullptr, a);
    for (auto* x : {&u, &v, &a})
      for (Index d = 0; d < 2 * nn; ++d) (*x)[d] = d + 2 * s < 2 * nn ? (*x)[d + 2 * s] : 0.0;
    origin_ += p_.window.shift_length;
    shifts_++;
    update_brackets();
    update_static_ends();
    for (Index d = 0; d < 2 * nn; ++d)
      if (free_[d] < 0) u[d] = fixed_value(d), v[d] = a[d] = 0.0;
    static_rest(nn - s, u);
    update_modal_window();
    for (Index d = 0; d < 2 * nn; ++d) u[d] -= node_static_[d];
    nodal_to_modal(u, y + o);
    nodal_to_modal(v, y + o + n);
    nodal_to_modal(a, yp + o + n);
    for (Index k = 0; k < n; ++k) yp[o + k] = y[o + n + k];
    return;
  }
  for (double* v : {y, yp}) {
    std::vector<double> old(v + offset(), v + offset() + size());
    for (Index half = 0; half < 2; ++half)  // displacements, then velocities
      for (Index d = 0; d < 2 * nn; ++d) {
        if (free_[d] < 0) continue;
        const Index src = d + 2 * s;
        const Index k = half * n_free_ + free_[d];
        double moved = 0.0;  // entering: set below; a fixed dof moving in: at its bracket
        if (src < 2 * nn)
          moved = free_[src] >= 0 ? old[half * n_free_ + free_[src]]
                                  : (half == 0 && v == y ? fixed_value(src) : 0.0);
        v[offset() + k] = moved;
      }
  }
  origin_ += p_.window.shift_length;
  shifts_++;
  update_brackets();
  update_static_ends();
  enter_at_rest(y);
}

void Busbar::enter_at_rest(double* y) const {
  // The entering busbar's static deflection given the node it joins (its v and theta as they
  // are now): on the entering supports' springs to their brackets, and on the static front
  // end (the busbar beyond, at rest). Its rows then start in equilibrium and, with the static
  // end, the joined node feels the same force from the busbar ahead as before the shift. Put
  // node by node on the brackets' line instead, it carries the line's short-wave roughness as
  // bending no force balances, and IDA fails after some shifts.
  const Index nn = n_nodes();
  std::vector<double> u(2 * nn);
  for (Index d = 0; d < 2 * nn; ++d) u[d] = free_[d] >= 0 ? y[y_index(d)] : fixed_value(d);
  static_rest(nn - shift_nodes_, u);
  for (Index d = 2 * (nn - shift_nodes_); d < 2 * nn; ++d)
    if (free_[d] >= 0) y[y_index(d)] = u[d];
}

void Busbar::static_rest(Index first, std::vector<double>& u) const {
  const Index nn = n_nodes();
  std::vector<Index> loc(2 * nn, -1);
  Index m = 0;
  for (Index d = 2 * first; d < 2 * nn; ++d)
    if (free_[d] >= 0) loc[d] = m++;
  if (m == 0) return;
  std::vector<Eigen::Triplet<double>> K;
  Eigen::VectorXd f = Eigen::VectorXd::Zero(m);
  for (Index e = std::max<Index>(first - 1, 0); e < n_elements(); ++e) {
    double Ke[4][4];
    element_stiffness(e, Ke);
    for (int i = 0; i < 4; ++i) {
      const Index li = loc[2 * e + i];
      if (li < 0) continue;
      for (int j = 0; j < 4; ++j) {
        const Index dj = 2 * e + j;
        if (loc[dj] >= 0)
          K.emplace_back(li, loc[dj], Ke[i][j]);
        else  // the node joined, or a dof fixed at its bracket
          f(li) -= Ke[i][j] * u[dj];
      }
    }
  }
  for (size_t k = 0; k < p_.supports.size(); ++k) {
    const Index node = support_node_[k];
    const auto& sp = p_.supports[k];
    if (const Index l = loc[2 * node]; l >= 0)
      K.emplace_back(l, l, sp.stiffness), f(l) += sp.stiffness * bracket_y_[k];
    if (const Index l = loc[2 * node + 1]; l >= 0)
      K.emplace_back(l, l, sp.rotational_stiffness), f(l) += sp.rotational_stiffness * bracket_slope_[k];
  }
  for (const StaticEnd* se : {&front_end_, &back_end_}) {  // the busbar beyond, at rest
    if (!se->on || se->node < first) continue;
    for (int a = 0; a < 2; ++a) {
      const Index la = loc[2 * se->node + a];
      if (la < 0) continue;
      f(la) += se->g[a];
      for (int b = 0; b < 2; ++b) {
        const Index db = 2 * se->node + b;
        if (loc[db] >= 0)
          K.emplace_back(la, loc[db], se->S[a][b]);
        else  // a pinned end: v at its bracket
          f(la) -= se->S[a][b] * u[db];
      }
    }
  }
  Eigen::VectorXd x;
  bool ok;
  if (m <= 256) {  // the entering spans: small and dense (the FE window's as before)
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m);
    for (const auto& t : K) A(t.row(), t.col()) += t.value();
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
    x = ldlt.solve(f);
    ok = ldlt.info() == Eigen::Success;
  } else {  // the whole window: banded
    Eigen::SparseMatrix<double> A(m, m);
    A.setFromTriplets(K.begin(), K.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
    ok = ldlt.info() == Eigen::Success;
    if (ok) x = ldlt.solve(f), ok = ldlt.info() == Eigen::Success;
  }
  if (!ok || !x.allFinite())
    throw std::runtime_error(first > 0
                                 ? "busbar window: no static deflection for the entering busbar"
                                 : "busbar window: no static deflection of the window");
  for (Index d = 2 * first; d < 2 * nn; ++d)
    if (loc[d] >= 0) u[d] = x(loc[d]);
}

}  // namespace pcsim
