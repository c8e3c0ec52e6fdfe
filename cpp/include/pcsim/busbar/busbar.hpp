#pragma once
// Busbar ("rigid catenary"): planar Euler-Bernoulli beam bending in the x-y plane, two-node
// cubic Hermite elements with consistent mass (paper Eqs. 11, 13, 18), on discrete insulator
// supports. Unknowns: free nodal dofs Y = [v, theta]... and their velocities V; rows
//   Y' - V = 0,   M V' + C V + K Y = f_ext.
#include <array>
#include <string>
#include <vector>

#include "pcsim/solver/component.hpp"

namespace pcsim {

enum class BeamEnd { Free, Pinned, Clamped };

struct BusbarSupport {
  double x = 0;                    // m, must coincide with a mesh node
  double stiffness = 0;            // N/m (transverse insulator spring)
  double damping = 0;              // N s/m
  double mass = 0;                 // kg, lumped at the node
  double rotational_stiffness = 0; // N m/rad
  bool rigid = false;              // pin: v = 0 exactly
};

// A window of the busbar that travels with the load: the mesh holds `node_x` (the window),
// shifted along the line by `shift_length` whenever the load is `lag + shift_length` past the
// window's start, up to `max_shifts` times. The busbar must be periodic with period
// shift_length (uniform mesh, identical supports), so the matrices and the Jacobian pattern
// stay the same; the state is re-indexed and the busbar ahead enters at rest.
struct BusbarWindow {
  bool enabled = false;
  double x0 = 0, speed = 0;  // motion of the load the window follows, x = x0 + speed t
  double start = 0;          // m, position of the window's first node on the line at t0
  double shift_length = 0;   // m, one shift (a whole number of spans)
  double lag = 0;            // m, window kept behind the load
  long max_shifts = 0;
  // Absorbing layers at the window's two ends: extra mass-proportional damping
  // alpha(x) = sponge_damping * r^2, r rising from 0 to 1 across the last `sponge_back` /
  // `sponge_front` metres, so waves leave the window instead of reflecting from its ends.
  double sponge_back = 0, sponge_front = 0;  // m
  double sponge_damping = 0;                 // 1/s
  // Static ends: the busbar beyond each end of the window, `static_end_length` of it (cut
  // where the line [0, line_length] ends), held at its static rest on its brackets and
  // condensed onto the end node (a 2 x 2 stiffness and a load). The window then rests where
  // the whole line rests, and the busbar entering at a shift takes that rest shape given
  // the node it joins, so that node's forces do not jump. 0: free window ends. Built on
  // spring supports only (with rigid supports: not built).
  double static_end_length = 0;  // m
  double line_length = 0;        // m, the whole busbar on the line
};

// Lateral position of the insulator brackets' feet along the line: the busbar hangs on the
// track beam, so where the beam's line deviates the brackets carry the busbar with it. Sampled
// at x0 + k dx (line coordinates), linear between samples, the end values continued beyond
// them; empty: the brackets are fixed in space. A support's spring and rotational spring act
// between the busbar and its bracket: k (v - y_b(x_s)), k_r (theta - y_b'(x_s)).
struct BracketLine {
  double x0 = 0, dx = 1;      // m
  std::vector<double> y;      // m
  bool empty() const { return y.empty(); }
  double value(double x) const;
  double slope(double x) const;
};

// Modal form of the busbar (pcsim.busbar_modes builds it from the FE model): the deflection is
//   w(x, t) = w_s(x) + sum_i phi_i(x) eta_i(t) + R(x) F
// with w_s the static deflection on the brackets, phi_i the mass-normalised modes below a
// cut-off (eta'' + C_m eta' + Omega^2 eta = Phi(x_F)^T F), and R the residual
// flexibility at the contact point x, N(x)^T (K^-1 - Phi Omega^-2 Phi^T) N(x): the static
// response of every mode left out to the contact's own force F (static correction, the
// mode-acceleration method), so that the static deflection under the load is the FE model's
// whatever the cut-off. Unknowns [eta, eta'].
// In a window (BusbarWindow) the modes are those of the window with both static ends at
// their full length (the window inside the line); the core then keeps w_s itself (the
// window's static rest on its brackets, solved at every shift: `static_y` is ignored), adds
// the absorbing layers as Phi^T C_layer Phi while they are on and the static ends' stiffness
// changes near the line's ends as Phi^T dS Phi, and projects the shifted nodal state onto the
// modes (eta = Phi^T M (w - w_s)).
struct BusbarModes {
  std::vector<double> omega;     // rad/s, per mode
  std::vector<double> damping;   // 1/s, n_modes x n_modes row-major: Phi^T C Phi
  std::vector<double> shapes;    // n_free x n_modes, row-major, on the FE model's free dofs
  std::vector<double> static_y;  // n_free, m / rad: w_s on the free dofs
  std::vector<double> flexibility;  // n_elements x 16, m/N: residual flexibility of each
                                    // element's 4 nodal dofs (fixed dofs: 0)
  // The last `quasi_static` modes are above the cut-off (a window's end attachments): kept
  // without their modal inertia, C_m eta' + omega^2 eta = loads, so they answer quasi-
  // statically (relaxing at omega^2 / c, far above the band) instead of vibrating; their
  // rates are then algebraic unknowns.
  Index quasi_static = 0;
  // The dense couplings between modes (the window's absorbing layers and static-end changes,
  // discrete support dampers) in Newton's iteration matrix. false: only their diagonal and
  // the quasi-static modes' rows and columns; between two dynamic modes a term c (damping,
  // 1/s) sits beside cj ~ 1/h on the diagonal, a stiffness term k beside cj^2, so leaving them
  // out slows Newton's convergence by a factor of about |c| / cj + |k| / cj^2 per iteration
  // (1e-3 on the study's car), while the dense block's LU fill and solves go. The residual
  // keeps every term: the solution is the same. true: every term (exact Newton).
  bool exact_jacobian = false;
  bool empty() const { return omega.empty(); }
};

// What a load sees of the busbar at a point: w = w0 + sum_k N[k] y[iy[k]], its material rate
// (the point moving at c) c w0_slope + sum_k (N[k] y[iv[k]] + c dN[k] y[iy[k]]), a force F on
// the busbar adds -F N[k] to row iv[k]; R: the residual flexibility (modal form), the extra
// deflection R F under the contact's own force.
struct SurfacePoint {
  bool on = false;
  double w0 = 0, w0_slope = 0, R = 0;
  std::vector<Index> iy, iv;
  std::vector<double> N, dN;
};

struct BusbarParams {
  std::vector<double> node_x;  // m, strictly increasing mesh nodes
  double EI = 0;               // N m^2, lateral bending stiffness
  double mass_per_length = 0;  // kg/m
  double rayleigh_alpha = 0;   // 1/s, C = alpha M + beta K (beam element matrices)
  double rayleigh_beta = 0;    // s
  BeamEnd left_end = BeamEnd::Free, right_end = BeamEnd::Free;
  std::vector<BusbarSupport> supports;
  std::vector<double> probes;  // m, deflection outputs (NaN while outside a window)
  BusbarWindow window;
  BracketLine brackets;
  BusbarModes modes;  // empty: the FE model's nodal unknowns
};

// Cubic Hermite shape functions on an element of length l at xi in [0, 1]:
// value N and x-derivative dN for dofs (v_i, theta_i, v_j, theta_j).
void hermite(double xi, double l, std::array<double, 4>& N, std::array<double, 4>& dN);

class Busbar : public Component {
 public:
  Busbar(std::string name, BusbarParams p);

