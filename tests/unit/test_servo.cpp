// The seed's eq. 7 platen servo (PaperServo): the literal per-step law, its update interval (the mean
// stress of N steps, the advance spread over the next N), its speed cap, and its checkpoint round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "sigran/geometry/wall.hpp"
#include "sigran/io/binary_io.hpp"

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
  BinaryWriter w;
  servo.save(w);
  const std::string bytes = w.take();
  BinaryReader in(bytes, "servo state");
  const std::shared_ptr<WallController> copy = load_controller(in);
  EXPECT_TRUE(in.at_end());
  for (int k = 10; k < 40; ++k) {
    const Wall wall = platen_under(load_at(k));
    EXPECT_EQ(copy->velocity(wall, 0.0, kDt).z, servo.velocity(wall, 0.0, kDt).z) << "step " << k;
  }
}
