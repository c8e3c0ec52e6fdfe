#include "pcsim/track/girders.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pcsim {

GirderCoupling::GirderCoupling(std::string name, std::vector<const Busbar*> vertical,
                               std::vector<const Busbar*> lateral, mb::MultibodySystem& mbs,
                               std::vector<GirderTire> tires, const Busbar* busbar)
    : Component(std::move(name)), girders_{std::move(vertical), std::move(lateral)}, mbs_(mbs),
      tires_(std::move(tires)), busbar_(busbar) {
  if (girders_[0].size() != girders_[1].size())
    throw std::invalid_argument("girders: the two bending planes need the same girders");
  if (busbar_ != nullptr && busbar_->modal())
    throw std::invalid_argument("girders: the busbar on flexible girders must be the FE form, not modal");
  for (auto& plane : girders_)
    for (const Busbar* g : plane)
      if (g != nullptr && g->modal())
        throw std::invalid_argument("girders: a girder must be the FE form, not modal");
  for (auto& plane : girders_) {
    if (plane.empty()) throw std::invalid_argument("girders: each bending plane needs a girder");
    for (size_t g = 0; g < plane.size(); ++g) {
      if (plane[g] == nullptr) throw std::invalid_argument("girders: null girder");
      if (plane[g]->params().window.enabled)
        throw std::invalid_argument("girders: a girder cannot be a travelling window");
      if (g > 0 && !(plane[g]->x_begin() >= plane[g - 1]->x_end() - 1e-9))
        throw std::invalid_argument("girders: girders must follow each other along the line");
    }
  }
  for (size_t i = 0; i < tires_.size(); ++i) {
    auto& t = tires_[i];
    if (t.tire < 0 || t.tire >= mbs.n_tires())
      throw std::invalid_argument("girders: unknown tire " + std::to_string(t.tire));
    if ((t.plane != 0 && t.plane != 1) || !(std::abs(t.sign) == 1.0) || !std::isfinite(t.x0) ||
        !std::isfinite(t.speed))
      throw std::invalid_argument("girders: tire '" + mbs.tire(t.tire).name +
                                  "': plane must be 0 or 1, sign +-1, x0 and speed finite");
    tire_names_.push_back(mbs.tire(t.tire).name);
    // at t = 0: the girder whose span holds x0, a point at a joint on the one ahead
    const auto& plane = girders_[t.plane];
    int k = 0;
    while (k < static_cast<int>(plane.size()) && t.x0 >= plane[k]->x_end()) ++k;
    if (k < static_cast<int>(plane.size()) && t.x0 < plane[k]->x_begin()) k = -1;
    current_.push_back(k);
    const mb::V3<double> ez{0, 0, 1}, ey{0, 1, 0};
    mbs.link_tire_surface(t.tire, this, kPerTire * static_cast<Index>(i), t.plane == 0 ? ez : ey,
                          t.plane == 0 ? ey : ez);
  }
  if (busbar_ != nullptr) {
    const auto& bp = busbar_->params();
    if (bp.window.enabled)
      throw std::invalid_argument("girders: the busbar on flexible girders cannot be windowed");
    for (size_t s = 0; s < bp.supports.size(); ++s) {
      const auto& sp = bp.supports[s];
      const Index node = busbar_->support_node(static_cast<Index>(s));
      Bracket b{};
      b.v = busbar_->y_index(2 * node), b.theta = busbar_->y_index(2 * node + 1);
      b.rv = busbar_->v_index(2 * node), b.rt = busbar_->v_index(2 * node + 1);
      if (b.v < 0 || b.theta < 0) {
        std::ostringstream x;
        x << sp.x;
        throw std::invalid_argument(
            "girders: the busbar's support at x = " + x.str() +
            " m is fixed (rigid support or pinned/clamped end): on flexible girders its "
            "supports must be elastic and its ends free");
      }
      if (!locate(1, sp.x, b.at)) continue;  // beyond the girders: bracket fixed in space
      b.k = sp.stiffness, b.c = sp.damping, b.kr = sp.rotational_stiffness;
      b.yb = bp.brackets.value(sp.x), b.slope = bp.brackets.slope(sp.x);
      brackets_.push_back(b);
    }
  }
}

