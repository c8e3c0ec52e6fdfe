// SUNDIALS' idaSlCrank_dns (slider-crank: crank with J1 about its pivot, connecting rod with
// mass m2 and J2 about its slider end, a spring-damper between the crank's and the rod's
// midpoints, a constant horizontal force on the rod) rebuilt from pcsim's 3D rigid bodies
// (Euler parameters), revolute and point-in-plane joints, a spring-damper and a point force,
// integrated by pcsim's IDA+KLU integrator. The crank angle q, slider position x and rod
// angle p must reproduce the answer file within its printed precision (5 significant digits).
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "check.hpp"
#include "pcsim/multibody/system.hpp"
#include "pcsim/solver/integrator.hpp"

using namespace pcsim;
using namespace pcsim::mb;

static V4<double> about_z(double angle) { return {std::cos(angle / 2), 0, 0, std::sin(angle / 2)}; }

// Rows "t y1 y2 y3 ..." of an answer file (lines that do not start with 4 numbers are skipped).
static std::vector<std::array<double, 4>> read_rows(const std::string& file) {
  std::ifstream in(file);
  CHECK(in.good(), "answer file %s", file.c_str());
  std::vector<std::array<double, 4>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::array<double, 4> v;
    if (line.empty() || line[0] == '#') continue;
    if (s >> v[0] >> v[1] >> v[2] >> v[3]) rows.push_back(v);
  }
  CHECK(rows.size() == 41, "%s: 41 output rows, got %zu", file.c_str(), rows.size());
  return rows;
}

