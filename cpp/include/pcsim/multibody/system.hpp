#pragma once
// Multibody system in the stabilised index-2 (GGL) form of the model notes, section 2.8:
// body i has q_i = [r; p; q_f] (frame origin, Euler parameters, modal coordinates) and
// u_i = [v; w; u_f] (world velocity, body-frame angular velocity, modal rates); the joints'
// position constraints Phi(q) = 0 carry multipliers lambda (velocity level) and mu (position
// level, with the Euler normalisations):
//   q' - T(q) u + Phi^_q^T mu = 0
//   M(q) u' + (Phi_q T)^T lambda - Q(t, q, u) = 0
//   Phi_q T u = 0,   Phi^(q) = 0.
// A rigid body is a flexible body without modes (frame origin at the centre of mass).
// Flexible bodies use the floating frame of reference: a material point is at
// r + A (x + Phi(x) q_f); M(q) and the quadratic-velocity terms come from inertia shape
// integrals computed once (Shabana, Dynamics of Multibody Systems, ch. 5).
// Every element (body, joint, force) writes its residual as a template on the scalar; the
// Jacobian is the same code on forward-mode duals (exact, element by element).
//
// Geometric stiffening (optional, per flexible body; FlexibleData::geometric): the axial
// load that the inertia and gravity field puts on a body stiffens its bending modes. The
// modal equations gain sum_k c_k K_k q_f, with the twelve inertia-load coefficients
// c = [abar (3), alpha (3), w_x^2, w_y^2, w_z^2, w_x w_y, w_y w_z, w_z w_x] (body frame;
// abar = a_0 - g the frame origin's acceleration less gravity, alpha the angular
// acceleration, w the angular velocity) and K_k the modal geometric stiffness matrices of the
// unit load cases: the "geometric stiffness due to inertia loads" of Wallrapp's standard
// input data (O. Wallrapp, Mech. Struct. Mach. 22(3), 1994, 283-304) and of Banerjee &
// Dickens (J. Guidance 13(2), 1990, 221-227). Chosen because it keeps the inertia shape
// integrals linear in q_f (no quadratic shape functions in the mass matrix), the matrices
// are computed once from the FE model (pcsim.flexible.FlexibleLink.geometric_stiffness) or given
// by the user with a mode table, and it is the form commercial floating-frame codes use;
// it is first order in the load (the axial force of the undeformed body) and carries only
// the load that leaves the body at its anchor (the joint the FE load cases are supported
// at), not forces of other joints.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "pcsim/contact/contact_body.hpp"
#include "pcsim/multibody/rotation.hpp"
#include "pcsim/solver/component.hpp"
#include "pcsim/tire/ua_tire.hpp"

