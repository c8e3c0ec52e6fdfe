#pragma once
// UA (University of Arizona) analytical tire model of Gim & Nikravesh (Int. J. Vehicle Design
// 11(6) 1990 589-618, "Part 1: pure slips"; 12(1) 1991 19-39, "Part 2: comprehensive slips"),
// the law of the reference paper's §2.3, Eqs. 19-26. One law for the running, guide and
// stabilizing tires; only the contact frame differs (normal up or horizontal).
//
// Brush model with a parabolic pressure distribution over a contact patch of length l:
// bristles adhere from the leading edge over l_a = l_n l and slide behind it.
//   F_x = K_s S_s l_n^2 + mu_x F_z (1 - 3 l_n^2 + 2 l_n^3)                       (Eq. 21)
//   F_y = K_a S_a l_n^2 + mu_y F_z (1 - 3 l_n^2 + 2 l_n^3)  [+ K_g gamma l_n]    (Eq. 23)
//   l_n = 1 - sqrt((K_s S_s)^2 + (K_a S_a)^2) / (3 mu F_z),  clipped at 0        (Eq. 22)
//   M_z1 = 2/3 K_a S_a l l_n^3 + 1/2 mu_y F_z l (1 - 4 l_n^3 + 3 l_n^4)           (Eq. 25)
//   M_z2 = -1/2 l F_ya = -1/2 l (K_a S_a l_n^2 + mu_y F_z (1 - 3 l_n^2 + 2 l_n^3)) (Eq. 26)
// with mu_x = mu cos(beta), mu_y = mu sin(beta), beta the direction of the slip (S_s, S_a).
// Eq. 26 is printed with (1 - 4 l_n^2 + 3 l_n^3); the paper's own definition M_z2 = -l F_ya / 2
// (moment of the lateral force moved from the leading edge to the patch centre) gives the
// F_ya polynomial above, which also gives the brush model's trail l/6 at small slip.
//
// Conventions (contact frame x, y, z = n, right-handed; forces act on the tire):
//   x along the wheel heading (spin axis x normal), z = n the surface normal pointing from the
//   surface to the wheel, y = n x x. S_s > 0 when the tread moves backwards faster than the
//   wheel moves forward (driving): F_x > 0. tan(alpha) = S_a = -V_y / max(|V_x|, |V_r|) (Gim's
//   lateral slip ratio; ISO sign: alpha > 0 gives F_y > 0). So dF_x/dS_s = K_s and
//   dF_y/dalpha = K_alpha (1 + tan^2 alpha) l_n^2 + ... = K_alpha at zero slip.
//   M_z is about +n. Gim and the paper write M_z in SAE axes (z into the road), hence
//   M_z = -(M_z1 + M_z2) here: the aligning moment turns the heading toward the velocity.
//
// Every max()/abs()/sign() of the model is replaced by a smooth version with a documented
// width (UaTireParams), so the law is C-infinity and Newton sees no kinks. All functions are
// templates on the scalar (double or ad::Dual, nestable) and branch only on values in ways that
// pick between algebraically identical forms (for round-off), never between different laws.
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "pcsim/multibody/dual.hpp"
#include "pcsim/multibody/rotation.hpp"

namespace pcsim::tire {

// SI units. Defaults: a running tire of the paper's vehicle (see python/pcsim/tire.py for the
// presets with the basis of every value; values not in the paper are assumptions stated there).
struct UaTireParams {
  double radius = 0.503;       // m, unloaded radius (Table 3: diameter 1006 mm)
  double K_z = 1.2e6;          // N/m, radial (vertical) stiffness
  double C_z = 3.0e3;          // N s/m, radial damping
  double K_s = 8.0e5;          // N, longitudinal slip stiffness dF_x/dS_s at zero slip
  double K_alpha = 4.0e5;      // N/rad, cornering stiffness dF_y/dalpha at zero slip
  double K_gamma = 0.0;        // N/rad, camber stiffness (used only if camber is true)
  bool camber = false;         // camber thrust on/off (running tires have no camber)
  // m, contact-patch width. Gim derives K_s, K_alpha from the tread stiffness per area times
  // w l^2 / 2; this law takes K_s, K_alpha directly (as the UA tire of MSC Adams does), so w
  // only enters the patch area / mean-pressure outputs.
  double width = 0.28;
  double mu_s = 0.8;           // -, static (adhesion) friction coefficient, at zero slip
  double mu_d = 0.7;           // -, sliding friction coefficient
  // -, combined slip |S| = sqrt(S_s^2 + S_a^2) at which mu has fallen to mu_d. Interpolation
  // (Gim & Nikravesh's linear law): mu = mu_s - (mu_s - mu_d) min(|S| / slip_mu, 1).
  // Gim's value is 1 (static at zero slip, sliding at a locked or spinning wheel).
  double slip_mu = 1.0;
  double rolling_resistance = 0.01;  // -, F_rr = c_rr F_z, opposing the rolling direction