bool GirderCoupling::locate(int plane, double x, Where& w) const {
  for (const Busbar* g : girders_[plane]) {
    double xi;
    if (x > g->x_end() + 1e-12 * (g->x_end() - g->x_begin())) continue;
    if (!g->locate(x, w.element, xi)) return false;  // in a joint gap before g
    w.girder = g;
    hermite(xi, g->element_length(w.element), w.N, w.dN);
    return true;
  }
  return false;
}

bool GirderCoupling::on_girder(size_t i, int p, double t, Where& w) const {
  const int k = current_[i];
  const auto& plane = girders_[p];
  if (k < 0 || k >= static_cast<int>(plane.size())) return false;
  const Busbar* g = plane[k];
  // clamped to the girder: until the crossing event, round-off past its end stays on it
  const double x = std::min(std::max(tires_[i].x0 + tires_[i].speed * t, g->x_begin()), g->x_end());
  double xi;
  if (!g->locate(x, w.element, xi)) return false;
  w.girder = g;
  hermite(xi, g->element_length(w.element), w.N, w.dN);
  return true;
}

double GirderCoupling::next_crossing(size_t i) const {
  const auto& tc = tires_[i];
  const auto& plane = girders_[tc.plane];
  const int k = current_[i];
  if (!(tc.speed > 0) || k >= static_cast<int>(plane.size())) return HUGE_VAL;
  const double x_next = k < 0 ? plane.front()->x_begin() : plane[k]->x_end();
  return (x_next - tc.x0) / tc.speed;
}

double GirderCoupling::next_event_time(double t) const {
  double te = HUGE_VAL;
  for (size_t i = 0; i < tires_.size(); ++i) {
    const double ti = next_crossing(i);
    if (ti > t) te = std::min(te, ti);
  }
  return te;
}

void GirderCoupling::apply_event(double t, double*, double*) {
  const double tol = 1e-12 * std::max(1.0, std::abs(t));
  for (size_t i = 0; i < tires_.size(); ++i)
    if (next_crossing(i) <= t + tol) current_[i]++;
}

void GirderCoupling::differential_ids(double* id) const {
  for (Index i = 0; i < size(); ++i) id[i] = 0.0;
}

void GirderCoupling::unknown_kinds(int* kind) const {
  for (Index i = 0; i < size(); ++i) kind[i] = 2;  // algebraic: out of the error test
}

void GirderCoupling::linear_part(Triplets& a0, Triplets&) const {
  for (Index i = 0; i < size(); ++i) a0.add(offset() + i, offset() + i, 1.0);
  for (const auto& b : brackets_) {
    const Busbar& g = *b.at.girder;
    for (int i = 0; i < 4; ++i) {
      const Index gy = g.y_index(2 * b.at.element + i), gv = g.v_index(2 * b.at.element + i);
      if (gy < 0) continue;
      const double Ni = b.at.N[i], dNi = b.at.dN[i];
      // busbar rows: the spring's other end moves with the girder
      if (b.rv >= 0) a0.add(b.rv, gy, -b.k * Ni), a0.add(b.rv, gv, -b.c * Ni);
      if (b.rt >= 0 && b.kr != 0) a0.add(b.rt, gy, -b.kr * dNi);
      // girder rows: the bracket's force and moment on the girder, reacting
      a0.add(gv, b.v, -b.k * Ni);
      a0.add(gv, b.rv, -b.c * Ni);
      if (b.kr != 0) a0.add(gv, b.theta, -b.kr * dNi);
      for (int j = 0; j < 4; ++j) {
        const Index hy = g.y_index(2 * b.at.element + j), hv = g.v_index(2 * b.at.element + j);
        if (hy < 0) continue;
        a0.add(gv, hy, b.k * Ni * b.at.N[j] + b.kr * dNi * b.at.dN[j]);
        a0.add(gv, hv, b.c * Ni * b.at.N[j]);
      }
    }
  }
}

