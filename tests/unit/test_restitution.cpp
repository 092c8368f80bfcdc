// Damping-ratio <-> restitution mappings of contact/restitution.hpp.
#include <gtest/gtest.h>

#include <cmath>

#include "sigran/contact/restitution.hpp"

using namespace sigran;

TEST(Restitution, UndampedIsElastic) { EXPECT_DOUBLE_EQ(restitution_from_damping_ratio(0.0), 1.0); }

TEST(Restitution, SeedDampingGivesAboutPointOneSix) {
  // physics.md: beta = 1 rebounds with a restitution of about 0.16.
  const double e = restitution_from_damping_ratio(1.0);
  EXPECT_NEAR(e, 0.16, 0.01);
}

TEST(Restitution, InverseRoundTrips) {
  for (double e : {0.1, 0.3, 0.5, 0.7, 0.9, 0.99}) {
    const double beta = damping_ratio_from_restitution(e);
    EXPECT_NEAR(restitution_from_damping_ratio(beta), e, 1e-8) << "e = " << e;
  }
}

TEST(Restitution, LiggghtsMappingMatchesItsFormula) {
  const double e = 0.5, l = std::log(e);
  const double beta_l = -l / std::sqrt(l * l + M_PI * M_PI);
  const DampingRatios r = liggghts_damping_ratios(e);
  EXPECT_NEAR(r.normal, std::sqrt(1.25) * beta_l, 1e-15);
  EXPECT_NEAR(r.tangential, std::sqrt(5.0 / 6.0) * beta_l, 1e-15);
}
