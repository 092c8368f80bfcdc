// Wall controllers.
#include "sigran/geometry/wall.hpp"

#include <algorithm>
#include <cmath>

namespace sigran {

Vec3 ForceServo::velocity(const Wall& wall, double /*time*/, double dt) {
  // Particles push the wall along -n; the measured load is that component.
  const double load = -dot(wall.force_from_particles, wall.n);
  filtered_load_ = started_ ? filtered_load_ + filter_weight_ * (load - filtered_load_) : load;
  started_ = true;
  const double error = target_force_ - filtered_load_;
  double speed = gain_ * (error + (integral_time_ > 0.0 ? integral_ / integral_time_ : 0.0));  // > 0: advance
  if (speed > max_speed_) {
    speed = max_speed_;
  } else if (speed < -max_speed_) {
    speed = -max_speed_;
  } else if (integral_time_ > 0.0) {
    integral_ += error * dt;
  }
  // The face normal points from the wall at the particles, so advancing into the sample is along +n.
  return speed * wall.n;
}

Vec3 PaperServo::velocity(const Wall& wall, double /*time*/, double dt) {
  const double stress = -dot(wall.force_from_particles, wall.n) / area_;
  const double advance = 1e-3 * d_min_ * (target_stress_ - stress) / target_stress_;  // m per step
  double speed = advance / dt;
  if (max_speed_ > 0.0) speed = std::clamp(speed, -max_speed_, max_speed_);
  return speed * wall.n;
}

}  // namespace sigran