  void differential_ids(double* id) const override;
  void unknown_kinds(int* kind) const override {
    for (Index i = 0; i < size(); ++i) kind[i] = i < size() / 2 ? 0 : 1;
  }
  // FE form: a node's rotation and rotation rate, 4/27 of its longer adjacent element (the
  // largest of the Hermite rotation shape l xi (1 - xi)^2, at xi = 1/3).
  void unknown_levers(double* lever) const override;
  Index size() const override { return modal() ? 2 * n_modes_ : 2 * n_free_; }
  bool modal() const { return n_modes_ > 0; }
  Index n_modes() const { return n_modes_; }
  // The busbar at line position x (false off the busbar): sp is refilled in place (the modal
  // form's unknown indices, the same at every call, only when they are not there yet).
  bool surface(double x, SurfacePoint& sp) const;
  // Every unknown pair (iy, iv) a surface point may name, for a fixed Jacobian pattern.
  void surface_unknowns(std::vector<Index>& iy, std::vector<Index>& iv) const;
  void linear_part(Triplets& a0, Triplets& a1) const override;
  void pattern(PatternBuilder& p) const override;
  // The window's absorbing layers (not constant: each switches on/off at the shifts).
  void residual(double t, const double* y, const double* yp, double* r) const override;
  void jacobian(double t, const double* y, const double* yp, double cj,
                JacobianSink& J) const override;
  std::vector<OutputInfo> outputs() const override;
  std::string describe_unknown(Index local) const override;
  std::string unknown_group(Index local) const override;
  double next_event_time(double t) const override;
  void apply_event(double t, double* y, double* yp) override;
  // Line position of the window's first node (0 without a window).
  double origin() const { return origin_; }
  long shifts() const { return shifts_; }
  void evaluate_outputs(double t, const double* y, const double* yp, double* out) const override;

