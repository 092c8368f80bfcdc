// A small direct shear test end to end (periodic slice, coarse and softened grains): the sample is
// prepared in three layers and comes to rest, the servo holds the normal stress (mean error below 1 %,
// instantaneous below 5 % during shear), no particle leaves the split box, and the energy books of the
// shearing stage close.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "sigran/shear/direct_shear.hpp"
#include "support/tiny_shear_box.hpp"

using namespace sigran;

namespace {

DirectShearSpec small_box() {
  DirectShearSpec s;
  s.length = 0.03;
  s.width = 0.01;
  s.periodic_width = true;
  s.lower_height = 0.008;
  s.sample_height = 0.016;
  s.size_scale = 2.0;  // 1-4 mm beads: about 1000 of them
  s.grain.youngs_modulus = 5e8;
  s.grain.shear_modulus = 0.0;
  s.deposition_youngs_modulus = 5e6;
  s.deposition_friction = 0.05;
  s.shear_displacement = 1.5e-3;
  s.record_interval = 5e-5;
  return s;
}

}  // namespace

TEST(DirectShear, SmallSampleHoldsStressAndLosesNoParticle) {
  const DirectShearSpec spec = small_box();
  const auto t0 = std::chrono::steady_clock::now();
  SampleReport sample;
  Simulation sim = prepare_sample(spec, sample);
  const auto t1 = std::chrono::steady_clock::now();
  std::printf("sample: %zu particles, height %.2f mm, phi %.4f, Z %.2f, %llu steps, %.1f s\n", sample.count,
              sample.height * 1e3, sample.solid_fraction, sample.coordination,
              static_cast<unsigned long long>(sample.steps), std::chrono::duration<double>(t1 - t0).count());
  const ShearReport r = run_direct_shear(sim, spec, 100e3);
  const auto t2 = std::chrono::steady_clock::now();
  double peak = 0.0;
  for (const ShearRow& row : r.rows) peak = std::max(peak, row.stress_ratio);
  const ShearRow& last = r.rows.back();
  std::printf("shear: v %.4f m/s, I %.1e, consolidation %.4f s (dev %.2e), rows %zu, peak ratio %.3f, final ratio %.3f, "
              "dz %.3f mm, stress error mean %.2e max %.2e, closure %.2e of %.3e J, %.1f s\n",
              r.velocity, r.inertial_number, r.consolidation.time, r.consolidation.deviation, r.rows.size(), peak,
              last.stress_ratio, last.vertical_displacement * 1e3, r.mean_stress_error, r.max_stress_error,
              last.energy.closure_error(), last.energy.input(), std::chrono::duration<double>(t2 - t1).count());
  std::ofstream("direct_shear_small.csv") << shear_rows_csv(r.rows);  // for inspection, in the build dir
  EXPECT_TRUE(sample.at_rest);
  EXPECT_EQ(r.lost, 0u);
  EXPECT_TRUE(r.consolidation.reached);
  EXPECT_LT(r.mean_stress_error, 0.01);
  EXPECT_LT(r.max_stress_error, 0.05);
  EXPECT_NEAR(last.shear_displacement, spec.shear_displacement, spec.record_interval);
  // The books of the shearing stage: damping dissipates (a negative book is the signature of an unstable
  // explicit damping, see DirectShearSpec::time_step_fraction) and the closure is within 1 % of the work.
  EXPECT_GT(last.energy.books.damping, 0.0);
  EXPECT_LT(std::fabs(last.energy.closure_error()), 0.01 * last.energy.input());
  EXPECT_GT(peak, 0.3);  // a frictional granular sample resists: 0.3-1 for beads at mu = 0.2
  EXPECT_LT(peak, 1.2);
  // The wall groups apart: the platen's shear force is friction on its face, so Coulomb bounds it by
  // wall_friction times the normal force it carries (the platen's own column would break the bound if it
  // held the upper walls' share); the upper half's walls carry the rest, most of it once sheared.
  for (const ShearRow& row : r.rows)
    EXPECT_LE(std::fabs(row.shear_force_platen), spec.wall_friction * row.normal_force * (1.0 + 1e-9));
  EXPECT_GT(std::fabs(last.shear_force_upper_walls), std::fabs(last.shear_force_platen));
}

// A smoke test's consolidation limit (consolidation.max_steps): shearing starts after that many steps,
// at the shearing friction, and the report says the stress did not hold; every averaging window of the
// consolidation is in its history (consolidation.csv).
TEST(DirectShear, ConsolidationCutShortIsReportedAsNotHeld) {
  DirectShearSpec spec = small_box();
  spec.length = 0.016;
  spec.sample_height = 0.010;
  spec.lower_height = 0.005;
  spec.max_consolidation_steps = 4000;  // two windows of 2000 steps: the platen is still on its way
  spec.max_shear_steps = 50;
  SampleReport sample;
  const Simulation sim = prepare_sample(spec, sample);
  const ShearReport r = run_direct_shear(sim, spec, 100e3);
  EXPECT_FALSE(r.consolidation.reached);
  EXPECT_TRUE(r.consolidation.cut_short);
  EXPECT_EQ(r.consolidation.steps, 4000u);
  ASSERT_EQ(r.consolidation_windows.size(), 2u);
  EXPECT_EQ(r.consolidation_windows[1].step - r.consolidation_windows[0].step, 2000u);
  EXPECT_LE(r.consolidation_windows[0].min_stress, r.consolidation_windows[0].mean_stress);
  EXPECT_LE(r.consolidation_windows[0].mean_stress, r.consolidation_windows[0].max_stress);
  EXPECT_GT(r.consolidation_windows[1].time, r.consolidation_windows[0].time);
  EXPECT_TRUE(r.truncated);
  EXPECT_EQ(r.shear_steps, 50u);
  // One header and one row per window.
  const std::string csv = consolidation_csv(r.consolidation_windows, 100e3);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);
  EXPECT_EQ(csv.rfind("step,time_s,mean_stress_Pa,", 0), 0u);
}

// The stop rule (DirectShearSpec::constant_volume_window) ends a real test at the first record where it
// holds, with a frame there, well before the displacement given as the maximum. Loose tolerances so that
// a sample of 500 beads meets them within a millimetre: the rule then holds at the first record whose
// window lies past the peak, so the test ends exactly one window after the peak (within a record).
TEST(DirectShear, StopRuleEndsTheTestAtConstantVolume) {
  DirectShearSpec spec = test::tiny_shear_box(4e-3, 2e-5);
  spec.constant_volume_window = 0.3e-3;
  spec.constant_volume_slope = 10.0;
  spec.constant_volume_ratio_change = 10.0;
  spec.frame_interval = 0.5e-3;
  SampleReport sample;
  const Simulation sim = prepare_sample(spec, sample);
  const ShearReport r = run_direct_shear(sim, spec, 100e3);
  ASSERT_TRUE(r.constant_volume.reached);
  std::size_t peak = 0;
  for (std::size_t k = 1; k < r.rows.size(); ++k)
    if (r.rows[k].stress_ratio > r.rows[peak].stress_ratio) peak = k;
  const double end = r.rows.back().shear_displacement;
  EXPECT_LT(end, 3e-3);
  EXPECT_NEAR(end, r.rows[peak].shear_displacement + spec.constant_volume_window,
              1.01 * spec.record_interval);
  EXPECT_NEAR(r.constant_volume.window_end, end, 1e-12);
  EXPECT_FALSE(r.truncated);
  ASSERT_FALSE(r.frames.empty());
  EXPECT_EQ(r.frames.back().shear_displacement, end);  // the last frame is the end state
}
