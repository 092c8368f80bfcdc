// Wall controllers.
#include "sigran/geometry/wall.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "sigran/core/binary_io.hpp"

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
  stress_sum_ += -dot(wall.force_from_particles, wall.n) / area_;
  if (++steps_in_update_ >= update_steps_) {
    const double stress = stress_sum_ / steps_in_update_;
    const double advance = 1e-3 * d_min_ * (target_stress_ - stress) / target_stress_;  // m per update
    speed_ = advance / (update_steps_ * dt);
    if (max_speed_ > 0.0) speed_ = std::clamp(speed_, -max_speed_, max_speed_);
    steps_in_update_ = 0;
    stress_sum_ = 0.0;
  }
  return speed_ * wall.n;
}

Vec3 StiffnessServo::velocity(const Wall& wall, double /*time*/, double dt) {
  const double load = -dot(wall.force_from_particles, wall.n);
  const double tau = response_time();
  const double weight = std::min(1.0, dt / (0.1 * tau));
  filtered_load_ = started_ ? filtered_load_ + weight * (load - filtered_load_) : load;
  started_ = true;
  const double touch = touch_fraction_ * target_force_;
  if (!touched_ && filtered_load_ >= touch) {
    touched_ = true;
    touch_travel_ = window_travel_ = travel_;
    touch_load_ = window_load_ = filtered_load_;
    window_time_ = 0.0;
  } else if (touched_ && !frozen_ && filtered_load_ < 0.5 * touch) {
    // Top grains struck and pushed aside, not the bed (the load fell back): approach again at the cap.
    touched_ = false;
  }
  double speed = max_speed_;  // > 0: advance; at the cap until the bed carries load
  if (touched_) {
    // While loading, the stiffness is measured as it goes: the larger of the secant since the touch
    // and the tangent over the last half response time. The top grains give way first (a low secant:
    // the platen may hurry); the bed's tangent near the target is steeper than any secant (it slows
    // down in time). Frozen once the target is reached.
    window_time_ += dt;
    if (!frozen_ && window_time_ >= 0.5 * response_periods_ * std::sqrt(mass_ / estimate_)) {
      const double pushed = travel_ - touch_travel_, gained = filtered_load_ - touch_load_;
      const double stepped = travel_ - window_travel_, rose = filtered_load_ - window_load_;
      double k = 0.0;
      if (pushed > 0.0 && gained > 0.0) k = gained / pushed;
      if (stepped > 0.0 && rose > 0.0) k = std::max(k, rose / stepped);
      // At most 3 times the estimate: a load that rises while the platen rams the bed includes the
      // bed's inertia (a stress rho c v: at full scale 1 MPa at 2 m/s), which reads as a stiffness ten
      // times the bed's and froze a sluggish loop (+3 % for 50 000 steps). At least a tenth of it: the
      // bed compacts as it is loaded (its secant at 50 kPa is a fifth of the elastic estimate), and a
      // loop that assumes the elastic stiffness there crawls; with a floor of a third the slice of
      // results/consolidation-slice-2026-12-22 took an eighth more steps at 50 kPa; a thirtieth
      // overshot the mean by 2 % and gained nothing.
      if (k > 0.0) {
        stiffness_ = std::clamp(k, estimate_ / 10.0, 3.0 * estimate_);
        measured_ = true;
      }
      window_time_ = 0.0;
      window_travel_ = travel_;
      window_load_ = filtered_load_;
    }
    if (filtered_load_ >= target_force_ && !frozen_) {
      // What the integral gathered on the way up would carry the platen past the target (3 % at full
      // scale, decaying over 10 000 steps): from here it gathers only the bed's creep.
      frozen_ = true;
      integral_ = 0.0;
    }
    if (filtered_load_ >= integral_from_ * target_force_) integrating_ = true;
    const double error = target_force_ - filtered_load_;
    // The integral only near the target (from integral_from of it): over the whole approach it would
    // wind up and overshoot; a bed that creeps as it is loaded keeps a proportional loop below the
    // target, so an integral that waits for the target may never act (StiffnessServo tests).
    const double integral = integrating_ ? integral_ / (2.0 * tau) : 0.0;
    speed = (error + integral) / (stiffness_ * tau);
    if (speed > max_speed_) {
      speed = max_speed_;
    } else if (speed < -max_speed_) {
      speed = -max_speed_;
    } else if (integrating_) {
      integral_ += error * dt;
    }
  }
  travel_ += speed * dt;
  return speed * wall.n;
}

