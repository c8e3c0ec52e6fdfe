// UA tire law: every derivative by forward AD (ad::Dual) against Richardson-extrapolated
// central differences, at points in adhesion, across the adhesion/sliding boundary, in full
// sliding, at zero slip and around lift-off; the contact kinematics likewise; nested duals;
// parameter validation.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "check.hpp"
#include "pcsim/tire/ua_tire.hpp"

using namespace pcsim;
using tire::UaTireParams;

constexpr int NI = 6;  // delta, delta_dot, slip_ratio, slip_angle, camber, rolling_speed
constexpr int NO = 11;
const char* kIn[NI] = {"delta", "delta_dot", "slip_ratio", "slip_angle", "camber", "V_r"};
const char* kOut[NO] = {"Fz", "Fx", "Fy", "Mz", "My", "Frr", "l", "ln", "mu", "mu_x", "mu_y"};
// Natural scales: derivative floors 1e-6 * out / in for derivatives that vanish.
const double kInScale[NI] = {1e-2, 1e-1, 1e-2, 1e-2, 1e-2, 1.0};
const double kOutScale[NO] = {1e4, 1e4, 1e4, 1e3, 1e2, 1e2, 0.1, 1.0, 1.0, 1.0, 1.0};

template <class S>
std::array<S, NO> outputs(const UaTireParams& p, const std::array<S, NI>& x) {
  tire::UaTireInput<S> in;
  in.delta = x[0], in.delta_dot = x[1], in.slip_ratio = x[2], in.slip_angle = x[3];
  in.camber = x[4], in.rolling_speed = x[5];
  const auto o = tire::ua_tire(p, in);
  return {o.Fz, o.Fx, o.Fy, o.Mz, o.My, o.Frr, o.l, o.ln, o.mu, o.mu_x, o.mu_y};
}

// Finite differences in long double (64-bit mantissa: 2000x less round-off than the double
// AD), steps 1e-2 of the smallest local scale of each input, Richardson-extrapolated (h, h/2).
using LD = long double;

// Local scales: the no-tension switch (force_eps H(delta) in force), the contact switch (delta_eps),
// the adhesion/sliding switch (ln_eps in 1 - lambda), the slip cone (slip_eps), the friction
// corner (mu_eps at |S| = slip_mu), the rolling-speed sign (speed_eps).
std::array<double, NI> steps(const UaTireParams& p, const std::array<double, NI>& x) {
  const auto o = outputs(p, x);
  const double Fz = o[0], mu = o[8];
  const double Ss = x[2], Sa = std::tan(x[3]);
  const double Kb = std::max(p.K_s, p.K_alpha);
  const double lam =
      std::sqrt(std::pow(p.K_s * Ss, 2) + std::pow(p.K_alpha * Sa, 2) + std::pow(Kb * p.slip_eps, 2)) /
      (3 * mu * Fz);
  const double H = 0.5 + 0.5 * x[0] / std::hypot(x[0], p.delta_eps);
  const double dp = 0.5 * (x[0] + std::hypot(x[0], p.delta_eps));
  const double Flin = p.K_z * dp + p.C_z * H * x[1];
  const double Fsw = std::max(p.force_eps * H, std::abs(Flin));  // no-tension switch scale
  const double sw_ln = std::max(p.ln_eps, std::abs(1 - lam));  // relative change of lambda
  const double smag = std::hypot(Ss, Sa);
  const double f = 1e-2;
  const double h_delta = f * std::min({std::max(p.delta_eps, std::abs(x[0])),
                                       Fsw / p.K_z,
                                       sw_ln * Fz / p.K_z});
  const double h_ddot = f * std::min(Fsw, sw_ln * Fz) / (p.C_z * H);
  const double h_slip = f * std::min({std::max(p.slip_eps, smag), std::max(p.slip_eps, sw_ln * smag),
                                      std::max(p.mu_eps, std::abs(1 - smag / p.slip_mu)) * p.slip_mu});
  return {h_delta, h_ddot, h_slip, h_slip, 1e-4, f * std::max(p.speed_eps, std::abs(x[5]))};
}