namespace pcsim::mb {

constexpr int kGround = -1;
// Modal coordinates per flexible body. The Jacobian's forward-mode duals are sized from it
// at compile time (elements of bodies with up to 6 modes keep their narrower duals, so the
// pantograph's cost does not change); 12 holds e.g. four bending modes in each plane plus
// axial and torsion modes.
constexpr int kMaxModes = 12;
constexpr int kLoadCases = 12;  // inertia-load coefficients of the geometric stiffness

// Modal data of a flexible body in its floating frame (from a beam FE model and a modal
// reduction, see pcsim.flexible). Mass points carry the translational inertia (the FE mass
// integrated by quadrature, so that sums over them are the shape integrals); nodes carry the
// rotary inertia of the cross sections and are where markers attach.
struct FlexibleData {
  int n_modes = 0;
  std::vector<double> point_mass;      // kg
  std::vector<V3<double>> point_x;     // m, undeformed position in the body frame
  std::vector<double> point_phi;       // translational mode shapes, [point][3][n_modes]
  std::vector<V3<double>> node_x;      // m
  std::vector<double> node_phi;        // translational shapes at the nodes, [node][3][n_modes]
  std::vector<double> node_psi;        // rotational (small-angle) shapes, [node][3][n_modes]
  std::vector<std::array<double, 9>> node_inertia;  // kg m^2, rotary inertia in body axes
  std::vector<double> stiffness;       // modal stiffness, n_modes x n_modes (N/m per mode)
  std::vector<double> damping;         // modal damping, n_modes x n_modes
  std::vector<double> q0, u0;          // initial modal coordinates and rates
  // Geometric stiffness of the unit inertia-load cases, [kLoadCases][n_modes][n_modes]
  // (N/m per unit coefficient, see the top of this file); empty: no stiffening.
  std::vector<double> geometric;
  bool empty() const { return point_mass.empty() && node_x.empty(); }
};

struct BodyParams {
  std::string name;
  double mass = 1;                                  // kg
  std::array<double, 9> inertia{1, 0, 0, 0, 1, 0, 0, 0, 1};  // kg m^2, body frame at the COM
  V3<double> r0{0, 0, 0};                           // m, COM position at t0
  V4<double> p0{1, 0, 0, 0};                        // Euler parameters at t0
  V3<double> v0{0, 0, 0};                           // m/s, world frame
  V3<double> w0{0, 0, 0};                           // rad/s, body frame
  // Flexible (or point-described) body: mass, centre of mass and inertia come from `flex`
  // (mass and inertia above are then ignored) and r0 is the frame origin.
  FlexibleData flex;
};

struct Marker {
  int body = kGround;     // body index or kGround
  V3<double> s{0, 0, 0};  // position in the body frame (world frame for the ground); with a
                          // node: offset from the node, carried by its cross section
  int node = -1;          // flexible body: attached to this FE node
};

enum class JointType { Spherical, Revolute, PointInPlane, Fixed, Prismatic, Prescribed, Driven, Rotor };

// Joint between marker i (on body i) and marker j (on body j or the ground):
//   Spherical   P_i = P_j (3 rows)
//   Revolute    spherical + axis_i (body i) parallel to axis_j (body j) (5)
//   PointInPlane  n_j . (P_i - P_j) = 0 with n_j = axis_j on body j (1)
//   Fixed       spherical + body frames keep their relative orientation at t0 (6)
//   Prismatic   P_i - P_j parallel to axis_j on body j, relative orientation kept (5)
//   Prescribed  P_i = P_j + amplitude * sin(2 pi frequency t + phase), orientation of body i
//               kept relative to body j (6): a driven base (e.g. a bogie's motion)
//   Driven      axis_j . (P_i - P_j) = offset + speed t (1): constant forward speed
//   Rotor       revolute about axis_i || axis_j with the rotation angle of body i relative to
//               body j prescribed (6): theta(t) = offset + a smooth spin-up to `speed` over
//               `ramp_time` (theta' = speed (t/T - sin(2 pi t/T)/(2 pi)) for t < T, then
//               speed; the law of Kane, Ryan & Banerjee, J. Guidance 10(2), 1987, 139-151);
//               the angle is measured about axis_j from the perpendicular f_j of axis_j
struct JointParams {
  std::string name;
  JointType type = JointType::Spherical;
  Marker i, j;
  V3<double> axis_i{0, 0, 1};
  V3<double> axis_j{0, 0, 1};
  V4<double> rel_orientation{1, 0, 0, 0};  // Fixed/Prismatic/Prescribed: A_j^T A_i at t0
  V3<double> amplitude{0, 0, 0}, frequency{0, 0, 0}, phase{0, 0, 0};  // Prescribed (m, Hz, rad)
  double offset = 0, speed = 0;  // Driven (m, m/s); Rotor (rad, rad/s)
  double ramp_time = 0;          // Rotor: s (0: full speed from t = 0)
};

// A point whose world position, velocity and acceleration are output (the pantograph head's
// accelerometer).
struct SensorParams {
  std::string name;
  Marker at;
};

// Translational spring-damper between two markers (preload at zero rate), or a constant
// world-frame force at marker i when `point_force` is set, or a linear bushing when `bushing`
// is set: with d = A_j^T (P_i - P_j) - offset (body j axes) the force on marker i is
// A_j (preload3 - k3 .* d - c3 .* d') (air springs, lateral dampers, traction links; the
// moment of an anisotropic stiffness about the frame rotation, second order in d, is left out).
struct ForceParams {
  std::string name;
  Marker i, j;
  double stiffness = 0, damping = 0, free_length = 0, preload = 0;
  bool point_force = false;
  V3<double> force{0, 0, 0};
  bool bushing = false;
  V3<double> k3{0, 0, 0}, c3{0, 0, 0}, preload3{0, 0, 0}, offset{0, 0, 0};
};

// A UA tire (pcsim::tire::ua_tire) between a wheel on a rigid body and a track surface. The
// surface is the plane n . p = surface + h(track . p + profile_shift), h a sampled profile
// (add_profile; none: flat). The wheel has no spin state: it rolls freely (slip ratio 0), so
// the longitudinal force is the rolling resistance; lateral force and aligning moment follow
// from the slip angle, and the normal force from the penetration (no tension).
struct TireParams {
  std::string name;
  Marker wheel;                      // wheel centre on a rigid body
  V3<double> axis{0, 1, 0};          // spin axis in the body frame, axis x normal = travel
  V3<double> normal{0, 0, 1};        // world nominal surface normal, surface -> wheel
  V3<double> track{1, 0, 0};         // world track direction
  double surface = 0;                // m, surface position along normal
  int profile = -1;                  // profile index, -1 = flat
  double profile_shift = 0;          // m
  tire::UaTireParams law;
};

// A track-surface profile sampled at x0 + k dx, interpolated by cubic Hermite splines with
// np.gradient slopes (C1; pcsim.irregularity.SampledProfile.evaluate is the same scheme);
// beyond the samples the end values continue flat.
struct Profile {
  double x0 = 0, dx = 1;
  std::vector<double> values, slopes;
};

class Element;

class MultibodySystem : public Component {
 public:
  explicit MultibodySystem(std::string name, V3<double> gravity = {0, 0, 0});
  ~MultibodySystem() override;

