// Wall controllers.
#include "sigran/geometry/wall.hpp"

#include <cstdint>
#include <stdexcept>
#include <string>

#include "sigran/io/binary_io.hpp"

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

namespace {
enum ControllerTag : std::uint8_t { kForceServo = 1, kPaperServo = 2 };
}

void WallController::save(BinaryWriter&) const {
  throw std::logic_error("this wall controller cannot be checkpointed (no save())");
}

void ForceServo::save(BinaryWriter& out) const {
  out.put<std::uint8_t>(kForceServo);
  for (double x : {target_force_, gain_, max_speed_, filter_weight_, integral_time_, filtered_load_, integral_}) out.put(x);
  out.put<std::uint8_t>(started_ ? 1 : 0);
}

void PaperServo::save(BinaryWriter& out) const {
  out.put<std::uint8_t>(kPaperServo);
  for (double x : {target_stress_, area_, d_min_, max_speed_}) out.put(x);
}

std::shared_ptr<WallController> load_controller(BinaryReader& in) {
  const auto tag = in.get<std::uint8_t>();
  if (tag == kForceServo) {
    auto c = std::make_shared<ForceServo>(0.0, 0.0, 0.0);
    for (double* x : {&c->target_force_, &c->gain_, &c->max_speed_, &c->filter_weight_, &c->integral_time_,
                      &c->filtered_load_, &c->integral_})
      in.get(*x);
    c->started_ = in.get<std::uint8_t>() != 0;
    return c;
  }
  if (tag == kPaperServo) {
    const double target = in.get<double>(), area = in.get<double>(), d_min = in.get<double>();
    const double max_speed = in.get<double>();
    return std::make_shared<PaperServo>(target, area, d_min, max_speed);
  }
  in.fail("unknown wall controller kind " + std::to_string(tag));
}

}  // namespace sigran
