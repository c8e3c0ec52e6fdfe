// Analytic Jacobians of every component against central finite differences of the residual,
// including the moving contact inside an element, across an element boundary and on both
// sides of the contact/no-contact switch. Also checks that the pattern is complete: no finite
// difference is nonzero outside it.
#include <algorithm>
#include <cstdio>
#include <cmath>
#include <random>
#include <tuple>
#include <vector>

#include "check.hpp"
#include "fd_jacobian.hpp"
#include "pcsim/busbar/busbar.hpp"
#include "pcsim/loads/moving_loads.hpp"
#include "pcsim/solver/model.hpp"

using namespace pcsim;

// The checker itself: a one-unknown component whose Jacobian entry is NaN (or wrong by a
// factor) must fail the comparison; the correct one must pass.
struct Cubic : Component {
  double jac_factor;
  bool nan;
  Cubic(double f, bool n) : Component("cubic"), jac_factor(f), nan(n) {}
  Index size() const override { return 1; }
  void pattern(PatternBuilder& p) const override { p.add(offset(), offset()); }
  void residual(double, const double* y, const double* yp, double* r) const override {
    r[offset()] += yp[offset()] + y[offset()] * y[offset()] * y[offset()];
  }
  void jacobian(double, const double* y, const double*, double cj,
                JacobianSink& J) const override {
    const double v = 3 * y[offset()] * y[offset()] * jac_factor + cj;
    J.add(offset(), offset(), nan ? std::nan("") : v);
  }
};

static void check_the_checker() {
  for (auto [factor, nan, should_pass] : {std::tuple{1.0, false, true},
                                          std::tuple{1.1, false, false},
                                          std::tuple{1.0, true, false}}) {
    Model m;
    m.add<Cubic>(factor, nan);
    m.finalize();
    int outside = 0;
    const double err = compare(m, 0.0, {0.7}, {0.1}, 3.0, outside);
    CHECK((err < 1e-5) == should_pass, "checker: factor %g nan %d gave error %g", factor,
          (int)nan, err);
  }
}

struct Built {
  Model model;
  Busbar* beam = nullptr;
  Oscillator* osc = nullptr;
  PenaltyContact* contact = nullptr;
};

// window > 0: the busbar is a window starting `window` m down the line, with absorbing
// layers of one span at both ends, both active (the window is away from the line's ends).
// modal: the window's modal form on made-up modes (only the Jacobian's consistency with the
// residual is checked), with static ends of 2 spans, so the one behind, cut by the line's
// start, differs from the modes' and adds its Phi^T dS Phi; the last mode quasi-static.
// exact: the modal form's dense couplings all in the iteration matrix (BusbarModes::
// exact_jacobian), which then must be the residual's own derivative.
static void build(Built& b, double speed, BeamEnd left, BeamEnd right, bool rigid,
                  double window = 0, bool modal = false, bool exact = true) {
  BusbarParams p;
  const int spans = 3, per = 3;
  const double span = 1.2;
  for (int i = 0; i <= spans * per; ++i) p.node_x.push_back(i * span / per);
  p.EI = 1.6e5;
  p.mass_per_length = 7.2;
  p.rayleigh_alpha = 0.3;
  p.rayleigh_beta = 1e-4;
  p.left_end = left;
  p.right_end = right;
  for (int s = 0; s <= spans; ++s) {
    BusbarSupport sp;
    sp.x = s * span;
    sp.stiffness = 2e6;
    sp.damping = 50;
    sp.mass = 0.8;
    sp.rotational_stiffness = 100;
    sp.rigid = rigid && (s % 2 == 1);
    p.supports.push_back(sp);
  }
  p.probes = {0.5, 1.7};
  if (window > 0) {
    p.window.enabled = true;
    p.window.speed = speed;
    p.window.start = window;
    p.window.shift_length = span;
    p.window.lag = span;
    p.window.max_shifts = 5;
    p.window.sponge_back = p.window.sponge_front = span;
    p.window.sponge_damping = 200;
  }
  if (modal) {
    p.window.static_end_length = 2 * span;
    p.window.line_length = 100.0;
    const Index n = 5, nf = 2 * static_cast<Index>(p.node_x.size());  // free ends, no pins
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> U(-1, 1);
    for (Index i = 0; i < n; ++i) p.modes.omega.push_back(2 * M_PI * (20.0 + 30.0 * i));
    p.modes.damping.assign(n * n, 0.0);
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j <= i; ++j)
        p.modes.damping[i * n + j] = p.modes.damping[j * n + i] = (i == j ? 3.0 : 0.5 * U(rng));
    for (Index k = 0; k < nf * n; ++k) p.modes.shapes.push_back(0.2 * U(rng));
    p.modes.static_y.assign(nf, 0.0);
    p.modes.flexibility.assign(16 * (p.node_x.size() - 1), 0.0);
    p.modes.quasi_static = 1;
    p.modes.exact_jacobian = exact;
  }
  b.beam = &b.model.add<Busbar>("busbar", p);
  OscillatorParams o;
  o.masses = {6.0, 4.5};
  o.stiffness = {800, 1.2e4};
  o.damping = {30, 5};
  o.static_force = {60, 0};
  o.speed = speed;
  b.osc = &b.model.add<Oscillator>("head", o);
  ContactParams c;
  c.stiffness = 5e4;
  c.damping = modal ? 0.0 : 20.0;  // the modal form's static correction needs none
  b.contact = &b.model.add<PenaltyContact>("contact", *b.beam, *b.osc, c);
  b.model.add<MovingForce>("force", *b.beam, 0.3, speed, 25.0);
  b.model.finalize();
}

