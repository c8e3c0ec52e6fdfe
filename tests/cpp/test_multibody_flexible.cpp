// Floating-frame flexible bodies: element Jacobians (automatic differentiation) against central
// finite differences for every joint type, the spring-damper with markers on FE nodes of
// flexible bodies and UA tires on a rough surface
// flexible bodies (synthetic modal data: random mass points and mode shapes, so that every
// inertia shape integral is nonzero), and the generalized mass matrix against the one
// obtained independently by summing point masses (kinetic energy 1/2 sum m |r_k'|^2).
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "check.hpp"
#include "fd_jacobian.hpp"
#include "pcsim/multibody/system.hpp"

using namespace pcsim;
using namespace pcsim::mb;

static FlexibleData synthetic(int nf, int npoints, int nnodes, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(-1, 1);
  FlexibleData f;
  f.n_modes = nf;
  for (int p = 0; p < npoints; ++p) {
    f.point_mass.push_back(0.2 + 0.1 * (U(rng) + 1));
    f.point_x.push_back({0.5 * U(rng), 0.1 * U(rng), 0.1 * U(rng)});
    for (int k = 0; k < 3 * nf; ++k) f.point_phi.push_back(0.3 * U(rng));
  }
  for (int n = 0; n < nnodes; ++n) {
    f.node_x.push_back({0.5 * U(rng), 0.1 * U(rng), 0.1 * U(rng)});
    for (int k = 0; k < 3 * nf; ++k) f.node_phi.push_back(0.3 * U(rng)), f.node_psi.push_back(0.5 * U(rng));
    const double a = 0.01 * (1 + U(rng)), c = 0.002 * U(rng);
    f.node_inertia.push_back({a, c, 0, c, 0.02, 0, 0, 0, 0.015});
  }
  f.stiffness.assign(nf * nf, 0.0);
  f.damping.assign(nf * nf, 0.0);
  for (int j = 0; j < nf; ++j) f.stiffness[j * nf + j] = 1000.0 * (j + 1), f.damping[j * nf + j] = 0.5;
  return f;
}

