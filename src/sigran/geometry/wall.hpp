// Rigid walls: finite rectangular faces with a thickness behind them (a thin box), so that the halves
// of a split box have lips and edges that particles cannot slip past.
// The face is the rectangle centred at `center`, spanned by unit axes u and v (half extents half_u,
// half_v), facing along n = u x v; the solid occupies 0 >= (x - center).n >= -thickness.
// A wall moves by translation only: fixed, at a prescribed velocity, or under a controller that sets its
// velocity every step from the force it measures (the platen servo plugs in here).
#pragma once

#include <algorithm>
#include <cmath>

#include <memory>
#include <string>

#include "sigran/core/vec3.hpp"

namespace sigran {

struct Wall;

// Sets a wall's velocity once per step from its state (measured force, position, time).
class BinaryWriter;
class BinaryReader;

class WallController {
 public:
  virtual ~WallController() = default;
  virtual Vec3 velocity(const Wall& wall, double time, double dt) = 0;
  // Checkpoints: a kind tag and the whole state (settings and memory), read back by load_controller.
  // A controller without save() cannot be checkpointed (std::logic_error).
  virtual void save(BinaryWriter& out) const;
};
std::shared_ptr<WallController> load_controller(BinaryReader& in);

// Velocity-limited proportional-integral force servo along the wall normal: it drives the force that
// particles exert on the wall along -n towards `target_force` (N), with speed gain (m/s per N), an
// optional integral time (s; 0: proportional only) and a speed cap. The integral removes the steady lag
// of a purely proportional servo behind a dilating sample; it is frozen while the speed is capped (no
// wind-up). The measured load is smoothed by an exponential moving average over `filter_steps` steps
// (1: none): the few grains touching a wall rattle, and a servo that chases each rattle limit-cycles.
class ForceServo final : public WallController {
 public:
  ForceServo(double target_force, double gain, double max_speed, double filter_steps = 1.0, double integral_time = 0.0)
      : target_force_(target_force),
        gain_(gain),
        max_speed_(max_speed),
        filter_weight_(1.0 / std::max(1.0, filter_steps)),
        integral_time_(integral_time) {}
  Vec3 velocity(const Wall& wall, double time, double dt) override;
  void save(BinaryWriter& out) const override;
  double target_force() const { return target_force_; }
  double gain() const { return gain_; }  // m/s per N
  double filtered_load() const { return filtered_load_; }

 private:
  double target_force_, gain_, max_speed_, filter_weight_, integral_time_;
  double filtered_load_ = 0.0;
  double integral_ = 0.0;  // N s, of the force error
  bool started_ = false;
  friend std::shared_ptr<WallController> load_controller(BinaryReader& in);
};

// The seed paper's servo (its eq. 7): per update the wall advances by 1e-3 d_min (S_r - S_t) / S_r along
// its normal, S_r the required and S_t the measured stress (load / area). Unloaded, that is a speed of
// 1e-3 d_min / dt (tens of m/s at real glass stiffness), which would hit the sample like a hammer: the
// speed is capped at `max_speed` (m/s; 0: uncapped). With `update_steps` = 1 the update is every time
// step, as the paper writes it. At real stiffness and a small time step that loop chatters: the stress
// answers a step's move only after the top grains' contact period (tens of steps), so the platen runs
// at its cap into and out of the bed, the instantaneous stress swinging between 0 and twice the target.
// With update_steps = N, S_t is the mean stress of the last N steps and the update's advance is spread
// evenly over the next N (eq. 7 per servo step of N time steps, as in a code whose time step is N times
// ours): the grains answer within the update, and the loop is stable while the quasi-static gain
// 1e-3 d_min / S_r x dS/dz stays below 2.
class PaperServo final : public WallController {
 public:
  PaperServo(double target_stress, double area, double d_min, double max_speed = 0.0, int update_steps = 1)
      : target_stress_(target_stress),
        area_(area),
        d_min_(d_min),
        max_speed_(max_speed),
        update_steps_(std::max(1, update_steps)) {}
  Vec3 velocity(const Wall& wall, double time, double dt) override;
  void save(BinaryWriter& out) const override;
  double target_stress() const { return target_stress_; }

