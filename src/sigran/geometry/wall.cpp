// Wall controllers.
#include "sigran/geometry/wall.hpp"

#include <cmath>

namespace sigran {

Vec3 ForceServo::velocity(const Wall& wall, double /*time*/, double /*dt*/) {
  // Particles push the wall along -n; the measured load is that component.
  const double load = -dot(wall.force_from_particles, wall.n);
  double speed = gain_ * (target_force_ - load);  // positive: advance into the sample
  if (speed > max_speed_) speed = max_speed_;
  if (speed < -max_speed_) speed = -max_speed_;
  // The face normal points from the wall at the particles, so advancing into the sample is along +n.
  return speed * wall.n;
}

}  // namespace sigran
