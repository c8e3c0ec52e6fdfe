#pragma once
// Flexible track-beam girders: the car's tires run on them and the busbar's insulator brackets
// are bolted to them. The girders of one bending plane (vertical: deflection +z; lateral: +y)
// are planar Hermite beams on their bearings, one Busbar component per girder and plane, side
// by side along the line. This component couples them to the tires and to the busbar:
//  - tire i (a tire of the multibody system, linked with link_tire_surface) reads the deflection
//    u of the girder of its own plane (running tires: vertical; guide and stabilizing: lateral)
//    under its contact point x_i = x0 + speed t along its normal, w_i = s_i u(x_i), and its
//    material rate wd_i = s_i (du/dt + speed du/dx); and the velocity vt_i = du'/dt of the other
//    plane's girder there, tangential to the face (a guide tire's vertical slip is relative to
//    the deflecting face). Its force components along the two planes' directions, F_i and
//    Ft_i, load the girders at x_i through the elements' shape functions. The five unknowns
//    [w, wd, F, vt, Ft] are algebraic, with rows w - s u = 0, wd - s (...) = 0, F - F_own = 0,
//    vt - du'/dt = 0, Ft - F_other = 0 (the tire element writes the force parts): the moving
//    contact then makes one dense row or column per unknown in the fixed pattern, not one per
//    body unknown.
//  - busbar support s at x_s hangs on the lateral girder there: its spring and damper act
//    between the busbar and the girder, k (v - u(x_s) - y_b) + c (v' - u'(x_s)), its rotational
//    spring on theta - du/dx (y_b: the bracket line, the beam's geometry); constant coefficients.
#include <array>
#include <string>
#include <vector>

#include "pcsim/busbar/busbar.hpp"
#include "pcsim/multibody/system.hpp"

namespace pcsim {

struct GirderTire {
  int tire = -1;             // tire index in the multibody system
  int plane = 0;             // 0: on the vertical girders, 1: on the lateral ones
  double sign = 1.0;         // tire normal . deflection direction of that plane (+z or +y)
  double x0 = 0, speed = 0;  // m, m/s: contact point along the line, x = x0 + speed t
};

class GirderCoupling : public Component {
 public:
  // busbar: the busbar whose supports hang on the lateral girders (nullptr: none).
  GirderCoupling(std::string name, std::vector<const Busbar*> vertical,
                 std::vector<const Busbar*> lateral, mb::MultibodySystem& mbs,
                 std::vector<GirderTire> tires, const Busbar* busbar);

  static constexpr Index kPerTire = 5;  // w, wd, F, vt, Ft
  Index size() const override { return kPerTire * static_cast<Index>(tires_.size()); }
  void differential_ids(double* id) const override;
  void unknown_kinds(int* kind) const override;
  void linear_part(Triplets& a0, Triplets& a1) const override;
  void pattern(PatternBuilder& p) const override;
  void residual(double t, const double* y, const double* yp, double* r) const override;
  void jacobian(double t, const double* y, const double* yp, double cj,
                JacobianSink& J) const override;
  std::string describe_unknown(Index local) const override;
  // A tire rolling from one girder onto the next: the rate of the surface under it jumps
  // (the girders' end slopes differ), so the integrator stops there and restarts.
  double next_event_time(double t) const override;
  void apply_event(double t, double* y, double* yp) override;

 private:
  struct Where {
    const Busbar* girder = nullptr;
    Index element = 0;
    std::array<double, 4> N{}, dN{};
  };
  bool locate(int plane, double x, Where& w) const;
  // the girder tire i is on (index in its plane, -1: before the first, n: after the last),
  // kept until its crossing event, so that the residual is continuous between events
  bool on_girder(size_t i, int plane, double t, Where& w) const;
  double next_crossing(size_t i) const;  // time tire i leaves its girder (infinity: never)
  std::vector<int> current_;
  std::array<std::vector<const Busbar*>, 2> girders_;
  const mb::MultibodySystem& mbs_;
  std::vector<GirderTire> tires_;
  std::vector<std::string> tire_names_;
  const Busbar* busbar_;
  struct Bracket {
    Index v, theta;  // busbar Y unknowns (global) of the support node; V rows: v_index
    Index rv, rt;
    Where at;
    double k, c, kr, yb, slope;
  };
  std::vector<Bracket> brackets_;
};

}  // namespace pcsim
