// The oedometer's reduction (lab/oedometer.hpp) on a load path with a known answer: void ratios on a
// straight line in log stress give back its slopes as the compression and swelling indices, and heights
// of known strain give back the constrained moduli.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sigran/lab/oedometer.hpp"

using namespace sigran;

namespace {

OedometerRow row(double stress, double void_ratio, double height) {
  OedometerRow r;
  r.target_stress = r.stress = stress;
  r.void_ratio = void_ratio;
  r.height = height;
  return r;
}

}  // namespace

TEST(Oedometer, IndicesAndModuliOfAKnownPath) {
  // Loading on e = 0.7 - 0.05 log10(s / 25 kPa), unloading on e = e_400 + 0.01 log10(400 kPa / s).
  const double cc = 0.05, cs = 0.01, e400 = 0.7 - cc * std::log10(16.0);
  std::vector<OedometerRow> rows;
  const double h0 = 0.02;
  // Strains chosen directly: 0, 1e-3, 3e-3, 6e-3 loading, 5e-3 unloading (heights h0 (1 - strain)).
  const double stresses[] = {25e3, 50e3, 100e3, 400e3, 100e3};
  const double strains[] = {0.0, 1e-3, 3e-3, 6e-3, 5e-3};
  for (int k = 0; k < 5; ++k) {
    const double s = stresses[k];
    const double e = k <= 3 ? 0.7 - cc * std::log10(s / 25e3) : e400 + cs * std::log10(400e3 / s);
    rows.push_back(row(s, e, h0 * (1.0 - strains[k])));
  }
  const OedometerResult r = analyse_oedometer(rows);
  EXPECT_NEAR(r.compression_index, cc, 1e-12);
  EXPECT_NEAR(r.swelling_index, cs, 1e-12);
  ASSERT_EQ(r.constrained_modulus.size(), 4u);
  EXPECT_NEAR(r.constrained_modulus[0], 25e3 / 1e-3, 1e-6 * 25e6);
  EXPECT_NEAR(r.constrained_modulus[1], 50e3 / 2e-3, 1e-6 * 25e6);
  EXPECT_NEAR(r.constrained_modulus[2], 300e3 / 3e-3, 1e-6 * 1e8);
  EXPECT_NEAR(r.constrained_modulus[3], -300e3 / -1e-3, 1e-6 * 3e8);  // unloading: both signs turn
  EXPECT_NEAR(r.rows[3].strain, 6e-3, 1e-15);
}

TEST(Oedometer, ABranchOfOneStepHasNoIndex) {
  const OedometerResult r = analyse_oedometer({row(50e3, 0.6, 0.02), row(100e3, 0.59, 0.0199)});
  EXPECT_NEAR(r.compression_index, 0.01 / std::log10(2.0), 1e-12);
  EXPECT_TRUE(std::isnan(r.swelling_index));  // no unloading
}