int check_point(const UaTireParams& p, const std::array<double, NI>& x, const char* label) {
  using D = ad::Dual<double, NI>;
  std::array<D, NI> xd;
  for (int j = 0; j < NI; ++j) xd[j] = D::variable(x[j], j);
  const auto od = outputs(p, xd);
  const auto h = steps(p, x);
  int bad = 0;
  double worst = 0;
  for (int j = 0; j < NI; ++j) {
    auto central = [&](LD hh) {
      std::array<LD, NI> xp, xm;
      for (int k = 0; k < NI; ++k) xp[k] = xm[k] = x[k];
      xp[j] += hh, xm[j] -= hh;
      const auto fp = outputs(p, xp), fm = outputs(p, xm);
      std::array<LD, NO> r;
      for (int i = 0; i < NO; ++i) r[i] = (fp[i] - fm[i]) / (2 * hh);
      return r;
    };
    const auto d1 = central(h[j]), d2 = central(0.5L * h[j]);
    for (int i = 0; i < NO; ++i) {
      const double fd = double((4 * d2[i] - d1[i]) / 3);
      const double a = od[i].d[j];
      const double floor = 1e-6 * kOutScale[i] / kInScale[j];
      const double err = std::abs(a - fd) / std::max(std::abs(fd), floor);
      worst = std::max(worst, err);
      CHECK(std::isfinite(a) && err < 1e-6, "%s: d%s/d%s AD %.12g FD %.12g (rel %.2e)", label,
            kOut[i], kIn[j], a, fd, err);
      if (!(err < 1e-6)) bad++;
    }
  }
  std::printf("  %-34s worst rel. deviation %.2e  (Fz %.6g Fx %.6g Fy %.6g ln %.4g)\n", label,
              worst, od[0].v, od[1].v, od[2].v, od[7].v);
  return bad;
}

// Longitudinal slip where lambda = 1 (pure slip): fixed point of Ss = 3 mu(Ss) Fz / K_s.
double boundary_slip(const UaTireParams& p, double delta) {
  double s = 0.1;
  const double Fz = p.K_z * delta;
  for (int it = 0; it < 200; ++it) {
    const double mu = p.mu_s - (p.mu_s - p.mu_d) * std::min(s / p.slip_mu, 1.0);
    s = 3 * mu * Fz / p.K_s;
  }
  return s;
}

void check_law() {
  UaTireParams p;
  p.camber = true;  // exercise the camber term too
  p.K_gamma = 2.0e4;
  p.slip_mu = 0.3;  // moves the friction corner into the slip range tested
  const double d0 = 0.045;
  const double sb = boundary_slip(p, d0);
  std::printf("pure-slip adhesion/sliding boundary at S_s = %.6f\n", sb);
  struct P {
    std::array<double, NI> x;
    const char* label;
  };
  const std::vector<P> pts = {
      {{d0, 0.02, 0.02, 0.01, 0.004, 12.0}, "adhesion, combined slip"},
      {{d0, -0.05, -0.015, 0.02, -0.003, -8.0}, "adhesion, braking, reverse"},
      {{d0, 0.0, 0.0, 0.0, 0.0, 10.0}, "zero slip (free rolling)"},
      {{d0, 0.0, 1e-7, -2e-7, 0.0, 10.0}, "slip ~ slip_eps"},
      {{d0, 0.0, sb * (1 - 0.05), 0.0, 0.0, 10.0}, "boundary -5% (adhesion)"},
      {{d0, 0.0, sb * (1 - 2e-4), 0.0, 0.0, 10.0}, "boundary -2e-4"},
      {{d0, 0.0, sb, 0.0, 0.0, 10.0}, "boundary (lambda = 1)"},
      {{d0, 0.0, sb * (1 + 2e-4), 0.0, 0.0, 10.0}, "boundary +2e-4"},
      {{d0, 0.0, sb * (1 + 0.05), 0.0, 0.0, 10.0}, "boundary +5% (sliding)"},
      {{d0, 0.01, 0.7 * sb, 0.7 * sb * 2.0, 0.001, 10.0}, "combined near boundary"},
      {{d0, 0.0, 0.3, 0.05, 0.0, 10.0}, "friction corner |S| ~ slip_mu"},
      {{d0, 0.0, 0.8, -0.4, 0.002, 10.0}, "full sliding"},
      {{d0, 0.0, 0.02, 0.01, 0.0, 0.01}, "rolling speed ~ speed_eps"},
      {{2e-4, 0.0, 0.02, 0.01, 0.0, 10.0}, "light contact 2 delta_eps"},
      {{5e-5, 0.0, 0.02, 0.01, 0.0, 10.0}, "lift-off +delta_eps/2"},
      {{0.0, 0.0, 0.02, 0.01, 0.0, 10.0}, "lift-off delta = 0"},
      {{-5e-5, 0.01, 0.02, 0.01, 0.0, 10.0}, "lift-off -delta_eps/2"},
      {{-3e-4, 0.01, 0.02, 0.01, 0.0, 10.0}, "separated -3 delta_eps"},
      {{-1e-2, 0.05, 0.02, 0.01, 0.0, 10.0}, "separated -100 delta_eps"},
      {{0.002, -0.002 * 1.2e6 / 3.0e3, 0.01, 0.01, 0.0, 10.0}, "F_lin = 0 (damper pulls)"},
      {{0.002, -0.002 * 1.2e6 / 3.0e3 * 1.005, 0.01, 0.01, 0.0, 10.0}, "F_lin < 0 (no tension)"},
  };
  for (const P& q : pts) check_point(p, q.x, q.label);
}