  int add_body(const BodyParams& b);
  int add_joint(const JointParams& j);
  int add_force(const ForceParams& f);
  // Index of the force element called `name`, or -1.
  int force_index(const std::string& name) const;
  // Changes the preload of force `force` of a built system: the preload calibration solves
  // the same model for several preloads (nothing else of the model depends on it).
  void set_force_preload(int force, double preload);
  double force_preload(int force) const;
  int add_sensor(const SensorParams& s);
  int add_profile(double x0, double dx, const std::vector<double>& values);
  int add_tire(const TireParams& t);
  // Tire `tire` runs on a moving surface: unknowns owner->offset() + local + {0..4} are the
  // surface's displacement along the tire normal at the contact, its material rate, the
  // tire's force along world direction `own`, the surface's velocity along `other` and the
  // tire's force along `other` (the girder coupling's; see TireElement).
  void link_tire_surface(int tire, const Component* owner, Index local, V3<double> own,
                         V3<double> other);
  int n_tires() const { return static_cast<int>(tires_.size()); }
  const TireParams& tire(int i) const { return tires_[i]; }

  Index size() const override;
  void differential_ids(double* id) const override;
  void unknown_kinds(int* kind) const override;
  void initial_guess(double* y) const override;
  void pattern(PatternBuilder& p) const override;
  void residual(double t, const double* y, const double* yp, double* r) const override;
  void jacobian(double t, const double* y, const double* yp, double cj,
                JacobianSink& J) const override;
  std::vector<OutputInfo> outputs() const override;
  void evaluate_outputs(double t, const double* y, const double* yp, double* out) const override;
  std::string describe_unknown(Index local) const override;

  int n_bodies() const { return static_cast<int>(bodies_.size()); }
  int n_constraints() const { return n_constraints_; }
  // Global index of body b's q (7 + n_modes) and u (6 + n_modes) unknowns; the body's block
  // is [q, u], contiguous.
  Index q_index(int b) const { return offset() + block_[b]; }
  Index u_index(int b) const { return offset() + block_[b] + 7 + n_modes(b); }
  int n_modes(int b) const { return bodies_[b].flex.n_modes; }
  int block_size(int b) const { return 13 + 2 * n_modes(b); }
  const BodyParams& body(int b) const { return bodies_[b]; }
  // Generalized mass matrix (6 + n_modes square, row-major) of body b at y, and the body's
  // mass, centre of mass (body frame) and inertia about the frame origin at q_f = 0.
  std::vector<double> mass_matrix(int b, const double* y) const;
  // The position-level constraints at y in the order of their multipliers: the joints' Phi
  // (n_constraints), then each body's Euler normalisation |p|^2 - 1.
  std::vector<double> position_constraints(const double* y, double t = 0) const;
  // Largest |Phi| of the joints and normalisations at y (constraint drift).
  double constraint_violation(const double* y, double t = 0) const;
  // Kinetic energy at y.
  double kinetic_energy(const double* y) const;
  const V3<double>& gravity() const { return gravity_; }

 private:
  void build_elements() const;
  V3<double> gravity_;
  std::vector<BodyParams> bodies_;
  std::vector<JointParams> joints_;
  std::vector<ForceParams> forces_;
  std::vector<SensorParams> sensors_;
  std::vector<Profile> profiles_;
  std::vector<TireParams> tires_;
  struct TireLink {
    const Component* owner = nullptr;
    Index local = 0;
    V3<double> own{0, 0, 1}, other{0, 1, 0};
  };
  std::vector<TireLink> tire_links_;
  std::vector<Index> block_;  // offset of each body's block within the component
  Index n_block_ = 0;
  int n_constraints_ = 0;
  mutable std::vector<std::unique_ptr<Element>> elements_;
  mutable std::vector<Element*> force_elements_;  // of each force, or null (none built)
  mutable Index built_offset_ = -1;
};

// A marker of a multibody system as the contact point of a penalty contact (the pantograph's
// strip on the busbar): lateral = world y. Along the track the point moves with the vehicle,
// x = x0 + speed t (its small longitudinal motion relative to the car is neglected).
class MarkerContact : public ContactBody {
 public:
  MarkerContact(const MultibodySystem& system, Marker marker, double x0, double speed);
  void contact_point(double t, const double* y, ContactPoint& cp) const override;
  void contact_values(double t, const double* y, ContactPoint& cp) const override;
  void contact_structure(ContactPoint& cp) const override;
  double contact_x(double t) const override { return x0_ + speed_ * t; }
  double contact_speed() const override { return speed_; }

 private:
  const MultibodySystem& system_;
  Marker marker_;
  double x0_, speed_;
  std::shared_ptr<const struct MarkerContactShape> shape_;  // the marker's shapes, made once
};

}  // namespace pcsim::mb