int main() {
  // SUNDIALS' answer (rtol = atol = 1e-6), the same example re-run at 1e-8
  // (data/make_slcrank_reference.sh), and an independent minimal-coordinate ODE solution
  // (data/slider_crank_minimal.py, DOP853 at 1e-13) taken as the exact answer.
  const auto shipped = read_rows("data/idaSlCrank_dns.out");
  const auto tight = read_rows("data/idaSlCrank_dns_tol1e-8.out");
  const auto exact = read_rows("data/slider_crank_minimal.out");
  const double a = 0.5, J1 = 1.0, m2 = 1.0, J2 = 2.0, k = 1.0, c = 1.0, l0 = 1.0, F = 1.0;
  const double q0 = M_PI / 2, p0 = std::asin(-a), x0 = std::cos(p0);
  Model model;
  auto& mbs = model.add<MultibodySystem>("sc");
  BodyParams crank;
  crank.name = "crank";
  crank.mass = 1.0;  // at the pivot, which does not move: no effect on the motion
  crank.inertia = {1, 0, 0, 0, 1, 0, 0, 0, J1};
  crank.p0 = about_z(q0);
  BodyParams rod;
  rod.name = "rod";
  rod.mass = m2;  // reference point = slider end of the rod
  rod.inertia = {1, 0, 0, 0, 1, 0, 0, 0, J2};
  rod.r0 = {x0, 0, 0};
  rod.p0 = about_z(p0);
  const int b1 = mbs.add_body(crank), b2 = mbs.add_body(rod);
  JointParams pivot;
  pivot.name = "pivot";
  pivot.type = JointType::Revolute;
  pivot.i = {b1, {0, 0, 0}};
  pivot.j = {kGround, {0, 0, 0}};
  mbs.add_joint(pivot);
  JointParams pin;
  pin.name = "crank_pin";
  pin.type = JointType::Revolute;
  pin.i = {b1, {a, 0, 0}};
  pin.j = {b2, {-1, 0, 0}};
  mbs.add_joint(pin);
  JointParams slider;
  slider.name = "slider";
  slider.type = JointType::PointInPlane;
  slider.i = {b2, {0, 0, 0}};
  slider.j = {kGround, {0, 0, 0}};
  slider.axis_j = {0, 1, 0};
  mbs.add_joint(slider);
  ForceParams spring;
  spring.name = "spring";
  spring.i = {b1, {a / 2, 0, 0}};
  spring.j = {b2, {-0.5, 0, 0}};
  spring.stiffness = k;
  spring.damping = c;
  spring.free_length = l0;
  mbs.add_force(spring);
  ForceParams push;
  push.name = "F";
  push.point_force = true;
  push.i = {b2, {1, 0, 0}};
  push.force = {F, 0, 0};
  mbs.add_force(push);
  model.finalize();

  // pcsim's multibody solver policy too: a new iteration matrix once cj moved 5 %, the
  // partials kept for up to 1 000 steps (SolverOptions::jacobian_reuse_steps) or until Newton
  // slows down; the same answer
  for (const int reuse : {0, 1000}) {
    SolverOptions opt;
    opt.rtol = 1e-11;
    opt.atol = 1e-12;
    opt.t_end = 10.0;
    opt.output_interval = 0.25;
    opt.static_equilibrium = false;  // the example starts from its given state at rest
    opt.jacobian_reuse_steps = reuse;
    if (reuse > 0) opt.delta_cj_setup = 0.05;
    Integrator integ(model, opt);
    Result r = integ.run();
    CHECK(r.status == "ok", "%s", r.message.c_str());
    CHECK(r.t.size() == exact.size(), "%zu samples", r.t.size());
    const size_t no = r.output_info.size();
    double worst_exact = 0, drift = 0;
    int printed_equal = 0, entries = 0;
    for (size_t i = 0; i < std::min(r.t.size(), exact.size()); ++i) {
      const double* o = r.outputs.data() + i * no;
      const double mine[3] = {2 * std::atan2(o[6], o[3]),        // crank angle about z
                              o[7],                               // slider position
                              2 * std::atan2(o[7 + 6], o[7 + 3])};  // rod angle
      for (int m = 0; m < 3; ++m) {
        const double want = exact[i][m + 1];
        worst_exact = std::max(worst_exact, std::abs(mine[m] - want));
        CHECK(std::abs(mine[m] - want) < 1e-7, "t = %g, coordinate %d: %.10f vs exact %.10f",
              r.t[i], m, mine[m], want);
        // each SUNDIALS file within its printed precision (half a unit of its 5th digit) plus
        // its own integration error, measured against the exact answer
        for (const auto* f : {&shipped, &tight}) {
          const double printed = (*f)[i][m + 1];
          const double half = 0.5 * std::pow(10.0, std::floor(std::log10(std::abs(printed))) - 4);
          const double own = std::abs(printed - want);
          CHECK(std::abs(mine[m] - printed) <= half + own + 1e-9, "t = %g coord %d: %.6e vs %.4e",
                r.t[i], m, mine[m], printed);
        }
        const double half = 0.5 * std::pow(10.0, std::floor(std::log10(std::abs(shipped[i][m + 1]))) - 4);
        printed_equal += std::abs(mine[m] - shipped[i][m + 1]) <= half;
        entries++;
      }
      drift = std::max(drift, o[no - 1]);
    }
    CHECK(drift < 1e-8, "position constraints hold: max |Phi| = %.3g", drift);
    std::printf("slider-crank: max |error| vs the exact answer %.2e; %d of %d entries equal the "
                "shipped answer file at its printed precision (the others differ by less than that "
                "file's own integration error); max |Phi| %.2e; steps %ld; Jacobian reuse %d: %ld "
                "setups, %ld fresh, %ld Newton failures\n",
                worst_exact, printed_equal, entries, drift, r.stats.steps, reuse,
                r.stats.jacobian_evals, r.stats.jacobian_fresh, r.stats.nonlinear_failures);
    if (reuse > 0) {
      CHECK(r.stats.jacobian_fresh * 2 < r.stats.jacobian_evals, "reused: %ld fresh of %ld",
            r.stats.jacobian_fresh, r.stats.jacobian_evals);
    } else {
      CHECK(r.stats.jacobian_fresh == r.stats.jacobian_evals, "fresh: %ld of %ld",
            r.stats.jacobian_fresh, r.stats.jacobian_evals);
    }
  }
  // What reuse costs in steps: the crank turns a full circle, so its Jacobian changes within
  // 50 steps (the car's vibrations about equilibrium do not), and kept partials must be
  // evaluated anew once Newton slows down. One run's step count moves by +-10 % with rtol
  // alone, so the comparison sums over seven tolerances (measured 2026-12-24: 14 673 steps
  // fresh; kept for up to 1 000 steps 15 496, 1.06x, and without the Newton trigger 39 035,
  // 2.7x; kept for up to 50 steps 13 776, and 15 130 without the trigger).
  long sum_steps[2] = {0, 0};
  for (const double rtol : {7e-12, 8e-12, 9e-12, 1e-11, 1.1e-11, 1.25e-11, 1.5e-11})
    for (const int reuse : {0, 1000}) {
      SolverOptions opt;
      opt.rtol = rtol;
      opt.atol = 1e-12;
      opt.t_end = 10.0;
      opt.output_interval = 0.25;
      opt.static_equilibrium = false;
      opt.jacobian_reuse_steps = reuse;
      if (reuse > 0) opt.delta_cj_setup = 0.05;
      Integrator integ(model, opt);
      Result r = integ.run();
      CHECK(r.status == "ok", "rtol %g reuse %d: %s", rtol, reuse, r.message.c_str());
      sum_steps[reuse > 0] += r.stats.steps;
    }
  std::printf("slider-crank over seven rtols: %ld steps with fresh Jacobians, %ld reused\n",
              sum_steps[0], sum_steps[1]);
  CHECK(sum_steps[1] < 1.1 * sum_steps[0], "reused: %ld steps, fresh: %ld", sum_steps[1],
        sum_steps[0]);
  return pcsim_report("test_multibody_slider_crank");
}