 private:
  double target_stress_, area_, d_min_, max_speed_;
  int update_steps_;
  int steps_in_update_ = 0;   // steps measured since the last update
  double stress_sum_ = 0.0;   // Pa, over those steps
  double speed_ = 0.0;        // m/s along n, from the last update
  friend std::shared_ptr<WallController> load_controller(BinaryReader& in);
};

// A force servo that measures the stiffness of what it pushes on and sets its gain from it, for beds as
// stiff as real glass. Until the (smoothed) load reaches touch_fraction of the target it advances at
// max_speed; from there it records the load against its travel, and every half response time K is the
// larger of the secant since the touch and the tangent over that half, kept between a tenth and 3 times the
// expected stiffness (a load that rises while the platen rams the bed includes its inertia); K is frozen
// when the load first reaches the target (the bed's stiffness at the stress that is then held; during
// shearing the platen's travel no longer measures it). The response time follows from K and
// the mass it moves, tau = response_periods sqrt(mass / K): the bed's own period (a wave's transit
// through the sample and back is of that order), so the loop neither outruns the grains nor lags them by
// more than a few periods. Proportional-integral (integral time 2 tau, frozen while the speed is capped),
// with the load smoothed over tau / 10; the speed capped at max_speed.
class StiffnessServo final : public WallController {
 public:
  // integral_from: the share of the target load from which the integral acts (1: once the target has
  // been reached; an older checkpoint is read so).
  StiffnessServo(double target_force, double max_speed, double mass, double expected_stiffness,
                 double response_periods = 1.5, double touch_fraction = 0.3, double integral_from = 0.9)
      : target_force_(target_force),
        max_speed_(max_speed),
        mass_(mass),
        estimate_(expected_stiffness),
        stiffness_(expected_stiffness),
        response_periods_(response_periods),
        touch_fraction_(touch_fraction),
        integral_from_(integral_from) {}
  Vec3 velocity(const Wall& wall, double time, double dt) override;
  void save(BinaryWriter& out) const override;
  double stiffness() const { return stiffness_; }  // N/m, in use
  double target_force() const { return target_force_; }
  // A new target (N) on a face whose area changes as its neighbours move (a triaxial cell's walls): the
  // stiffness and the integral carry on.
  void set_target_force(double force) { target_force_ = force; }
  bool measured() const { return measured_; }      // from the bed's own secant
  double response_time() const { return response_periods_ * std::sqrt(mass_ / stiffness_); }  // s

 private:
  double target_force_, max_speed_, mass_, estimate_, stiffness_, response_periods_, touch_fraction_;
  double integral_from_;
  double filtered_load_ = 0.0, integral_ = 0.0;  // N; N s of the force error
  double touch_travel_ = 0.0, touch_load_ = 0.0, travel_ = 0.0;  // m along n since the start; N
  double window_travel_ = 0.0, window_load_ = 0.0, window_time_ = 0.0;  // m, N, s: the tangent's window
  bool started_ = false, touched_ = false, measured_ = false, frozen_ = false, integrating_ = false;
  friend std::shared_ptr<WallController> load_controller(BinaryReader& in);
};

enum class WallMotion { Fixed, Velocity, Controlled };

struct Wall {
  std::string name;
  Vec3 center, u{1, 0, 0}, v{0, 1, 0}, n{0, 0, 1};
  double half_u = 0.0, half_v = 0.0, thickness = 0.0;  // m
  int material = 0;
  WallMotion motion = WallMotion::Fixed;
  Vec3 velocity;  // m/s, current
  std::shared_ptr<WallController> controller;

  // Measured each step: force and torque (about `center`) that the particles exert on the wall.
  Vec3 force_from_particles;
  Vec3 torque_from_particles;
  Vec3 displacement;  // m, since the start of the run
  double work = 0.0;  // J, cumulative work of the wall on the particles
};

// Closest-point contact between a sphere and a wall's box. Returns false when they do not touch
// within `margin` (the list-building skin); otherwise the unit normal (wall -> sphere) and overlap.
inline bool wall_contact(const Wall& w, const Vec3& x, double radius, double margin, Vec3& normal,
                         double& overlap) {
  const Vec3 d = x - w.center;
  const double a = dot(d, w.u), b = dot(d, w.v), h = dot(d, w.n);
  const double ca = a < -w.half_u ? -w.half_u : (a > w.half_u ? w.half_u : a);
  const double cb = b < -w.half_v ? -w.half_v : (b > w.half_v ? w.half_v : b);
  const double ch = h > 0.0 ? 0.0 : (h < -w.thickness ? -w.thickness : h);
  const Vec3 gap = (a - ca) * w.u + (b - cb) * w.v + (h - ch) * w.n;
  const double dist2 = norm2(gap);
  if (dist2 > (radius + margin) * (radius + margin)) return false;
  if (dist2 > 0.0) {
    const double dist = std::sqrt(dist2);
    normal = (1.0 / dist) * gap;
    overlap = radius - dist;
    return true;
  }
  // Centre inside the solid: push out through the nearest face.
  double depth = -h;
  normal = w.n;
  auto consider = [&](double dpt, const Vec3& nn) {
    if (dpt < depth) { depth = dpt; normal = nn; }
  };
  consider(h + w.thickness, -w.n);
  consider(w.half_u - a, w.u);
  consider(a + w.half_u, -w.u);
  consider(w.half_v - b, w.v);
  consider(b + w.half_v, -w.v);
  overlap = radius + depth;
  return true;
}

}  // namespace sigran