void GirderCoupling::pattern(PatternBuilder& p) const {
  for (size_t i = 0; i < tires_.size(); ++i) {
    const Index w = offset() + kPerTire * static_cast<Index>(i), wd = w + 1, F = w + 2,
                vt = w + 3, Ft = w + 4;
    for (const Busbar* g : girders_[tires_[i].plane])
      for (Index d = 0; d < 2 * g->n_nodes(); ++d) {
        const Index gy = g->y_index(d), gv = g->v_index(d);
        if (gy < 0) continue;
        p.add(w, gy), p.add(wd, gy), p.add(wd, gv), p.add(gv, F);
      }
    for (const Busbar* h : girders_[1 - tires_[i].plane])
      for (Index d = 0; d < 2 * h->n_nodes(); ++d) {
        const Index hv = h->v_index(d);
        if (hv < 0) continue;
        p.add(vt, hv), p.add(hv, Ft);
      }
  }
}

void GirderCoupling::residual(double t, const double* y, const double*, double* r) const {
  for (size_t i = 0; i < tires_.size(); ++i) {
    const auto& tc = tires_[i];
    const Index w = offset() + kPerTire * static_cast<Index>(i), wd = w + 1, F = w + 2,
                vt = w + 3, Ft = w + 4;
    Where at, ot;
    if (!on_girder(i, tc.plane, t, at)) continue;  // off the girders: rigid ground
    on_girder(i, 1 - tc.plane, t, ot);
    const Busbar& g = *at.girder;
    const Busbar& h = *ot.girder;
    double u = 0, ud = 0, vo = 0;
    for (int k = 0; k < 4; ++k) {
      const Index gy = g.y_index(2 * at.element + k), hy = h.y_index(2 * ot.element + k);
      if (gy >= 0) {
        const Index gv = g.v_index(2 * at.element + k);
        u += at.N[k] * y[gy];
        ud += at.N[k] * y[gv] + tc.speed * at.dN[k] * y[gy];
        r[gv] += y[F] * at.N[k];  // the girder takes the tire's force, reversed
      }
      if (hy >= 0) {
        const Index hv = h.v_index(2 * ot.element + k);
        vo += ot.N[k] * y[hv];
        r[hv] += y[Ft] * ot.N[k];
      }
    }
    r[w] -= tc.sign * u;
    r[wd] -= tc.sign * ud;
    r[vt] -= vo;
  }
  for (const auto& b : brackets_) {  // the bracket line's offset seen from the girder
    const Busbar& g = *b.at.girder;
    for (int i = 0; i < 4; ++i) {
      const Index gv = g.v_index(2 * b.at.element + i);
      if (gv >= 0) r[gv] += b.k * b.yb * b.at.N[i] + b.kr * b.slope * b.at.dN[i];
    }
  }
}

void GirderCoupling::jacobian(double t, const double*, const double*, double,
                              JacobianSink& J) const {
  for (size_t i = 0; i < tires_.size(); ++i) {
    const auto& tc = tires_[i];
    const Index w = offset() + kPerTire * static_cast<Index>(i), wd = w + 1, F = w + 2,
                vt = w + 3, Ft = w + 4;
    Where at, ot;
    if (!on_girder(i, tc.plane, t, at)) continue;
    on_girder(i, 1 - tc.plane, t, ot);
    const Busbar& g = *at.girder;
    const Busbar& h = *ot.girder;
    for (int k = 0; k < 4; ++k) {
      const Index gy = g.y_index(2 * at.element + k), hy = h.y_index(2 * ot.element + k);
      if (gy >= 0) {
        const Index gv = g.v_index(2 * at.element + k);
        J.add(w, gy, -tc.sign * at.N[k]);
        J.add(wd, gv, -tc.sign * at.N[k]);
        J.add(wd, gy, -tc.sign * tc.speed * at.dN[k]);
        J.add(gv, F, at.N[k]);
      }
      if (hy >= 0) {
        const Index hv = h.v_index(2 * ot.element + k);
        J.add(vt, hv, -ot.N[k]);
        J.add(hv, Ft, ot.N[k]);
      }
    }
  }
}

std::string GirderCoupling::describe_unknown(Index local) const {
  static const char* what[kPerTire] = {
      "girder displacement under", "girder displacement rate under",
      "force on its own plane's girder of", "other plane's girder velocity under",
      "force on the other plane's girder of"};
  const Index i = local / kPerTire;
  if (i < 0 || i >= static_cast<Index>(tire_names_.size())) return Component::describe_unknown(local);
  return name() + ": " + what[local % kPerTire] + " tire '" + tire_names_[i] + "'";
}

}  // namespace pcsim