  const BusbarParams& params() const { return p_; }
  Index n_nodes() const { return static_cast<Index>(p_.node_x.size()); }
  Index n_elements() const { return n_nodes() - 1; }
  Index n_free() const { return n_free_; }
  Index support_node(Index s) const { return support_node_[s]; }
  double x_begin() const { return origin_ + p_.node_x.front(); }
  double x_end() const { return origin_ + p_.node_x.back(); }

  // Global index of the displacement (Y) and velocity (V) unknown of nodal dof d
  // (d = 2*node + {0: v, 1: theta}); -1 if the dof is fixed.
  // (FE form only: the modal form has no nodal unknowns.)
  Index y_index(Index d) const { return free_[d] < 0 ? -1 : offset() + free_[d]; }
  Index v_index(Index d) const { return free_[d] < 0 ? -1 : offset() + n_free_ + free_[d]; }
  // Value of a fixed nodal dof d: zero, or, where the busbar hangs on a bracket line, the
  // bracket's lateral position (v) or slope (theta) at the node (a pinned end or a rigid
  // support pinned to its bracket, not to a point in space).
  double fixed_value(Index d) const { return fixed_value_.empty() ? 0.0 : fixed_value_[d]; }
  // Element containing x and the local coordinate xi; false off the beam. A point within
  // round-off (1e-12 of the length) of an end counts as at the end: an end time computed as
  // length / speed may put the last point a few ulps past it.
  bool locate(double x, Index& element, double& xi) const;
  double element_length(Index e) const { return p_.node_x[e + 1] - p_.node_x[e]; }
  // Lateral deflection and slope at x from the state.
  double deflection(double x, const double* y) const;
  // The 2 x 2 stiffness (row-major, on v, theta of the end node) of a window's static end
  // at its full length, the window inside the line (zeros without static ends): what the
  // windowed modal form's modes are computed with.
  std::array<double, 4> interior_static_end_stiffness(bool front) const;

