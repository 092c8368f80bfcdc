// The seed's eq. 7 platen servo (PaperServo): the literal per-step law, its update interval (the mean
// stress of N steps, the advance spread over the next N), its speed cap, and its checkpoint round trip.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "sigran/core/binary_io.hpp"
#include "sigran/geometry/wall.hpp"

using namespace sigran;

namespace {

constexpr double kTarget = 200e3;  // Pa
constexpr double kArea = 2.5e-3;   // m^2
constexpr double kDmin = 5e-4;     // m
constexpr double kDt = 1e-8;       // s

// A platen facing down (n = -z) carrying `stress`: the particles push it up, along -n.
Wall platen_under(double stress) {
  Wall w;
  w.n = {0, 0, -1};
  w.force_from_particles = {0, 0, stress * kArea};
  return w;
}

// Eq. 7 as the paper writes it: advance 1e-3 d_min (S_r - S_t) / S_r per step, along n.
double eq7_speed(double stress, double steps) { return 1e-3 * kDmin * (kTarget - stress) / kTarget / (steps * kDt); }

// The controller as a checkpoint gives it back: written, read, the reader at its end.
std::shared_ptr<WallController> round_trip(const WallController& c) {
  BinaryWriter w;
  c.save(w);
  const std::string bytes = w.take();
  BinaryReader in(bytes, "servo state");
  std::shared_ptr<WallController> copy = load_controller(in);
  EXPECT_TRUE(in.at_end());
  return copy;
}

// A load that changes every step, so that an average and a last value differ.
double load_at(int step) { return kTarget * (0.7 + 0.05 * (step % 7)); }

}  // namespace

TEST(PaperServo, EveryStepIsEquationSevenLiterally) {
  PaperServo servo(kTarget, kArea, kDmin);
  for (int k = 0; k < 20; ++k) {
    const double stress = load_at(k);
    const Vec3 v = servo.velocity(platen_under(stress), 0.0, kDt);
    EXPECT_DOUBLE_EQ(v.z, -eq7_speed(stress, 1.0)) << "step " << k;  // advance into the sample: along n = -z
    EXPECT_EQ(v.x, 0.0);
  }
}

TEST(PaperServo, UpdateIntervalUsesTheMeanStressAndSpreadsTheAdvance) {
  const int n = 5;
  PaperServo servo(kTarget, kArea, kDmin, 0.0, n);
  double held = 0.0;  // m/s along n, from the last update (none yet: at rest)
  double sum = 0.0;
  for (int k = 0; k < 4 * n; ++k) {
    const double stress = load_at(k);
    sum += stress;
    const Vec3 v = servo.velocity(platen_under(stress), 0.0, kDt);
    if ((k + 1) % n == 0) {
      held = eq7_speed(sum / n, n);  // the interval's advance, spread over the next n steps
      sum = 0.0;
    }
    EXPECT_NEAR(-v.z, held, 1e-12 * std::abs(eq7_speed(0.0, n))) << "step " << k;
  }
  // Over an interval the platen moves exactly eq. 7's advance for the interval's mean stress.
  EXPECT_NE(held, 0.0);
}

TEST(PaperServo, SpeedIsCappedBothWays) {
  const double cap = 0.5;  // m/s; unloaded, eq. 7 asks for 1e-3 d_min / dt = 50 m/s
  PaperServo servo(kTarget, kArea, kDmin, cap);
  EXPECT_DOUBLE_EQ(servo.velocity(platen_under(0.0), 0.0, kDt).z, -cap);
  EXPECT_DOUBLE_EQ(servo.velocity(platen_under(3.0 * kTarget), 0.0, kDt).z, cap);
  const double gentle = 0.999 * kTarget;  // 0.05 m/s asked: under the cap, unchanged
  EXPECT_DOUBLE_EQ(servo.velocity(platen_under(gentle), 0.0, kDt).z, -eq7_speed(gentle, 1.0));
}