// Without exact_jacobian the modal form's iteration matrix leaves out exactly the dense
// blocks' couplings between two dynamic modes (i != j, neither quasi-static): every other
// entry is the exact one's, value for value, and the pattern holds no other entry.
static void check_sparse_modal_jacobian(int variant, double start, const std::vector<double>& y,
                                        const std::vector<double>& yp) {
  const double speed = 22.0;
  Built full, sparse;
  build(full, speed, BeamEnd::Free, BeamEnd::Free, false, start, true, true);
  build(sparse, speed, BeamEnd::Free, BeamEnd::Free, false, start, true, false);
  const Model &mf = full.model, &ms = sparse.model;
  const double t = (0.73 + start) / speed, cj = 2.5e4;
  std::vector<double> Jf(mf.pattern().nnz()), Js(ms.pattern().nnz());
  mf.jacobian(t, y.data(), yp.data(), cj, Jf.data());
  ms.jacobian(t, y.data(), yp.data(), cj, Js.data());
  const Index n = full.beam->size() / 2, o = full.beam->offset();
  const Index dynamic = n - 1;  // the last mode quasi-static (build)
  long left_out = 0, expected = 0, wrong = 0, extra = 0;
  for (Index c = 0; c < mf.size(); ++c)
    for (Index r = 0; r < mf.size(); ++r) {
      const Index sf = mf.pattern().slot(r, c), ss = ms.pattern().slot(r, c);
      if (ss >= 0 && sf < 0) extra++;
      if (sf < 0) continue;
      const Index i = r - o - n, j = c < o + n ? c - o : c - o - n;  // mode row, mode column
      const bool coupling = r >= o + n && r < o + 2 * n && c >= o && c < o + 2 * n && i != j &&
                            i < dynamic && j < dynamic;
      if (ss < 0) {
        left_out++;
        if (!coupling) wrong++;
      } else if (Js[ss] != Jf[sf]) {
        wrong++;
      }
    }
  // variant 5 (no window) has the dense damping alone; 4 also the static ends' stiffness
  expected = (variant == 4 ? 2 : 1) * dynamic * (dynamic - 1);
  CHECK(wrong == 0 && extra == 0, "variant %d sparse: %ld entries differ, %ld extra", variant,
        wrong, extra);
  CHECK(left_out == expected, "variant %d sparse: %ld entries left out, expected %ld", variant,
        left_out, expected);
}

int main() {
  check_the_checker();
  const double speed = 22.0;
  for (int variant = 0; variant < 6; ++variant) {
    Built b;
    const BeamEnd ends[6][2] = {{BeamEnd::Free, BeamEnd::Free},
                                {BeamEnd::Pinned, BeamEnd::Clamped},
                                {BeamEnd::Clamped, BeamEnd::Pinned},
                                {BeamEnd::Pinned, BeamEnd::Pinned},
                                {BeamEnd::Free, BeamEnd::Free},
                                {BeamEnd::Free, BeamEnd::Free}};
    // variant 3: a window with its layers; 4: the same in modal form; 5: the modal form
    // without a window (its dense damping in the residual, not the linear part)
    const double start = variant == 3 || variant == 4 ? 1.2 : 0.0;
    build(b, speed, ends[variant][0], ends[variant][1], variant == 2, start, variant >= 4);
    const Model& m = b.model;
    std::mt19937 rng(42 + variant);
    std::uniform_real_distribution<double> U(-1, 1);
    std::vector<double> y(m.size()), yp(m.size());
    for (auto& v : y) v = 1e-3 * U(rng);
    for (auto& v : yp) v = 1e-2 * U(rng);
    // Contact positions: inside an element, just before / after a node (element boundary).
    const double node = b.beam->params().node_x[4];
    const double xs[] = {0.73, node - 1e-9, node, node + 1e-9, 2.9};
    for (double xc : xs) {
      const double t = (xc + start) / speed;  // xc in the busbar's (window's) coordinates
      for (double pen : {2e-4, -2e-4}) {  // pressing / separated
        // set the head so that the penetration is exactly `pen`
        const Index ip = b.osc->offset() + 1;  // the head: the second mass's position
        y[ip] = 0;
        const double w = -b.contact->evaluate(t, y.data()).d;  // = w(xc)
        y[ip] = w + pen;
        for (double cj : {0.0, 37.5, 2.5e4}) {
          int outside = 0;
          const double err = compare(m, t, y, yp, cj, outside);
          CHECK(err < 1e-5, "variant %d x=%.10g pen=%g cj=%g: worst rel. error %.3g", variant, xc,
                pen, cj, err);
          CHECK(outside == 0, "variant %d x=%.10g: %d FD entries outside the pattern", variant, xc,
                outside);
        }
        const auto st = b.contact->evaluate(t, y.data());
        CHECK((pen > 0) == st.active, "contact state at pen=%g", pen);
      }
    }
    if (variant >= 4) check_sparse_modal_jacobian(variant, start, y, yp);
    std::printf("variant %d: n = %ld, nnz = %ld\n", variant, (long)m.size(), (long)m.pattern().nnz());
  }
  return pcsim_report("test_jacobians");
}