 private:
  BusbarParams p_;
  std::vector<Index> free_;  // nodal dof -> local free index or -1
  std::vector<Index> dof_of_free_;  // local free index -> nodal dof
  Index n_free_ = 0;
  Index n_modes_ = 0;
  // The modal damping has off-diagonal terms (discrete support dampers, layers): applied as a
  // dense product in the residual rather than through the linear part's sparse rows.
  bool dense_damping_ = false;
  std::vector<double> node_shapes_;  // modal form: (2 n_nodes) x n_modes, fixed dofs 0
  std::vector<double> node_static_;  // modal form: 2 n_nodes, w_s with the fixed values
  std::vector<Index> support_node_;
  std::vector<double> bracket_y_, bracket_slope_;  // per support, at the window's position
  std::vector<double> fixed_value_;  // per nodal dof (empty without brackets)
  std::vector<double> fixed_load_;   // per free velocity row: -K_ij fixed_value_j
  void update_brackets();
  // The static rest of the free dofs of nodes >= first given u at the others (u: every
  // nodal dof's displacement, fixed ones at their values), on the supports' springs to their
  // brackets and the static ends: the busbar entering a window, or (first = 0) the whole
  // window's w_s.
  void static_rest(Index first, std::vector<double>& u) const;
  void enter_at_rest(double* y) const;
  // The busbar beyond a window end at rest, condensed onto the end node: its force on that
  // node is S u - g (u = the node's v, theta; residual sign). `on` false: a free end.
  struct StaticEnd {
    bool on = false;
    Index node = 0;
    double S[2][2] = {{0, 0}, {0, 0}};
    double g[2] = {0, 0};
  };
  StaticEnd front_end_, back_end_;
  std::vector<Index> support_at_node_;  // window node -> support index, -1: none
  void update_static_ends();
  StaticEnd condense(Index node, int dir, Index n_elements) const;
  void setup_modes();
  // Windowed modal form: the layers' and static ends' modal matrices for the window's
  // position, and w_s there.
  struct ModalWindow {
    std::vector<double> sponge_back, sponge_front;  // n x n: Phi^T C_layer Phi
    StaticEnd interior_front, interior_back;        // what the modes were computed with
    std::vector<double> damping;                    // n x n: the layers on now (+ the
                                                    // modal damping if dense_damping_)
    std::vector<double> stiffness;                  // n x n: Phi^T (S - S_interior) Phi
    bool damping_on = false, stiffness_on = false;
  } mw_;
  void update_modal_window();
  // The modal form's dense n x n blocks for the residual and the Jacobian, or nullptr: the
  // damping (the window's layers on now and a dense modal damping; without a window the
  // dense modal damping) on the rates, the static ends' change on the modal coordinates.
  const std::vector<double>* modal_dense_damping() const;
  const std::vector<double>* modal_dense_stiffness() const;
  // Is the dense blocks' coupling of mode j into mode i's row in the iteration matrix?
  // (BusbarModes::exact_jacobian)
  bool modal_coupling_in_jacobian(Index i, Index j) const;
  StaticEnd interior_static_end(bool front) const;  // full length, the window inside the line
  // nodal dofs from modal coordinates (free dofs; fixed ones 0) + base
  void modal_to_nodal(const double* eta, const double* base, std::vector<double>& u) const;
  // eta = Phi^T M x over the free dofs (x: nodal, fixed dofs ignored)
  void nodal_to_modal(const std::vector<double>& x, double* eta) const;
  void element_stiffness(Index e, double Ke[4][4]) const;
  double origin_ = 0;  // window position on the line
  long shifts_ = 0;
  Index shift_nodes_ = 0;
  struct SpongeElement {
    Index element;
    bool front;      // in the layer ahead of the load (else behind it)
    double C[4][4];  // N s/m: the layer's damping alpha(x) times the element's consistent mass
  };
  std::vector<SpongeElement> sponge_;
  void setup_sponges();
  // f(velocity unknowns of the element's 4 dofs (-1: fixed), C) for each layer element in force
  template <class F>
  void for_each_active_sponge(F&& f) const;
};

}  // namespace pcsim