int main() {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(-1, 1);
  Model model;
  auto& mbs = model.add<MultibodySystem>("flex", V3<double>{0.3, -0.2, -9.81});
  BodyParams a, b, c;
  a.name = "a", a.flex = synthetic(3, 7, 3, rng), a.r0 = {0.1, 0.2, 0.3};
  b.name = "b", b.flex = synthetic(2, 5, 2, rng), b.r0 = {1.0, 0.0, 0.2};
  b.p0 = {std::cos(0.3), 0.0, 0.0, std::sin(0.3)};
  c.name = "c", c.mass = 1.3, c.inertia = {0.1, 0.01, 0, 0.01, 0.2, 0, 0, 0, 0.15}, c.r0 = {0, 1, 0};
  const int ia = mbs.add_body(a), ib = mbs.add_body(b), ic = mbs.add_body(c);
  const JointType types[] = {JointType::Spherical, JointType::Revolute, JointType::PointInPlane,
                             JointType::Fixed, JointType::Prismatic, JointType::Prescribed,
                             JointType::Driven};
  int k = 0;
  for (JointType t : types) {
    JointParams j;
    j.name = "j" + std::to_string(k);
    j.type = t;
    // alternate flex-flex, flex-rigid, flex-ground, markers on nodes or on the frame
    const int pairs[3][2] = {{ia, ib}, {ib, ic}, {ia, kGround}};
    j.i = {pairs[k % 3][0], {0.1, 0.0, 0.05}, k % 2 == 0 ? 1 : -1};
    j.j = {pairs[k % 3][1], {0.0, 0.2, 0.0}, (k % 3 == 0) ? 0 : -1};
    j.axis_i = {0.2, 0.1, 1.0}, j.axis_j = {0.1, 0.3, 1.0};
    j.rel_orientation = {std::cos(0.1), std::sin(0.1), 0, 0};
    j.amplitude = {0.01, 0.02, 0.0}, j.frequency = {2.0, 3.0, 0.0};
    j.offset = 0.3, j.speed = 2.0;
    mbs.add_joint(j);
    ++k;
  }
  ForceParams s;
  s.name = "spring", s.i = {ia, {0, 0, 0}, 2}, s.j = {ib, {0, 0, 0}, 1};
  s.stiffness = 300, s.damping = 4, s.free_length = 0.2, s.preload = 10;
  mbs.add_force(s);
  ForceParams bush;  // a bushing between the rigid and a flexible body (air-spring-like)
  bush.name = "bushing", bush.bushing = true, bush.i = {ic, {0.1, 0.2, 0.3}}, bush.j = {ib, {0, 0, 0}, 1};
  bush.k3 = {100, 200, 300}, bush.c3 = {3, 4, 5}, bush.preload3 = {1, -2, 30}, bush.offset = {0.1, 0, -0.2};
  mbs.add_force(bush);
  ForceParams pf;
  pf.name = "push", pf.point_force = true, pf.i = {ib, {0, 0, 0}, 0}, pf.force = {1, 2, 3};
  mbs.add_force(pf);
  // UA tires on the rigid body: a running tire on a rough floor and a guide tire on a wall
  std::vector<double> rough;
  for (int q = 0; q < 40; ++q) rough.push_back(0.003 * U(rng));
  const int prof = mbs.add_profile(-1.0, 0.1, rough);
  TireParams run;
  run.name = "running", run.wheel = {ic, {0.1, 0.0, -0.3}}, run.axis = {0, 1, 0};
  run.surface = 1.0 - 0.3 - 0.503 + 0.01 - 1.0, run.profile = prof, run.profile_shift = 0.2;
  run.law.mu_s = 0.8, run.law.mu_d = 0.7;
  mbs.add_tire(run);
  TireParams guide;
  guide.name = "guide", guide.wheel = {ic, {0.0, 0.2, 0.0}}, guide.axis = {0, 0, 1};
  guide.normal = {0, -1, 0}, guide.law.radius = 0.365;
  guide.surface = -(1.0 + 0.2 + 0.365 - 0.005), guide.profile = prof;
  mbs.add_tire(guide);
  SensorParams sn;
  sn.name = "tip", sn.at = {ia, {0, 0, 0}, 2};
  mbs.add_sensor(sn);
  model.finalize();
  std::vector<double> y = model.initial_guess(), yp(model.size());
  for (auto& v : y) v += 0.1 * U(rng);
  for (int bi = 0; bi < mbs.n_bodies(); ++bi) {
    double* p = y.data() + mbs.q_index(bi) + 3;
    const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3]);
    for (int q = 0; q < 4; ++q) p[q] /= n;
  }
  for (auto& v : yp) v = U(rng);
  {  // body c near its reference pose, so that both tires touch
    double* qc = y.data() + mbs.q_index(ic);
    for (int q = 0; q < 3; ++q) qc[q] = c.r0[q] + 0.002 * U(rng);
    double nrm = 0;
    for (int q = 0; q < 4; ++q) qc[3 + q] = c.p0[q] + 0.002 * U(rng), nrm += qc[3 + q] * qc[3 + q];
    for (int q = 0; q < 4; ++q) qc[3 + q] /= std::sqrt(nrm);
  }
  {  // the tires are in contact at this state (else their Jacobians would be trivially 0)
    std::vector<double> out(model.output_info().size());
    model.evaluate_outputs(0.37, y.data(), yp.data(), out.data());
    for (size_t q = 0; q < out.size(); ++q) {
      const std::string& nm = model.output_info()[q].name;
      if (nm.size() > 3 && nm.compare(nm.size() - 3, 3, "_Fz") == 0) {
        CHECK(out[q] > 100.0, "%s = %g N: tire not in contact", nm.c_str(), out[q]);
        std::printf("%s = %.1f N\n", nm.c_str(), out[q]);
      }
    }
  }
  {  // the position-level constraints (Phi on doubles alone, the constraint_violation output)
     // against the residual's own rows of them, row by row, at a state off the manifold
    std::vector<double> r(model.size());
    model.residual(0.37, y.data(), yp.data(), r.data());
    const Index pos0 = mbs.offset() + mbs.size() - mbs.n_constraints() - mbs.n_bodies();
    const std::vector<double> pc = mbs.position_constraints(y.data(), 0.37);
    CHECK(static_cast<Index>(pc.size()) == mbs.n_constraints() + mbs.n_bodies(), "%zu rows", pc.size());
    double worst = 0, diff = 0;
    int off = 0;
    for (size_t q = 0; q < pc.size(); ++q) {
      worst = std::max(worst, std::abs(r[pos0 + q]));
      diff = std::max(diff, std::abs(pc[q] - r[pos0 + q]));
      off += std::abs(r[pos0 + q]) > 1e-6;
    }
    CHECK(off >= mbs.n_constraints() - 1, "only %d of %d joint rows off the manifold", off,
          mbs.n_constraints());
    CHECK(diff <= 1e-15 * worst, "position constraints vs residual rows: %.3g", diff);
    CHECK(mbs.constraint_violation(y.data(), 0.37) == worst, "constraint_violation %.17g vs %.17g",
          mbs.constraint_violation(y.data(), 0.37), worst);
    std::printf("position constraints vs residual rows: %.2e (largest %.4g, %d rows off)\n", diff,
                worst, off);
  }
  for (double cj : {0.0, 2.0, 50.0}) {
    int outside = 0;
    const double err = compare(model, 0.37, y, yp, cj, outside);
    CHECK(err < 1e-6, "cj = %g: worst relative Jacobian error %.3g", cj, err);
    CHECK(outside == 0, "cj = %g: %d FD entries outside the pattern", cj, outside);
  }
  {  // dF/dy' alone: the residual is linear in y', so wide central differences are exact and
     // free of the round-off that large cj amplifies
    const Index n = model.size();
    const CscPattern& P = model.pattern();
    std::vector<double> J1(P.nnz()), J0(P.nnz()), rp(n), rm(n), yy(yp);
    model.jacobian(0.37, y.data(), yp.data(), 1.0, J1.data());
    model.jacobian(0.37, y.data(), yp.data(), 0.0, J0.data());
    double worst = 0, scale = 0;
    for (Index q = 0; q < P.nnz(); ++q) scale = std::max(scale, std::abs(J1[q] - J0[q]));
    for (Index j = 0; j < n; ++j) {
      yy[j] = yp[j] + 0.5, model.residual(0.37, y.data(), yy.data(), rp.data());
      yy[j] = yp[j] - 0.5, model.residual(0.37, y.data(), yy.data(), rm.data());
      yy[j] = yp[j];
      for (Index i = 0; i < n; ++i) {
        const Index sl = P.slot(i, j);
        const double a = sl >= 0 ? J1[sl] - J0[sl] : 0.0;
        worst = std::max(worst, std::abs(a - (rp[i] - rm[i])) / scale);
      }
    }
    CHECK(worst < 1e-10, "dF/dy' vs exact differences: %.3g", worst);
    std::printf("flexible dF/dy': %.2e of the largest entry\n", worst);
  }
  std::printf("flexible multibody Jacobian: n = %ld, nnz = %ld\n", (long)model.size(),
              (long)model.pattern().nnz());

  // mass matrix of body a from the invariants against 1/2 sum m |r_k'|^2 (+ rotary nodes),
  // differentiated twice numerically in the velocities
  {
    const FlexibleData& f = a.flex;
    const int nf = f.n_modes, nu = 6 + nf;
    const double* q = y.data() + mbs.q_index(ia);
    const auto A = rotation(V4<double>{q[3], q[4], q[5], q[6]});
    auto T = [&](const std::vector<double>& u) {
      double e = 0;
      const V3<double> w{u[3], u[4], u[5]};
      for (size_t p = 0; p < f.point_mass.size(); ++p) {
        V3<double> s = f.point_x[p], c{0, 0, 0};
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < nf; ++j) {
            s[i] += f.point_phi[(p * 3 + i) * nf + j] * q[7 + j];
            c[i] += f.point_phi[(p * 3 + i) * nf + j] * u[6 + j];
          }
        const V3<double> v = add(V3<double>{u[0], u[1], u[2]}, mul(A, add(cross(w, s), c)));
        e += 0.5 * f.point_mass[p] * dot(v, v);
      }
      for (size_t n = 0; n < f.node_x.size(); ++n) {
        V3<double> O = w;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < nf; ++j) O[i] += f.node_psi[(n * 3 + i) * nf + j] * u[6 + j];
        const auto& I = f.node_inertia[n];
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) e += 0.5 * O[i] * I[3 * i + j] * O[j];
      }
      return e;
    };
    const std::vector<double> M = mbs.mass_matrix(ia, y.data());
    double worst = 0;
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nu; ++j) {
        // T is quadratic: M_ij = T(e_i + e_j) - T(e_i) - T(e_j) exactly
        std::vector<double> ui(nu, 0.0), uj(nu, 0.0), uij(nu, 0.0);
        ui[i] = 1, uj[j] = 1, uij[i] += 1, uij[j] += 1;
        const double Mij = i == j ? 2 * T(ui) : T(uij) - T(ui) - T(uj);
        worst = std::max(worst, std::abs(Mij - M[i * nu + j]));
      }
    CHECK(worst < 1e-12, "mass matrix vs point sums: %.3g", worst);
    std::printf("flexible mass matrix vs point sums: %.2e\n", worst);
  }
  return pcsim_report("test_multibody_flexible");
}
