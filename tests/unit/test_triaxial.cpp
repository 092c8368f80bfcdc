// The triaxial reduction (lab/triaxial.hpp) on a curve with a known answer: a stress ratio rising to a
// peak and falling to a plateau, a volumetric strain of known slopes, a deviator of known secant.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "sigran/lab/triaxial.hpp"

using namespace sigran;

TEST(Triaxial, PeakFinalDilatancyAndE50OfAKnownCurve) {
  // sigma_3 = 100 kPa; q rises linearly to 200 kPa at eps_a = 0.02 (ratio 3), falls linearly to 150 kPa at
  // 0.04 and stays there to 0.1 (ratio 2.5); eps_v = +0.5 eps_a up to 0.02, then 0.01 - 0.5 (eps_a - 0.02)
  // ... dilating at -d(eps_v)/d(eps_a) = 0.5.
  std::vector<TriaxialRow> rows;
  for (int k = 0; k <= 100; ++k) {
    const double e = 1e-3 * k;
    TriaxialRow r;
    r.axial_strain = e;
    r.sigma_3 = 100e3;
    const double q = e <= 0.02 ? 1e7 * e : e <= 0.04 ? 200e3 - 2.5e6 * (e - 0.02) : 150e3;
    r.sigma_1 = r.sigma_3 + q;
    r.deviator = q;
    r.volumetric_strain = e <= 0.02 ? 0.5 * e : 0.01 - 0.5 * (e - 0.02);
    rows.push_back(r);
  }
  const TriaxialResult t = analyse_triaxial(rows);
  EXPECT_NEAR(t.peak_ratio, 3.0, 1e-12);
  EXPECT_NEAR(t.peak_axial_strain, 0.02, 1e-12);
  EXPECT_NEAR(t.phi_peak_deg, std::asin(0.5) * 180.0 / std::numbers::pi, 1e-9);  // 30 deg
  EXPECT_NEAR(t.final_ratio, 2.5, 1e-12);  // the last fifth: the plateau
  EXPECT_NEAR(t.phi_final_deg, std::asin(1.5 / 3.5) * 180.0 / std::numbers::pi, 1e-9);
  EXPECT_NEAR(t.max_dilatancy, 0.5, 1e-9);
  EXPECT_NEAR(t.e50, 1e7, 1e-3);  // the linear rise's slope
}

TEST(Triaxial, TooShortACurveHasNoAngles) {
  const TriaxialResult t = analyse_triaxial({TriaxialRow{}});
  EXPECT_TRUE(std::isnan(t.phi_final_deg));
  EXPECT_TRUE(std::isnan(t.e50));
}
