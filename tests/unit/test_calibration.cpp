// The calibration's search over the deposition friction, on mismatch functions whose root is known:
// a straight line (the secant lands on it at the third iteration), a curve (regula falsi converges inside
// the bracket), and a target out of reach (the search stays within the bracket, towards its edge).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "sigran/shear/calibration.hpp"

namespace {

using sigran::CalibrationIteration;

std::vector<CalibrationIteration> search(const std::function<double(double)>& mismatch, int iterations,
                                         double low, double high) {
  std::vector<CalibrationIteration> it;
  for (int k = 0; k < iterations; ++k) {
    CalibrationIteration x;
    x.deposition_friction = sigran::next_deposition_friction(it, low, high);
    x.mismatch_deg = mismatch(x.deposition_friction);
    it.push_back(x);
  }
  return it;
}

TEST(Calibration, SecantFindsTheRootOfALine) {
  // 6 deg too much dilation and peak at no friction, falling 40 deg per unit of friction: root 0.15.
  const auto it = search([](double mu) { return 6.0 - 40.0 * mu; }, 3, 0.0, 0.3);
  EXPECT_NEAR(it[0].deposition_friction, 0.1, 1e-15);
  EXPECT_NEAR(it[1].deposition_friction, 0.2, 1e-15);
  EXPECT_NEAR(it[2].deposition_friction, 0.15, 1e-12);
  EXPECT_NEAR(it[2].mismatch_deg, 0.0, 1e-10);
}

TEST(Calibration, RegulaFalsiConvergesOnACurve) {
  // m = 5 - 40 sqrt(mu): root 1/64 = 0.015625, near the bracket's low end.
  const auto it = search([](double mu) { return 5.0 - 40.0 * std::sqrt(mu); }, 8, 0.0, 0.2);
  double best = 1e9;
  for (const auto& x : it) {
    EXPECT_GE(x.deposition_friction, 0.0);
    EXPECT_LE(x.deposition_friction, 0.2);
    best = std::min(best, std::abs(x.deposition_friction - 0.015625));
  }
  EXPECT_LT(best, 2e-3);
}

TEST(Calibration, UnreachableTargetStaysInTheBracket) {
  // Always too dense: the search moves towards the high end and never leaves the bracket.
  const auto it = search([](double mu) { return 10.0 - mu; }, 6, 0.0, 0.2);
  for (const auto& x : it) {
    EXPECT_GE(x.deposition_friction, 0.0);
    EXPECT_LE(x.deposition_friction, 0.2);
  }
  EXPECT_GT(it.back().deposition_friction, 0.19);
  EXPECT_THROW(sigran::next_deposition_friction({}, 0.2, 0.2), std::invalid_argument);
}

}  // namespace