  // ---- smoothing widths (all > 0). smax(x, e) = (x + sqrt(x^2 + e^2)) / 2 replaces max(x, 0):
  // it exceeds max(x, 0) by at most e/2 (at x = 0) and by e^2 / (4|x|) away from 0.
  // m: penetration delta -> smax(delta, delta_eps) (the contact switch; its derivative, a
  // smooth step, gates the damper). 0.1 mm: 1/100 of the tires' static deflections (>= 10 mm)
  // and below the beam irregularity amplitude, so the switch is sharp on the model's scale;
  // the error of F_z in contact is K_z delta_eps^2 / (4 delta) (< 0.1 N at 45 mm).
  double delta_eps = 1e-4;
  // N: F_z = smax(K_z delta + C_z delta_dot, force_eps H(delta)) (no tension), H the contact
  // step above. 10 N: 2e-4 of a running tire's static load (5 N at the switch), error
  // force_eps^2 / (4 F_z) = 5e-4 N at 54 kN. Separated (delta < 0): F_z <= K_z delta_eps^2 /
  // (4|delta|) + (C_z |delta_dot| + force_eps / 2) delta_eps^2 / (4 delta^2).
  double force_eps = 10.0;
  // -: |S| -> sqrt(S_s^2 + S_a^2 + slip_eps^2) in beta (cos beta = S_s / |S|), in mu and in the
  // adhesion force sqrt((K_s S_s)^2 + (K_a S_a)^2 + (max(K_s, K_a) slip_eps)^2). Removes the
  // cone singularity at zero slip; relative error slip_eps^2 / (2 |S|^2) away from it, and
  // lambda_0 = max(K) slip_eps / (3 mu F_z) on the initial slopes (dF_x/dS_s at 0 is
  // K_s (1 - lambda_0) + O(lambda_0^2)). 1e-8: lambda_0 ~ 6e-8 for the presets; F_x = F_y = 0
  // exact at zero slip. A small width costs nothing: K S |S| is already C1, and beta's
  // sharp turn is multiplied by the sliding share, which vanishes like |S|^2.
  double slip_eps = 1e-8;
  // -: l_n = smax(1 - lambda, ln_eps), the adhesion/sliding switch. l_n is off by at most
  // ln_eps/2 (at lambda = 1) and ln_eps^2 / (4|1 - lambda|) away; the forces are C1 in slip
  // at the boundary whatever the width (the brush model is flat in l_n there: at lambda = 1
  // the pure-slip error is 2 (ln_eps/2)^3 mu F_z), so only AD needs the smoothing and a small
  // width is harmless for Newton. 1e-4: force error < 1e-6 mu F_z for |1 - lambda| > 0.02.
  double ln_eps = 1e-4;
  // -: the min(|S| / slip_mu, 1) of the friction interpolation, smoothed as
  // 1 - smax(1 - |S|/slip_mu, mu_eps). Error <= (mu_s - mu_d) mu_eps / 2 at |S| = slip_mu only.
  double mu_eps = 1e-3;
  // m/s: |v| -> sqrt(v^2 + speed_eps^2) in the slip denominators (near-zero speed guard: below
  // it the slip ratio becomes a slip velocity / speed_eps, i.e. a stiff damper) and
  // sign(V_r) -> V_r / sqrt(V_r^2 + speed_eps^2) for rolling resistance. 0.05 m/s: the
  // study's speeds are 5.6-22 m/s (20-80 km/h), relative error < 4e-5 there.
  double speed_eps = 0.05;
  // -: Gim's max(|V_x|, |V_r|) denominator, smoothed with a width max_rel_eps (|V_x| + |V_r|)/2
  // proportional to the speed, so the error is a fixed fraction: <= max_rel_eps / 2 of the slip
  // at exact free rolling (|V_x| = |V_r|), vanishing as the slip grows. 1e-3.
  double max_rel_eps = 1e-3;
};

namespace detail {
inline void need(bool ok, const char* field, const char* what, double v) {
  if (!ok)
    throw std::invalid_argument(std::string("UaTireParams.") + field + " " + what + " (got " +
                                std::to_string(v) + ")");
}
}  // namespace detail

// Throws std::invalid_argument naming the field. Call once when a model is assembled: the law
// itself does not check (it runs inside residual evaluations).
inline void validate(const UaTireParams& p) {
  using detail::need;
  struct F {
    const char* name;
    double v;
  };
  const F all[] = {{"radius", p.radius}, {"K_z", p.K_z}, {"C_z", p.C_z}, {"K_s", p.K_s},
                   {"K_alpha", p.K_alpha}, {"K_gamma", p.K_gamma}, {"width", p.width},
                   {"mu_s", p.mu_s}, {"mu_d", p.mu_d}, {"slip_mu", p.slip_mu},
                   {"rolling_resistance", p.rolling_resistance}, {"delta_eps", p.delta_eps},
                   {"force_eps", p.force_eps}, {"slip_eps", p.slip_eps}, {"ln_eps", p.ln_eps},
                   {"mu_eps", p.mu_eps}, {"speed_eps", p.speed_eps},
                   {"max_rel_eps", p.max_rel_eps}};
  for (const F& f : all) need(std::isfinite(f.v), f.name, "must be finite", f.v);
  need(p.radius > 0, "radius", "must be > 0", p.radius);
  need(p.K_z > 0, "K_z", "must be > 0", p.K_z);
  need(p.C_z >= 0, "C_z", "must be >= 0", p.C_z);
  need(p.K_s > 0, "K_s", "must be > 0", p.K_s);
  need(p.K_alpha > 0, "K_alpha", "must be > 0", p.K_alpha);
  need(p.K_gamma >= 0, "K_gamma", "must be >= 0", p.K_gamma);
  need(p.width > 0, "width", "must be > 0", p.width);
  need(p.mu_d > 0, "mu_d", "must be > 0", p.mu_d);
  need(p.mu_s >= p.mu_d, "mu_s", "must be >= mu_d (static friction below sliding friction)",
       p.mu_s);
  need(p.slip_mu > 0, "slip_mu", "must be > 0", p.slip_mu);
  need(p.rolling_resistance >= 0, "rolling_resistance", "must be >= 0", p.rolling_resistance);
  need(p.delta_eps > 0 && p.delta_eps < 0.1 * p.radius, "delta_eps",
       "must be in (0, radius/10)", p.delta_eps);
  need(p.force_eps > 0, "force_eps", "must be > 0", p.force_eps);
  need(p.slip_eps > 0 && p.slip_eps <= 1e-2, "slip_eps", "must be in (0, 1e-2]", p.slip_eps);
  need(p.ln_eps > 0 && p.ln_eps <= 0.1, "ln_eps", "must be in (0, 0.1]", p.ln_eps);
  need(p.mu_eps > 0 && p.mu_eps <= 0.1, "mu_eps", "must be in (0, 0.1]", p.mu_eps);
  need(p.speed_eps > 0, "speed_eps", "must be > 0", p.speed_eps);
  need(p.max_rel_eps > 0 && p.max_rel_eps <= 0.1, "max_rel_eps", "must be in (0, 0.1]",
       p.max_rel_eps);
}

// ---- smooth replacements (value branches choose between identical forms, for round-off)
template <class S, class E = double>
S smooth_max0(const S& x, const E& e) {  // ~ max(x, 0); e may itself be a smooth function
  using std::sqrt;
  const S e2 = S(e) * S(e);
  const S r = sqrt(x * x + e2);
  if (ad::value(x) >= 0) return S(0.5) * (x + r);
  return S(0.5) * e2 / (r - x);  // = (x + r)/2 without cancellation for x << 0
}
template <class S>
S smooth_step(const S& x, double e) {  // d smooth_max0 / dx ~ (x > 0)
  using std::sqrt;
  return S(0.5) + S(0.5) * x / sqrt(x * x + S(e * e));
}
template <class S>
S smooth_abs(const S& x, double e) {  // ~ |x|, >= e
  using std::sqrt;
  return sqrt(x * x + S(e * e));
}

// ---- the force law
template <class S>
struct UaTireInput {
  S delta{0.0};          // m, penetration (> 0 in contact), Eq. 19
  S delta_dot{0.0};      // m/s, its rate
  S slip_ratio{0.0};     // -, S_s (> 0 driving)
  S slip_angle{0.0};     // rad, alpha with tan(alpha) = S_a (Gim's lateral slip ratio)
  S camber{0.0};         // rad, gamma (ignored unless params.camber)
  S rolling_speed{1.0};  // m/s, V_r = R_e omega: only its sign matters (rolling resistance)
};

template <class S>
struct UaTireForces {
  S Fz, Fx, Fy, Mz;  // N, N, N, N m (contact frame, on the tire)
  S My;              // N m, rolling-resistance moment about the spin axis (y), opposing spin
  S Frr;             // N, the same as a force along x at the contact (= My / loaded radius)
  S l;               // m, contact length sqrt(8 r delta)
  S ln;              // -, adhesion-length ratio l_a / l (0 in full sliding)
  S mu, mu_x, mu_y;  // -, friction coefficient and its slip-direction components
  S S_alpha;         // -, lateral slip ratio tan(alpha)
  S slip;            // -, combined slip sqrt(S_s^2 + S_a^2) (smoothed)
  S area;            // m^2, patch area w l
};
// Apply either My (wheel spin as a state) or Frr (no wheel spin dynamics), not both.

template <class S>
UaTireForces<S> ua_tire(const UaTireParams& p, const UaTireInput<S>& in) {
  using std::sqrt;
  using std::tan;
  UaTireForces<S> o;
  // Normal force, Eq. 20 with damping; the damper acts on the smoothed penetration so it
  // switches off together with the spring (no force while approaching the surface).
  const S dp = smooth_max0(in.delta, p.delta_eps);
  const S H = smooth_step(in.delta, p.delta_eps);
  const S F_lin = S(p.K_z) * dp + S(p.C_z) * H * in.delta_dot;
  // The no-tension width shrinks with the contact step: a separated tire carries no
  // smoothing force (it decays like 1/delta^2 instead of staying at force_eps/2).
  o.Fz = smooth_max0(F_lin, S(p.force_eps) * H);
  o.l = sqrt(S(8.0 * p.radius) * dp);
  o.area = S(p.width) * o.l;

  const S Ss = in.slip_ratio;
  const S Sa = tan(in.slip_angle);
  o.S_alpha = Sa;
  o.slip = sqrt(Ss * Ss + Sa * Sa + S(p.slip_eps * p.slip_eps));
  // Friction: linear in the combined slip up to slip_mu, then mu_d (smoothed min).
  const S t = S(1.0) - smooth_max0(S(1.0) - o.slip / S(p.slip_mu), p.mu_eps);
  o.mu = S(p.mu_s) - S(p.mu_s - p.mu_d) * t;
  o.mu_x = o.mu * Ss / o.slip;
  o.mu_y = o.mu * Sa / o.slip;

  const double Kbar = p.K_s > p.K_alpha ? p.K_s : p.K_alpha;
  const S KsS = S(p.K_s) * Ss, KaS = S(p.K_alpha) * Sa;
  const S Fadh = sqrt(KsS * KsS + KaS * KaS + S(Kbar * p.slip_eps * Kbar * p.slip_eps));
  const S lambda = Fadh / (S(3.0) * o.mu * o.Fz);
  const S ln = smooth_max0(S(1.0) - lambda, p.ln_eps);
  o.ln = ln;
  const S ln2 = ln * ln;
  const S m = S(1.0) - ln;
  // 1 - 3 l_n^2 + 2 l_n^3 factored: no cancellation near l_n = 1.
  const S g = m * m * (S(1.0) + S(2.0) * ln);
  o.Fx = KsS * ln2 + o.mu_x * o.Fz * g;
  o.Fy = KaS * ln2 + o.mu_y * o.Fz * g;
  if (p.camber) o.Fy = o.Fy + S(p.K_gamma) * in.camber * ln;
  // M_z1 + M_z2 (Eqs. 25, 26) collected: l l_n^2 (K_a S_a (2 l_n/3 - 1/2) + 3/2 mu_y F_z
  // (1 - l_n)^2). Identical algebraically; the printed sum cancels two terms of size mu F_z l/2
  // near full sliding, which loses digits (and derivative accuracy) there.
  o.Mz = -(o.l * ln2 * (KaS * (S(2.0 / 3.0) * ln - S(0.5)) + S(1.5) * o.mu_y * o.Fz * m * m));

  const S sgn = in.rolling_speed / smooth_abs(in.rolling_speed, p.speed_eps);
  o.Frr = -S(p.rolling_resistance) * o.Fz * sgn;
  o.My = o.Frr * (S(p.radius) - dp);
  return o;
}

// Preload of guide and stabilizing tires: it is nothing but an initial compression. The wheel
// centre is mounted at r - delta0 from the nominal surface with delta0 = preload / K_z, and
// the same law gives F_z = preload there.
inline double preload_compression(const UaTireParams& p, double preload) {
  detail::need(std::isfinite(preload) && preload >= 0, "preload", "must be finite and >= 0",
               preload);
  return preload / p.K_z;
}

// ---- contact frame and slip kinematics
template <class S>
struct UaContactInput {
  mb::V3<S> centre{};         // m, wheel centre (world)
  mb::V3<S> velocity{};       // m/s, wheel-centre velocity (world)
  mb::V3<S> axis{};           // unit spin axis (world), oriented so axis x normal = travel
  S spin{0.0};                // rad/s, wheel spin rate about axis (> 0 rolling forward)
  mb::V3<S> carrier_omega{};  // rad/s, angular velocity of the wheel carrier (world)
  mb::V3<double> normal{{0.0, 0.0, 1.0}};  // unit nominal surface normal, surface -> wheel
  mb::V3<double> track{{1.0, 0.0, 0.0}};   // unit track direction (orthogonal to normal)
  S height{0.0};       // m, surface offset along normal at the contact's track coordinate
  S slope{0.0};        // -, d height / d(track coordinate) there
  S height_rate{0.0};  // m/s, explicit time rate of the surface offset (moving surface)
};

template <class S>
struct UaContactKinematics {
  UaTireInput<S> input;      // delta, delta_dot, slip_ratio, slip_angle, camber, rolling_speed
  mb::V3<S> x{}, y{}, n{};   // contact frame (world): heading, lateral, effective normal
  mb::V3<S> point{};         // contact point on the surface (world): apply the forces here
  S V_x{0.0}, V_y{0.0};      // m/s, carrier-fixed contact-point velocity along x, y
  S R_e{0.0};                // m, effective rolling radius
};

// Surface: the plane n . p = h(t . p) locally, tangent plane at the wheel centre's track
// coordinate (the surface curvature h'' is neglected: second order in the slope variation over
// the patch). Slip: Gim's definitions with the slip velocity divided by max(|V_x|, |V_r|):
//   S_s = (V_r - V_x) / D,  tan(alpha) = -V_y / D,  D = smax(|V_x|, |V_r|),  V_r = R_e spin.
// In braking (|V_x| >= |V_r|) alpha is the geometric slip angle -atan(V_y / |V_x|); in driving
// tan(alpha) = (1 - S_s) tan(alpha_geometric), Gim's traction form. R_e = r - delta/3 (the usual
// approximation of the effective rolling radius of a pneumatic tire, between loaded and free
// radius). Camber gamma = asin(n_e . axis).
template <class S>
UaContactKinematics<S> ua_contact_kinematics(const UaTireParams& p, const UaContactInput<S>& c) {
  using mb::add;
  using mb::cross;
  using mb::dot;
  using mb::scale;
  using mb::sub;
  using std::atan;
  using std::sqrt;
  UaContactKinematics<S> k;
  const mb::V3<S> n0 = mb::cast3<S>(c.normal), t0 = mb::cast3<S>(c.track);
  const S sq = sqrt(S(1.0) + c.slope * c.slope);
  const S inv_sq = S(1.0) / sq;
  k.n = scale(inv_sq, sub(n0, scale(c.slope, t0)));
  const S d = (dot(n0, c.centre) - c.height) * inv_sq;  // centre to tangent plane
  const S sg = dot(k.n, c.axis);
  const S cg = sqrt(S(1.0) - sg * sg);
  k.input.delta = S(p.radius) * cg - d;
  k.input.camber = atan(sg / cg);
  const mb::V3<S> hx = cross(c.axis, k.n);
  k.x = scale(S(1.0) / cg, hx);
  k.y = cross(k.n, k.x);
  // Rim point deepest below the surface, then onto the surface along n.
  const mb::V3<S> down = scale(S(-1.0) / cg, sub(k.n, scale(sg, c.axis)));
  k.point = add(add(c.centre, scale(S(p.radius), down)), scale(k.input.delta, k.n));
  const mb::V3<S> vq = add(c.velocity, cross(c.carrier_omega, sub(k.point, c.centre)));
  k.V_x = dot(k.x, vq);
  k.V_y = dot(k.y, vq);
  k.input.delta_dot = -dot(k.n, c.velocity) + c.height_rate * inv_sq -
                      S(p.radius) * sg / cg * dot(k.n, cross(c.carrier_omega, c.axis));
  k.R_e = S(p.radius) - smooth_max0(k.input.delta, p.delta_eps) / S(3.0);
  const S Vr = k.R_e * c.spin;
  k.input.rolling_speed = Vr;
  const S ax = smooth_abs(k.V_x, p.speed_eps), ar = smooth_abs(Vr, p.speed_eps);
  const S w = S(0.5 * p.max_rel_eps) * (ax + ar);
  const S D = S(0.5) * (ax + ar + sqrt((ax - ar) * (ax - ar) + w * w));
  k.input.slip_ratio = (Vr - k.V_x) / D;
  k.input.slip_angle = atan(-k.V_y / D);
  return k;
}

}  // namespace pcsim::tire