// Nested duals (second derivatives, as the multibody Jacobian of constraint terms needs).
void check_nested() {
  UaTireParams p;
  using D1 = ad::Dual<double, 1>;
  using D2 = ad::Dual<D1, 1>;
  const double x0 = 0.03;
  auto fx = [&](double s) {
    tire::UaTireInput<D1> in;
    in.delta = D1(0.04);
    in.slip_ratio = D1::variable(s, 0);
    in.slip_angle = D1(0.01);
    return tire::ua_tire(p, in).Fx.d[0];
  };
  tire::UaTireInput<D2> in;
  in.delta = D2(0.04);
  in.slip_ratio = D2::variable(D1::variable(x0, 0), 0);
  in.slip_angle = D2(0.01);
  const auto o = tire::ua_tire(p, in);
  const double h = 1e-6;
  const double fd = (fx(x0 + h) - fx(x0 - h)) / (2 * h);
  CHECK_CLOSE(o.Fx.d[0].d[0], fd, 1e-6, "nested dual d2Fx/dSs2");
  CHECK_CLOSE(o.Fx.d[0].v, fx(x0), 1e-14, "nested dual first derivative");
}

// Kinematics: AD against FD for all inputs, running tire and a guide tire.
void check_kinematics() {
  UaTireParams p;
  constexpr int N = 16;
  constexpr int M = 8;
  using D = ad::Dual<double, N>;
  auto eval = [&](const auto& x, const mb::V3<double>& normal, const mb::V3<double>& track) {
    using S = std::decay_t<decltype(x[0])>;
    tire::UaContactInput<S> c;
    c.centre = {x[0], x[1], x[2]};
    c.velocity = {x[3], x[4], x[5]};
    c.axis = {x[6], x[7], x[8]};
    c.spin = x[9];
    c.carrier_omega = {x[10], x[11], x[12]};
    c.height = x[13], c.slope = x[14], c.height_rate = x[15];
    c.normal = normal, c.track = track;
    const auto k = tire::ua_contact_kinematics(p, c);
    return std::array<S, M>{k.input.delta, k.input.delta_dot, k.input.slip_ratio,
                            k.input.slip_angle, k.input.camber, k.input.rolling_speed, k.V_x,
                            k.V_y};
  };
  struct Case {
    std::array<double, N> x;
    mb::V3<double> n, t;
    const char* label;
  };
  const double r = p.radius, v = 15.0;
  // Slightly tilted axes: camber and slip angle nonzero.
  const double ca = std::cos(0.01), sa = std::sin(0.01);
  const std::vector<Case> cases = {
      {{3.0, 0.01, r - 0.04 + 0.001, v, 0.2, -0.05, 0.0, ca, sa, v / (r - 0.0135) * 1.01, 0.01,
        -0.02, 0.005, 0.001, 0.002, 0.003},
       {0, 0, 1},
       {1, 0, 0},
       "running tire, driving"},
      {{3.0, 0.01, r - 0.04, v, -0.1, 0.02, 0.0, ca, -sa, v / (r - 0.0133) * 0.97, 0.0, 0.01,
        0.0, -0.0005, -0.001, 0.0},
       {0, 0, 1},
       {1, 0, 0},
       "running tire, braking"},
      // Guide tire on the beam's side face at y = 0, wheel on the +y side, normal +y; spin axis
      // -z so that axis x normal = -z x y = +x (travel).
      {{1.0, 0.365 - 0.01, 0.8, v, 0.05, 0.01, 0.0, sa, -ca, v / (0.365 - 0.0033), 0.0, 0.0,
        0.01, 0.0005, 0.001, 0.0},
       {0, 1, 0},
       {1, 0, 0},
       "guide tire (horizontal normal)"},
      {{3.0, 0.0, r - 0.04, 0.01, 0.0, 0.0, 0.0, 1.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
       {0, 0, 1},
       {1, 0, 0},
       "near standstill"},
  };
  for (const Case& cs : cases) {
    if (std::string(cs.label) == "guide tire (horizontal normal)") {
      p.radius = 0.365;
      p.K_z = 8e5;
    } else {
      p = UaTireParams{};
    }
    std::array<D, N> xd;
    for (int j = 0; j < N; ++j) xd[j] = D::variable(cs.x[j], j);
    const auto od = eval(xd, cs.n, cs.t);
    double worst = 0;
    for (int j = 0; j < N; ++j) {
      const double h = 1e-4 * std::max(1.0, std::abs(cs.x[j]));
      auto central = [&](LD hh) {
        std::array<LD, N> xp, xm;
        for (int k = 0; k < N; ++k) xp[k] = xm[k] = cs.x[k];
        xp[j] += hh, xm[j] -= hh;
        const auto fp = eval(xp, cs.n, cs.t), fm = eval(xm, cs.n, cs.t);
        std::array<LD, M> rr;
        for (int i = 0; i < M; ++i) rr[i] = (fp[i] - fm[i]) / (2 * hh);
        return rr;
      };
      const auto d1 = central(h), d2 = central(0.5L * h);
      for (int i = 0; i < M; ++i) {
        const double fd = double((4 * d2[i] - d1[i]) / 3);
        const double a = od[i].d[j];
        // Floor: 1e-9 of output / input magnitude (round-off of the difference quotient).
        const double floor =
            1e-9 * std::max(1.0, std::abs(od[i].v)) / std::max(1.0, std::abs(cs.x[j]));
        const double err = std::abs(a - fd) / std::max(std::abs(fd), floor);
        worst = std::max(worst, err);
        CHECK(err < 1e-6, "%s: output %d input %d AD %.12g FD %.12g", cs.label, i, j, a, fd);
      }
    }
    std::printf("  kinematics %-28s worst %.2e  delta %.5f dd %.4g Ss %.4g alpha %.4g gamma "
                "%.4g\n",
                cs.label, worst, od[0].v, od[1].v, od[2].v, od[3].v, od[4].v);
  }
  // Consistency: free rolling upright on a flat surface gives zero slip and delta = r - height.
  p = UaTireParams{};
  tire::UaContactInput<double> c;
  c.centre = {0, 0, p.radius - 0.03};
  c.velocity = {10, 0, 0};
  c.axis = {0, 1, 0};
  const double Re = p.radius - 0.03 / 3;
  c.spin = 10 / Re;
  const auto k = tire::ua_contact_kinematics(p, c);
  CHECK_CLOSE(k.input.delta, 0.03, 1e-12, "delta");
  // R_e uses the smoothed penetration, larger by delta_eps^2 / (4 delta): slip bound below.
  const double s_bound = p.delta_eps * p.delta_eps / (4 * 0.03) / 3 / Re * 1.01;
  CHECK(std::abs(k.input.slip_ratio) < s_bound, "free rolling slip %g (bound %g)",
        k.input.slip_ratio, s_bound);
  CHECK(std::abs(k.input.slip_angle) < 1e-15 && std::abs(k.input.camber) < 1e-15, "angles");
  CHECK(std::abs(k.point[2]) < 1e-15, "contact point on the surface: z = %g", k.point[2]);
  // Geometric slip angle in braking: tan(alpha) = -V_y / V_x exactly (up to speed_eps^2).
  c.velocity = {10, -0.3, 0};
  c.spin = 0.9 * 10 / Re;
  const auto kb = tire::ua_contact_kinematics(p, c);
  CHECK_CLOSE(std::tan(kb.input.slip_angle), 0.03, 1e-4, "braking slip angle");
  CHECK_CLOSE(kb.input.slip_ratio, -0.1, 1e-4, "braking slip ratio");
}

void check_validation() {
  auto throws_naming = [](UaTireParams p, const char* field) {
    try {
      tire::validate(p);
    } catch (const std::invalid_argument& e) {
      CHECK(std::string(e.what()).find(std::string("UaTireParams.") + field) != std::string::npos,
            "message '%s' does not name %s", e.what(), field);
      return;
    }
    CHECK(false, "no exception for bad %s", field);
  };
  UaTireParams p;
  tire::validate(p);  // defaults are valid
  {
    auto q = p;
    q.radius = 0;
    throws_naming(q, "radius");
  }
  {
    auto q = p;
    q.K_z = -1;
    throws_naming(q, "K_z");
  }
  {
    auto q = p;
    q.K_s = NAN;
    throws_naming(q, "K_s");
  }
  {
    auto q = p;
    q.mu_d = 0.9;
    throws_naming(q, "mu_s");
  }
  {
    auto q = p;
    q.ln_eps = 0;
    throws_naming(q, "ln_eps");
  }
}

int main() {
  check_law();
  check_nested();
  check_kinematics();
  check_validation();
  return pcsim_report("test_ua_tire");
}
