// Damping-ratio <-> restitution mappings of contact/restitution.hpp and of the linear model.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sigran/contact/linear_spring_dashpot.hpp"
#include "sigran/contact/restitution.hpp"

using namespace sigran;

TEST(Restitution, UndampedIsElastic) { EXPECT_DOUBLE_EQ(restitution_from_damping_ratio(0.0), 1.0); }

TEST(Restitution, SeedDampingGivesAboutPointOneSix) {
  // docs/physics.md: beta = 1 rebounds with a restitution of about 0.16.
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

// The linear model's no-tension restitution (linear_spring_dashpot.hpp) against a direct integration of
// x'' = -x - 2 beta x' (omega = 1), ended where the force -x'' first returns to zero.
TEST(LinearRestitution, ClosedFormMatchesTheIntegratedOscillatorAndInverts) {
  for (double beta : {0.0, 0.05, 0.3, 0.6, 0.7071, 0.9}) {
    const double h = 1e-5;
    double x = 0.0, v = 1.0;
    auto acc = [beta](double xx, double vv) { return -xx - 2.0 * beta * vv; };
    while (true) {
      const double k1x = v, k1v = acc(x, v);
      const double k2x = v + 0.5 * h * k1v, k2v = acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
      const double k3x = v + 0.5 * h * k2v, k3v = acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
      const double k4x = v + h * k3v, k4v = acc(x + h * k3x, v + h * k3v);
      const double xn = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
      const double vn = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
      if (-acc(xn, vn) < 0.0 && vn < 0.0) {  // the force has turned attractive: the contact ended
        v = vn;
        break;
      }
      x = xn;
      v = vn;
    }
    // -v within a step of h after the crossing: |dv| <= h |x''| there, 2e-5.
    EXPECT_NEAR(linear::restitution_from_damping_ratio(beta), -v, 3e-5) << "beta " << beta;
    if (beta > 0.0) {
      EXPECT_NEAR(linear::damping_ratio_from_restitution(linear::restitution_from_damping_ratio(beta)), beta,
                  1e-12);
    }
  }
  EXPECT_DOUBLE_EQ(linear::restitution_from_damping_ratio(0.0), 1.0);
  EXPECT_NEAR(linear::restitution_from_damping_ratio(1.0 / std::sqrt(2.0)), std::exp(-std::numbers::pi / 2.0),
              1e-14);
  EXPECT_THROW(linear::damping_ratio_from_restitution(0.1), std::invalid_argument);
}
