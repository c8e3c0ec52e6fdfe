// The IDA+KLU integrator on problems with closed-form answers, and its failure paths.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Dense>

#include "check.hpp"
#include "pcsim/busbar/busbar.hpp"
#include "pcsim/loads/moving_loads.hpp"
#include "pcsim/solver/integrator.hpp"

using namespace pcsim;

static void sdof(Model& m, double mass, double k, double c, double s) {
  OscillatorParams o;
  o.masses = {mass};
  o.stiffness = {k};
  o.damping = {c};
  o.static_force = {s};
  m.add<Oscillator>("sdof", o);
  m.finalize();
}

// An oscillator whose unknowns declare a lever (Component::unknown_levers).
class LeveredOscillator : public Oscillator {
 public:
  LeveredOscillator(OscillatorParams p, double lever) : Oscillator("sdof", std::move(p)), lever_(lever) {}
  void unknown_levers(double* l) const override {
    for (Index i = 0; i < size(); ++i) l[i] = lever_;
  }

 private:
  double lever_;
};

// true if opt.validate() throws an invalid_argument whose message names `key`
static bool rejected_naming(const SolverOptions& opt, const char* key) {
  try {
    opt.validate();
  } catch (const std::invalid_argument& e) {
    return std::string(e.what()).find(key) != std::string::npos;
  }
  return false;
}

