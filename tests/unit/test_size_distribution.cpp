// Size distributions: a by-mass percentile table sampled by number gives back, weighted by mass, the
// table's passing fractions; a by-number table gives them back by count.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "sigran/core/size_distribution.hpp"

using namespace sigran;

TEST(SizeDistribution, SeedTableRecoveredByMass) {
  const SizeDistribution psd = SizeDistribution::seed_glass_beads();
  std::mt19937_64 rng(7);
  std::vector<double> d(400000);
  for (double& x : d) x = psd.sample_diameter(rng);
  for (double x : d) {
    ASSERT_GE(x, 500e-6);
    ASSERT_LE(x, 2000e-6);
  }
  // Statistical error of a mass fraction from N draws: mass weights d^3 vary by 64x, so the effective
  // sample is about N / 10; sigma ~ sqrt(0.25 / 4e4) = 0.0025. Tolerance 0.01 = 4 sigma.
  for (std::size_t k = 0; k < psd.diameters().size(); ++k)
    EXPECT_NEAR(passing_fraction(d, psd.diameters()[k], SizeDistribution::Basis::Mass), psd.passing()[k], 0.01)
        << "at " << psd.diameters()[k] * 1e6 << " um";
  EXPECT_NEAR(psd.percentile(0.5), 1010e-6, 1e-12);
  EXPECT_NEAR(psd.percentile(0.3), 853e-6 + 0.2 * (1010e-6 - 853e-6), 1e-12);
}

TEST(SizeDistribution, ByNumberTableRecoveredByCount) {
  const SizeDistribution psd({1e-3, 2e-3, 4e-3}, {0.0, 0.3, 1.0}, SizeDistribution::Basis::Number);
  std::mt19937_64 rng(3);
  std::vector<double> d(100000);
  for (double& x : d) x = psd.sample_diameter(rng);
  // Binomial sigma sqrt(0.21 / 1e5) = 0.0015; tolerance 0.006 = 4 sigma.
  EXPECT_NEAR(passing_fraction(d, 2e-3, SizeDistribution::Basis::Number), 0.3, 0.006);
  EXPECT_NEAR(passing_fraction(d, 1.5e-3, SizeDistribution::Basis::Number), 0.15, 0.006);
}

TEST(SizeDistribution, BadTablesRefused) {
  using B = SizeDistribution::Basis;
  EXPECT_THROW(SizeDistribution({1e-3}, {0.0}, B::Mass), std::invalid_argument);
  EXPECT_THROW(SizeDistribution({1e-3, 1e-3}, {0.0, 1.0}, B::Mass), std::invalid_argument);
  EXPECT_THROW(SizeDistribution({1e-3, 2e-3, 3e-3}, {0.0, 0.6, 0.5}, B::Mass), std::invalid_argument);
  EXPECT_THROW(SizeDistribution({1e-3, 2e-3}, {0.1, 1.0}, B::Mass), std::invalid_argument);
  EXPECT_THROW(SizeDistribution({-1e-3, 2e-3}, {0.0, 1.0}, B::Mass), std::invalid_argument);
}
