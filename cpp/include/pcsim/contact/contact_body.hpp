#pragma once
// What a penalty contact needs from the body that touches the busbar: the lateral (+y)
// position and velocity of its contact point with their gradients, and where a lateral force
// on that point goes in the body's equations.
#include <vector>

#include "pcsim/solver/sparse.hpp"

namespace pcsim {

struct ContactPoint {
  double pos = 0, vel = 0;        // m, m/s: lateral position and velocity of the point
  std::vector<Index> cols;        // unknowns that pos and vel depend on
  std::vector<double> dpos, dvel; // d pos / d cols, d vel / d cols
  std::vector<Index> rows;        // rows of the body's equations receiving the force
  std::vector<double> gen;        // generalized force of a unit force in -y (the reaction
                                  // the busbar exerts), added as r[rows] += F gen
  std::vector<double> dgen;       // d gen / d cols, row-major rows x cols (moment arms)
};

class ContactBody {
 public:
  virtual ~ContactBody() = default;
  virtual void contact_point(double t, const double* y, ContactPoint& cp) const = 0;
  // pos, vel and gen only (what the residual needs): the gradients may be left as they were.
  virtual void contact_values(double t, const double* y, ContactPoint& cp) const {
    contact_point(t, y, cp);
  }
  // Structure only (cols and rows), for the Jacobian pattern.
  virtual void contact_structure(ContactPoint& cp) const = 0;
  virtual double contact_x(double t) const = 0;  // position along the track
  virtual double contact_speed() const = 0;      // d contact_x / dt
};

}  // namespace pcsim