TEST(PaperServo, CheckpointMidIntervalContinuesIdentically) {
  PaperServo servo(kTarget, kArea, kDmin, 2.0, 7);
  for (int k = 0; k < 10; ++k) servo.velocity(platen_under(load_at(k)), 0.0, kDt);  // 3 steps into an interval
  const std::shared_ptr<WallController> copy = round_trip(servo);
  for (int k = 10; k < 40; ++k) {
    const Wall wall = platen_under(load_at(k));
    EXPECT_EQ(copy->velocity(wall, 0.0, kDt).z, servo.velocity(wall, 0.0, kDt).z) << "step " << k;
  }
}

// The stiffness servo (StiffnessServo) against a model bed: no load until the platen has travelled `gap`,
// then a Hertzian bed F = K_ref (z / z_ref)^(3/2) (the tangent stiffness grows as the load does), with
// the load answering the platen's position at once (a bed lighter than the servo is slow). It approaches
// at its cap, measures the stiffness as it loads, and settles on the target.
namespace {
struct ModelBed {
  double gap, k_ref, z_ref;  // m, N/m, m
  double load(double travel) const {
    const double z = travel - gap;
    return z > 0.0 ? k_ref * z_ref * std::pow(z / z_ref, 1.5) : 0.0;
  }
  double tangent(double travel) const { return 1.5 * k_ref * std::sqrt(std::max(travel - gap, 0.0) / z_ref); }
};
Wall platen_loaded(double force) {
  Wall w;
  w.n = {0, 0, -1};
  w.force_from_particles = {0, 0, force};
  return w;
}
}  // namespace

TEST(StiffnessServo, ApproachesAtItsCapThenSettlesOnTheTarget) {
  const double target = 600.0, cap = 2.0, mass = 0.09, dt = 5e-8;  // N, m/s, kg, s: the paper's box
  const ModelBed bed{1e-3, 3e7, 2e-5};  // 1 mm of free travel; 3e7 N/m at 20 um into the bed
  // The initial estimate 2.2 times too stiff (4.5e7 N/m at the target): the measured stiffness, which may
  // lie between a tenth and 3 times the estimate, must take over.
  StiffnessServo servo(target, cap, mass, 1e8);
  double travel = 0.0, speed = 0.0;
  int steps = 0, reached = -1, steps_at_cap = 0;
  double worst_after = 0.0;
  for (; steps < 60000; ++steps) {
    const double f = bed.load(travel);
    speed = -servo.velocity(platen_loaded(f), 0.0, dt).z;  // along n = -z: positive advances
    if (speed == cap) ++steps_at_cap;
    travel += speed * dt;
    if (reached < 0 && std::fabs(f / target - 1.0) < 0.01) reached = steps;
    if (reached >= 0 && steps > reached + 20000) worst_after = std::max(worst_after, std::fabs(f / target - 1.0));
  }
  const double z_target = bed.gap + bed.z_ref * std::pow(target / (bed.k_ref * bed.z_ref), 2.0 / 3.0);
  std::printf("  within 1 %% after %d steps (%d at the cap); stiffness in use %.3e N/m (tangent at the target "
              "%.3e); worst error over the last 20 000 steps %.1e; travel %.6e m (target %.6e)\n",
              reached, steps_at_cap, servo.stiffness(), bed.tangent(z_target), worst_after, travel, z_target);
  EXPECT_TRUE(servo.measured());
  EXPECT_GE(steps_at_cap, static_cast<int>(0.9 * bed.gap / (cap * dt)));  // the free travel at the cap
  EXPECT_GT(reached, 0);
  EXPECT_LT(reached, 40000);  // the budget is 50 000 steps for the whole consolidation
  EXPECT_LT(worst_after, 1e-3);
  // The tangent near the target, not the 10x estimate: within a factor 2 of the bed's (it is measured
  // over a half response time below the target).
  EXPECT_GT(servo.stiffness(), 0.5 * bed.tangent(z_target));
  EXPECT_LT(servo.stiffness(), 2.0 * bed.tangent(z_target));
}