namespace {
// 4: the stiffness servo before integral_from (its integral from the target on).
enum ControllerTag : std::uint8_t {
  kForceServo = 1,
  kPaperServo = 2,
  kPaperServoUpdates = 3,
  kStiffnessServoV1 = 4,
  kStiffnessServo = 5
};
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
  out.put<std::uint8_t>(kPaperServoUpdates);
  for (double x : {target_stress_, area_, d_min_, max_speed_, stress_sum_, speed_}) out.put(x);
  out.put<std::int32_t>(update_steps_);
  out.put<std::int32_t>(steps_in_update_);
}

void StiffnessServo::save(BinaryWriter& out) const {
  out.put<std::uint8_t>(kStiffnessServo);
  for (double x : {target_force_, max_speed_, mass_, estimate_, stiffness_, response_periods_, touch_fraction_, filtered_load_,
                   integral_, touch_travel_, touch_load_, travel_, window_travel_, window_load_, window_time_})
    out.put(x);
  for (bool b : {started_, touched_, measured_, frozen_}) out.put<std::uint8_t>(b ? 1 : 0);
  out.put(integral_from_);
  out.put<std::uint8_t>(integrating_ ? 1 : 0);
}

std::shared_ptr<WallController> load_controller(BinaryReader& in) {
  const auto tag = in.get<std::uint8_t>();
  if (tag == kStiffnessServo || tag == kStiffnessServoV1) {
    auto c = std::make_shared<StiffnessServo>(0.0, 0.0, 0.0, 0.0);
    for (double* x : {&c->target_force_, &c->max_speed_, &c->mass_, &c->estimate_, &c->stiffness_, &c->response_periods_,
                      &c->touch_fraction_, &c->filtered_load_, &c->integral_, &c->touch_travel_, &c->touch_load_,
                      &c->travel_, &c->window_travel_, &c->window_load_, &c->window_time_})
      in.get(*x);
    for (bool* b : {&c->started_, &c->touched_, &c->measured_, &c->frozen_}) *b = in.get<std::uint8_t>() != 0;
    c->integral_from_ = 1.0;
    c->integrating_ = c->frozen_;
    if (tag == kStiffnessServo) {
      in.get(c->integral_from_);
      c->integrating_ = in.get<std::uint8_t>() != 0;
      if (!(c->integral_from_ > 0.0 && c->integral_from_ <= 1.0))
        in.fail("inconsistent stiffness servo state");
    }
    if (!(c->mass_ > 0.0 && c->estimate_ > 0.0 && c->stiffness_ > 0.0 && c->response_periods_ > 0.0)) in.fail("inconsistent stiffness servo state");
    return c;
  }
  if (tag == kForceServo) {
    auto c = std::make_shared<ForceServo>(0.0, 0.0, 0.0);
    for (double* x : {&c->target_force_, &c->gain_, &c->max_speed_, &c->filter_weight_, &c->integral_time_,
                      &c->filtered_load_, &c->integral_})
      in.get(*x);
    c->started_ = in.get<std::uint8_t>() != 0;
    return c;
  }
  if (tag == kPaperServo || tag == kPaperServoUpdates) {  // 2: written before update_steps existed
    const double target = in.get<double>(), area = in.get<double>(), d_min = in.get<double>();
    const double max_speed = in.get<double>();
    if (tag == kPaperServo) return std::make_shared<PaperServo>(target, area, d_min, max_speed);
    auto c = std::make_shared<PaperServo>(target, area, d_min, max_speed);
    in.get(c->stress_sum_);
    in.get(c->speed_);
    c->update_steps_ = in.get<std::int32_t>();
    c->steps_in_update_ = in.get<std::int32_t>();
    if (c->update_steps_ < 1 || c->steps_in_update_ < 0 || c->steps_in_update_ >= c->update_steps_)
      in.fail("inconsistent eq. 7 servo state");
    return c;
  }
  in.fail("unknown wall controller kind " + std::to_string(tag));
}

}  // namespace sigran