int main() {
  const double mass = 2.0, k = 800.0, c = 4.0, s = 10.0;
  const double wn = std::sqrt(k / mass), zeta = c / (2 * std::sqrt(k * mass));
  const double wd = wn * std::sqrt(1 - zeta * zeta);
  {  // step response from rest at y = 0 (no static pre-solve)
    Model m;
    sdof(m, mass, k, c, s);
    SolverOptions opt;
    opt.rtol = 1e-9;
    opt.atol = 1e-12;
    opt.t_end = 3.0;
    opt.output_interval = 0.01;
    opt.static_equilibrium = false;
    Integrator integ(m, opt);
    Result r = integ.run();
    CHECK(r.status == "ok", "status %s: %s", r.status.c_str(), r.message.c_str());
    double worst = 0;
    for (size_t i = 0; i < r.t.size(); ++i) {
      const double t = r.t[i];
      const double exact = s / k * (1 - std::exp(-zeta * wn * t) *
                                            (std::cos(wd * t) + zeta / std::sqrt(1 - zeta * zeta) *
                                                                   std::sin(wd * t)));
      worst = std::max(worst, std::abs(r.outputs[i * 3] - exact));
    }
    CHECK(worst < 1e-6 * s / k, "step response error %.3g m", worst);
    CHECK(r.stats.klu_symbolic == 1, "KLU symbolic analyses: %ld", r.stats.klu_symbolic);
    CHECK(r.t.size() == 301, "outputs: %zu", r.t.size());
    std::printf("step response max error %.3g m (static %.3g m), steps %ld, factorizations %ld\n",
                worst, s / k, r.stats.steps, r.stats.klu_numeric);
  }
  {  // static equilibrium is the initial state and stays put
    Model m;
    sdof(m, mass, k, c, s);
    SolverOptions opt;
    opt.t_end = 1.0;
    opt.output_interval = 0.1;
    Integrator integ(m, opt);
    Result r = integ.run();
    CHECK(r.status == "ok", "%s", r.message.c_str());
    CHECK_CLOSE(r.outputs[0], s / k, 1e-12, "static deflection");
    CHECK_CLOSE(r.outputs[(r.t.size() - 1) * 3], s / k, 1e-9, "stays at equilibrium");
  }
  {  // too few steps: fails with the time and the reason, keeps what it computed
    Model m;
    sdof(m, mass, k, 0.0, s);
    SolverOptions opt;
    opt.output_times = {0.0, 0.05, 0.1, 500.0};
    opt.max_steps = 200;
    opt.static_equilibrium = false;
    Integrator integ(m, opt);
    Result r = integ.run();
    CHECK(r.status == "failed", "status %s", r.status.c_str());
    CHECK(r.message.find("t = ") != std::string::npos, "message names the time: %s", r.message.c_str());
    CHECK(r.message.find("max_steps") != std::string::npos, "message names the option: %s", r.message.c_str());
    CHECK(r.t.size() == 3, "partial results kept: %zu samples", r.t.size());
    std::printf("failure message: %s\n", r.message.c_str());
  }
  {  // caller stops the run: interrupted, partial results
    Model m;
    sdof(m, mass, k, c, s);
    SolverOptions opt;
    opt.t_end = 1.0;
    opt.output_interval = 0.1;
    Integrator integ(m, opt);
    Result r = integ.run([](double t, double) { return t < 0.45; });
    CHECK(r.status == "interrupted", "status %s", r.status.c_str());
    CHECK(r.t.size() == 6, "samples up to the stop: %zu", r.t.size());
  }
  {  // option validation names the option
    Model m;
    sdof(m, mass, k, c, s);
    SolverOptions opt;
    opt.rtol = -1;
    bool thrown = false;
    try {
      Integrator integ(m, opt);
    } catch (const std::invalid_argument& e) {
      thrown = std::string(e.what()).find("solver.rtol") != std::string::npos;
    }
    CHECK(thrown, "negative rtol rejected with its name");
  }
  {  // error norms and quiet unknowns (issue 14): the SDOF step response at the default
     // tolerances, alone and next to a chain of n_quiet masses at rest (exactly zero all run,
     // like a long busbar far from the load). The block and max norms give the same steps
     // and answer whatever n_quiet; IDA's RMS divides by the count of all unknowns, so its
     // error near the load grows with it.
    auto run = [&](const char* norm, int n_quiet, double* err) {
      Model m;
      OscillatorParams o;
      o.masses = {mass};
      o.stiffness = {k};
      o.damping = {c};
      o.static_force = {s};
      m.add<Oscillator>("sdof", o);
      if (n_quiet > 0) {
        OscillatorParams q;
        q.masses.assign(n_quiet, 1.0);
        q.stiffness.assign(n_quiet, 1e4);
        q.damping.assign(n_quiet, 1.0);
        q.static_force.assign(n_quiet, 0.0);
        m.add<Oscillator>("quiet", q);
      }
      m.finalize();
      SolverOptions opt;  // default rtol, atol
      opt.error_norm = norm;
      opt.t_end = 3.0;
      opt.output_interval = 0.01;
      opt.static_equilibrium = false;
      Result r = Integrator(m, opt).run();
      CHECK(r.status == "ok", "%s, %d quiet: %s", norm, n_quiet, r.message.c_str());
      *err = 0;
      for (size_t i = 0; i < r.t.size(); ++i) {
        const double t = r.t[i];
        const double exact = s / k * (1 - std::exp(-zeta * wn * t) *
                                              (std::cos(wd * t) + zeta / std::sqrt(1 - zeta * zeta) *
                                                                     std::sin(wd * t)));
        *err = std::max(*err, std::abs(r.outputs[i * r.output_info.size()] - exact));
      }
      return r.stats.steps;
    };
    for (const char* norm : {"block", "max"}) {
      double e0 = 0, e1 = 0;
      const long s0 = run(norm, 0, &e0), s1 = run(norm, 20000, &e1);
      CHECK(s0 == s1 && e0 == e1, "%s norm: %ld steps, error %.3g m alone; %ld, %.3g m with "
            "20000 quiet unknowns", norm, s0, e0, s1, e1);
      // the default tolerances resolve the response (static deflection 12.5 mm)
      CHECK(e0 < 1e-3 * s / k, "%s norm: step response error %.3g m", norm, e0);
      std::printf("%s norm: %ld steps, error %.3g m, alone and with 20000 quiet unknowns\n",
                  norm, s0, e0);
    }
    double r0 = 0, r1 = 0;
    const long s0 = run("rms", 0, &r0), s1 = run("rms", 20000, &r1);
    // measured: 51x the error with 20000 quiet unknowns (dilution sqrt(40002 / 2) = 141)
    CHECK(r1 > 5 * r0 && s1 < s0, "rms norm: %ld steps, error %.3g m alone; %ld, %.3g m "
          "with 20000 quiet unknowns", s0, r0, s1, r1);
    std::printf("rms norm: error %.3g m alone (%ld steps), %.3g m with 20000 quiet unknowns "
                "(%ld steps)\n", r0, s0, r1, s1);
  }
  {  // a bad norm name is an error naming the option
    SolverOptions opt;
    opt.error_norm = "l2";
    CHECK(rejected_naming(opt, "solver.error_norm"),
          "error_norm = 'l2' rejected, naming solver.error_norm");
    opt.error_norm = "block";
    opt.error_norm_block = 0;
    CHECK(rejected_naming(opt, "solver.error_norm_block"),
          "error_norm_block = 0 rejected, naming the option");
  }
  {  // KLU's ordering: each one runs and is reported; 'auto' keeps the sparser factors
    long nnz[3] = {0, 0, 0};
    double last[3] = {0, 0, 0};
    const char* names[3] = {"amd", "colamd", "auto"};
    for (int o = 0; o < 3; ++o) {
      Model m;
      sdof(m, mass, k, c, s);
      SolverOptions opt;
      opt.t_end = 0.5;
      opt.static_equilibrium = false;
      opt.klu_ordering = names[o];
      Integrator integ(m, opt);
      Result r = integ.run();
      CHECK(r.status == "ok", "%s: %s", names[o], r.message.c_str());
      CHECK(o == 2 || r.stats.klu_ordering == names[o], "ordering %s reported as '%s'", names[o],
            r.stats.klu_ordering.c_str());
      CHECK(r.stats.klu_symbolic == 1, "%s: KLU symbolic analyses %ld", names[o], r.stats.klu_symbolic);
      nnz[o] = static_cast<long>(r.stats.lu_nnz);
      last[o] = r.outputs[(r.t.size() - 1) * 3];
    }
    CHECK(nnz[2] == std::min(nnz[0], nnz[1]), "auto's L + U %ld, AMD's %ld, COLAMD's %ld", nnz[2],
          nnz[0], nnz[1]);
    CHECK_CLOSE(last[1], last[0], 1e-12, "COLAMD's end state is AMD's");
    SolverOptions opt;
    opt.klu_ordering = "metis";
    CHECK(rejected_naming(opt, "solver.klu_ordering"),
          "klu_ordering = 'metis' rejected, naming solver.klu_ordering");
  }
  {  // the step report names what sets the step: of two uncoupled oscillators released from
     // rest to the same 1 mm static deflection, the one 20x faster carries the larger local
     // errors and sets nearly every step, whichever of the two it is; the report only reads
     // IDA's estimates, so the run is the same as without it
    auto run = [&](double f_a, double f_b, bool report) {
      Model m;
      for (auto [name, f] : {std::pair{"a", f_a}, std::pair{"b", f_b}}) {
        const double kk = std::pow(2 * M_PI * f, 2);
        OscillatorParams o;
        o.masses = {1.0};
        o.stiffness = {kk};
        o.damping = {0.02 * 2 * std::sqrt(kk)};  // 2 % of critical
        o.static_force = {kk * 1e-3};
        m.add<Oscillator>(name, o);
      }
      m.finalize();
      SolverOptions opt;
      opt.t_end = 2.0;
      opt.static_equilibrium = false;
      opt.step_report = report;
      Integrator integ(m, opt);
      Result r = integ.run();
      CHECK(r.status == "ok", "two oscillators: %s", r.message.c_str());
      return r;
    };
    for (const char* fast : {"a", "b"}) {
      const bool a_fast = fast[0] == 'a';
      const Result r = run(a_fast ? 20.0 : 1.0, a_fast ? 1.0 : 20.0, true);
      long groups = 0, orders = 0, fast_steps = 0;
      for (const auto& [name, n] : r.stats.step_groups) {
        groups += n;
        if (name.rfind(std::string(fast) + " ", 0) == 0) fast_steps += n;
      }
      for (long n : r.stats.order_steps) orders += n;
      CHECK(groups == r.stats.steps && orders == r.stats.steps,
            "every step counted once: %ld by group, %ld by order, of %ld", groups, orders,
            r.stats.steps);
      CHECK(fast_steps > 0.9 * r.stats.steps, "the 20 Hz oscillator '%s' set %ld of %ld steps",
            fast, fast_steps, r.stats.steps);
      CHECK(!r.stats.step_groups.empty() &&
                r.stats.step_groups.front().first.rfind(std::string(fast) + " mass 1", 0) == 0,
            "most steps first: '%s'", r.stats.step_groups.front().first.c_str());
      const Result plain = run(a_fast ? 20.0 : 1.0, a_fast ? 1.0 : 20.0, false);
      CHECK(plain.stats.step_groups.empty() && plain.stats.order_steps.empty(),
            "no report unless asked for");
      CHECK(plain.stats.steps == r.stats.steps && plain.outputs == r.outputs,
            "the report changes nothing: %ld and %ld steps", plain.stats.steps, r.stats.steps);
      std::printf("step report, '%s' at 20 Hz: %ld of %ld steps on it\n", fast, fast_steps,
                  r.stats.steps);
    }
  }
  {  // the kinematic rows' elimination before KLU against a dense LU of the whole system: 40
     // beam-like pairs (row y_i: cj y_i - v_i; row v_i: banded in both y and v), three dense
     // unsymmetric rows, an algebraic row of pattern {i, j} (not eliminated: not
     // differential), and a chain of such rows z -> w -> y_3 -> v_3, of which only z is
     // eliminated (a partner is kept: w and y_3); then one kinematic pivot of 0, which falls
     // back to factoring the whole matrix
    const int pairs = 40, n = 2 * pairs + 6;
    const double cj = 537.0;
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(n, n);
    std::vector<double> ids(n, 1.0);
    unsigned seed = 12345;
    auto rnd = [&]() { seed = seed * 1103515245u + 12345u; return ((seed >> 8) % 20001) / 10000.0 - 1.0; };
    for (int i = 0; i < pairs; ++i) {
      const int y = i, v = pairs + i;
      D(y, y) = cj, D(y, v) = -1.0;
      for (int d = -1; d <= 1; ++d) {
        const int j = i + d;
        if (j < 0 || j >= pairs) continue;
        D(v, j) = (d == 0 ? 50.0 : 0.0) + rnd();
        D(v, pairs + j) = (d == 0 ? 80.0 : 0.0) + rnd();
      }
    }
    const int m0 = 2 * pairs;  // three dense rows and columns (a "multibody" block)
    for (int a = 0; a < 3; ++a) {
      D(m0 + a, m0 + a) = 20.0 + rnd();
      for (int b = 0; b < 3; ++b) if (a != b) D(m0 + a, m0 + b) = rnd();
      for (int k = 0; k < 6; ++k) D(m0 + a, 7 * k + a) = rnd(), D(pairs + 7 * k + a + 1, m0 + a) = rnd();
    }
    const int alg = m0 + 3, z = m0 + 4, w = m0 + 5;
    ids[alg] = 0.0;  // algebraic, pattern {alg, 5}: kept
    D(alg, alg) = 3.0, D(alg, 5) = 1.0, D(5 + pairs, alg) = 0.5;
    D(z, z) = cj, D(z, w) = -2.0, D(w, w) = cj, D(w, 3) = -1.0;  // chain z -> w -> y_3
    D(pairs + 3, z) = 0.7, D(pairs + 9, w) = 0.4;
    auto csc = [&](const Eigen::MatrixXd& M, std::vector<Index>& cp, std::vector<Index>& ri,
                   std::vector<double>& vx) {
      cp.assign(1, 0), ri.clear(), vx.clear();
      for (int c = 0; c < n; ++c) {
        for (int r = 0; r < n; ++r)
          if (M(r, c) != 0.0 || r == c) ri.push_back(r), vx.push_back(M(r, c));
        cp.push_back(static_cast<Index>(ri.size()));
      }
    };
    Eigen::VectorXd bb(n);
    for (int i = 0; i < n; ++i) bb(i) = rnd();
    const std::vector<double> b(bb.data(), bb.data() + n);
    for (int variant = 0; variant < 3; ++variant) {
      Eigen::MatrixXd M = D;
      if (variant == 2) M(7, 7) = 0.0;  // a kinematic pivot of 0 (structurally there)
      std::vector<Index> cp, ri;
      std::vector<double> vx;
      csc(M, cp, ri, vx);
      const Eigen::VectorXd exact = M.fullPivLu().solve(bb);
      const bool eliminate = variant != 1;
      const KluSolveCheck r = klu_solve_once(n, cp, ri, vx, ids, b, eliminate ? "auto" : "off");
      double err = 0, scale = exact.cwiseAbs().maxCoeff();
      for (int i = 0; i < n; ++i) err = std::max(err, std::abs(r.x[i] - exact(i)));
      CHECK(r.ok && err < 1e-11 * scale, "variant %d: error %.3g of %.3g", variant, err, scale);
      // the pairs' rows but y_3's, and z
      const Index expected = eliminate ? pairs : 0;
      CHECK(r.eliminable_rows == expected, "variant %d: %ld rows eliminable, expected %ld",
            variant, static_cast<long>(r.eliminable_rows), static_cast<long>(expected));
      // the cheaper solve kept (variant 0: both factored); otherwise the whole system
      const bool whole = variant != 0 || r.whole_cost < r.reduced_cost;
      CHECK(r.factored_whole == whole && r.eliminated_rows == (whole ? 0 : expected),
            "variant %d: whole matrix factored %d (costs: reduced %.0f, whole %.0f), %ld rows "
            "eliminated", variant, static_cast<int>(r.factored_whole), r.reduced_cost,
            r.whole_cost, static_cast<long>(r.eliminated_rows));
      CHECK(variant != 0 || (r.reduced_cost > 0 && r.whole_cost > 0), "both factored");
      std::printf("kinematic elimination, variant %d: %ld rows (solve cost reduced %.0f, whole "
                  "%.0f), error %.2g\n", variant, static_cast<long>(r.eliminated_rows),
                  r.reduced_cost, r.whole_cost, err / scale);
      if (variant == 0) {  // "on": eliminated without trying the whole system
        const KluSolveCheck on = klu_solve_once(n, cp, ri, vx, ids, b, "on");
        double e_on = 0;
        for (int i = 0; i < n; ++i) e_on = std::max(e_on, std::abs(on.x[i] - exact(i)));
        CHECK(on.ok && !on.factored_whole && on.eliminated_rows == pairs && on.whole_cost == 0 &&
                  e_on < 1e-11 * scale,
              "'on': %ld rows, whole %d, error %.3g", static_cast<long>(on.eliminated_rows),
              static_cast<int>(on.factored_whole), e_on);
      }
    }
    SolverOptions opt;
    opt.kinematic_elimination = "yes";
    CHECK(rejected_naming(opt, "solver.kinematic_elimination"),
          "kinematic_elimination = 'yes' rejected, naming the option");
  }
  {  // lever tolerances: atol_i / lever_i, so a lever of 1/2 at atol is the run at 2 atol
     // (both exact in binary), and with lever_tolerances off the lever changes nothing
    auto run = [&](double atol, double lever, bool on) {
      OscillatorParams o;
      o.masses = {mass};
      o.stiffness = {k};
      o.damping = {c};
      o.static_force = {s};
      Model m;
      if (lever > 0) m.add<LeveredOscillator>(o, lever);
      else m.add<Oscillator>("sdof", o);
      m.finalize();
      SolverOptions opt;
      opt.atol = atol;
      opt.lever_tolerances = on;
      opt.t_end = 1.0;
      opt.static_equilibrium = false;  // a step response: the tolerances set the steps
      Integrator integ(m, opt);
      return integ.run();
    };
    const Result plain = run(2e-9, 0, false), levered = run(1e-9, 0.5, true),
                 off = run(1e-9, 0.5, false), tight = run(1e-9, 0, false);
    CHECK(plain.status == "ok" && levered.status == "ok" && off.status == "ok", "runs");
    CHECK(levered.stats.steps == plain.stats.steps && levered.outputs == plain.outputs,
          "lever 1/2 at atol 1e-9: %ld steps, atol 2e-9: %ld", levered.stats.steps,
          plain.stats.steps);
    CHECK(off.stats.steps == tight.stats.steps && off.outputs == tight.outputs,
          "lever ignored with lever_tolerances off: %ld against %ld steps", off.stats.steps,
          tight.stats.steps);
    CHECK(tight.stats.steps != plain.stats.steps, "the tolerance sets the steps (%ld, %ld)",
          tight.stats.steps, plain.stats.steps);
    std::printf("lever tolerances: %ld steps at atol 1e-9 with lever 1/2 and at 2e-9, %ld at "
                "1e-9\n", levered.stats.steps, tight.stats.steps);
  }
  {  // the FE busbar's levers: a nodal rotation's largest share of the Hermite deflection
     // between two nodes (sampled), over its longer adjacent element; none on deflections
    BusbarParams p;
    p.node_x = {0.0, 0.3, 0.8, 1.0, 1.6};
    p.EI = 1.6e5;
    p.mass_per_length = 7.2;
    p.left_end = BeamEnd::Pinned;
    BusbarSupport sp;
    sp.x = 1.0;
    sp.stiffness = 2e6;
    p.supports.push_back(sp);
    Model m;
    Busbar& b = m.add<Busbar>("busbar", p);
    m.finalize();
    const std::vector<double> lever = m.unknown_levers();
    auto share = [](double l) {  // max over xi of |N_theta|, N_theta at both element ends
      double w = 0;
      std::array<double, 4> N, dN;
      for (int i = 0; i <= 3000; ++i) {
        hermite(i / 3000.0, l, N, dN);
        w = std::max({w, std::abs(N[1]), std::abs(N[3])});
      }
      return w;
    };
    int rotations = 0;
    for (Index node = 0; node < b.n_nodes(); ++node) {
      const Index iy = b.y_index(2 * node), ir = b.y_index(2 * node + 1);
      if (iy >= 0) CHECK(lever[iy] == 0 && lever[b.v_index(2 * node)] == 0, "deflection %ld", (long)node);
      if (ir < 0) continue;
      const double l = std::max(node > 0 ? b.element_length(node - 1) : 0.0,
                                node < b.n_elements() ? b.element_length(node) : 0.0);
      CHECK_CLOSE(lever[ir], share(l), 1e-6, "rotation lever at node %ld", (long)node);
      CHECK(lever[b.v_index(2 * node + 1)] == lever[ir], "rotation rate lever at node %ld", (long)node);
      ++rotations;
    }
    CHECK(rotations == 5, "rotations free: %d", rotations);
  }
  return pcsim_report("test_integrator");
}