// A bed five times softer at the target than the elastic estimate (as a poured bed that compacts as it
// is loaded): the stiffness in use follows the bed's tangent below a third of the estimate (the floor
// before 2026-12-23, which held it at 1.7 times the bed's), down to a tenth of it.
TEST(StiffnessServo, MeasuredStiffnessMayFallToATenthOfTheEstimate) {
  const double target = 600.0, cap = 2.0, mass = 0.09, dt = 5e-8;  // N, m/s, kg, s
  const ModelBed bed{1e-4, 3e7, 2e-5};                             // tangent 4.5e7 N/m at the target
  const double estimate = 5.0 * 4.5e7;
  StiffnessServo servo(target, cap, mass, estimate);
  double travel = 0.0;
  int reached = -1;
  for (int step = 0; step < 60000; ++step) {
    const double f = bed.load(travel);
    travel -= servo.velocity(platen_loaded(f), 0.0, dt).z * dt;
    if (reached < 0 && std::fabs(f / target - 1.0) < 0.01) reached = step;
  }
  const double z_target = bed.gap + bed.z_ref;  // F(z_ref) = k_ref z_ref = the target
  std::printf("  within 1 %% after %d steps; stiffness in use %.3e N/m (estimate %.3e, tangent %.3e)\n",
              reached, servo.stiffness(), estimate, bed.tangent(z_target));
  EXPECT_GT(reached, 0);
  EXPECT_LT(servo.stiffness(), estimate / 3.0);
  EXPECT_GE(servo.stiffness(), estimate / 10.0);
  EXPECT_LT(servo.stiffness(), 2.0 * bed.tangent(z_target));
}

// A bed that creeps as it is loaded (its surface recedes at 1 mm/s once it carries load, as a sample
// at low friction compacts under the platen): the proportional part alone follows it with a lag, an
// error of about K tau c that never reaches the target, so an integral that waits for the target never
// acts (integral_from = 1) and the loop hangs below it; from 90 % of the target it acts and holds it.
TEST(StiffnessServo, IntegralFromNinetyPercentHoldsACreepingBed) {
  const double target = 600.0, cap = 2.0, mass = 0.09, dt = 5e-8, creep = 1e-3;  // N, m/s, kg, s, m/s
  const ModelBed bed{1e-4, 3e7, 2e-5};
  auto final_error = [&](double integral_from) {
    StiffnessServo servo(target, cap, mass, 3e7, 3.0, 0.1, integral_from);
    double travel = 0.0, receded = 0.0, worst = 0.0;
    for (int step = 0; step < 80000; ++step) {
      const double f = bed.load(travel - receded);
      if (f > 0.0) receded += creep * dt;
      travel -= servo.velocity(platen_loaded(f), 0.0, dt).z * dt;
      if (step >= 70000) worst = std::max(worst, std::fabs(f / target - 1.0));
    }
    return worst;
  };
  const double waiting = final_error(1.0), early = final_error(0.9);
  std::printf("  worst error over the last 10 000 steps: integral from the target %.2e, from 90 %% %.2e\n",
              waiting, early);
  EXPECT_GT(waiting, 0.01);
  EXPECT_LT(early, 2e-3);
}

TEST(StiffnessServo, CheckpointContinuesIdentically) {
  const ModelBed bed{1e-4, 3e7, 2e-5};
  StiffnessServo servo(600.0, 2.0, 0.09, 3e7, 3.0, 0.1, 0.9);
  double travel = 0.0;
  for (int k = 0; k < 3000; ++k) travel -= servo.velocity(platen_loaded(bed.load(travel)), 0.0, 5e-8).z * 5e-8;
  const std::shared_ptr<WallController> copy = round_trip(servo);
  for (int k = 0; k < 3000; ++k) {
    const Wall wall = platen_loaded(bed.load(travel));
    const double v = servo.velocity(wall, 0.0, 5e-8).z;
    ASSERT_EQ(copy->velocity(wall, 0.0, 5e-8).z, v) << "step " << k;
    travel -= v * 5e-8;
  }
}
