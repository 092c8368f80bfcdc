// The triaxial reduction (lab/triaxial.hpp) on a curve with a known answer: a stress ratio rising to a
// peak and falling to a plateau, a volumetric strain of known slopes, a deviator of known secant.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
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

// Mohr-Coulomb states sigma_1 = sigma_3 tan^2(45 + phi/2) + 2 c tan(45 + phi/2) of phi' = 30 deg and
// c' = 10 kPa: the series' envelope recovers both (to round-off), with zero standard errors (an exact fit).
TEST(TriaxialEnvelope, RecoversAKnownMohrCoulombLine) {
  const double phi = 30.0 * std::numbers::pi / 180.0, c = 10e3;
  const double k = std::tan(std::numbers::pi / 4 + phi / 2);
  std::vector<double> s3 = {50e3, 100e3, 200e3, 400e3}, ratio;
  for (double x : s3) ratio.push_back((x * k * k + 2.0 * c * k) / x);
  const TriaxialEnvelope e = triaxial_envelope(s3, ratio, true);
  EXPECT_NEAR(e.friction_angle_deg, 30.0, 1e-9);
  EXPECT_NEAR(e.cohesion_pa, 10e3, 1e-6);
  EXPECT_NEAR(e.friction_angle_se_deg, 0.0, 1e-9);
  EXPECT_EQ(e.points, 4u);
  // Without a cohesion the same states need a larger angle; with c = 0 they give phi' exactly.
  EXPECT_GT(triaxial_envelope(s3, ratio, false).friction_angle_deg, 30.0);
  std::vector<double> cohesionless;
  for (std::size_t i = 0; i < s3.size(); ++i) cohesionless.push_back(k * k);
  EXPECT_NEAR(triaxial_envelope(s3, cohesionless, false).friction_angle_deg, 30.0, 1e-9);
}

TEST(TriaxialEnvelope, ScatterGivesAStandardErrorAndTooFewPointsNone) {
  const std::vector<double> s3 = {50e3, 100e3, 200e3};
  const std::vector<double> ratio = {3.1, 2.9, 3.0};  // about 29 deg, not on one line
  const TriaxialEnvelope e = triaxial_envelope(s3, ratio, true);
  EXPECT_GT(e.friction_angle_se_deg, 0.0);
  EXPECT_GT(e.cohesion_se_pa, 0.0);
  EXPECT_TRUE(std::isnan(triaxial_envelope({100e3}, {3.0}, true).friction_angle_deg));
  // A slope of t on s at or above 1 is no friction angle (sin phi' >= 1): (s, t) = (200, 0) and (250, 150)
  // kPa.
  EXPECT_TRUE(std::isnan(triaxial_envelope({200e3, 100e3}, {1.0, 4.0}, true).friction_angle_deg));
}

TEST(Triaxial, CsvReadsBackWhatItWrote) {
  std::vector<TriaxialRow> rows(3);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    rows[k].axial_strain = 0.001 * static_cast<double>(k);
    rows[k].volumetric_strain = -0.0003 * static_cast<double>(k);
    rows[k].sigma_1 = 1e5 + 1234.5 * static_cast<double>(k);
    rows[k].sigma_3 = 1e5;
    rows[k].deviator = rows[k].sigma_1 - rows[k].sigma_3;
    rows[k].height = 0.03, rows[k].length = 0.025, rows[k].width = 0.0251,
    rows[k].time = 1e-3 * static_cast<double>(k);
  }
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "sigran_triaxial_roundtrip.csv";
  { std::ofstream(file) << triaxial_csv(rows); }
  const std::vector<TriaxialRow> back = read_triaxial_csv(file);
  std::filesystem::remove(file);
  ASSERT_EQ(back.size(), rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_DOUBLE_EQ(back[k].sigma_1, rows[k].sigma_1);
    EXPECT_DOUBLE_EQ(back[k].volumetric_strain, rows[k].volumetric_strain);
    EXPECT_DOUBLE_EQ(back[k].width, rows[k].width);
  }
}

TEST(Triaxial, CsvReaderRefusesWhatItDidNotWrite) {
  const std::filesystem::path file = std::filesystem::temp_directory_path() / "sigran_triaxial_bad.csv";
  { std::ofstream(file) << triaxial_csv({TriaxialRow{}}) << "0,0,1.5x,0,0,0,0,0,0,0\n"; }
  EXPECT_THROW(read_triaxial_csv(file), std::runtime_error);  // trailing garbage after a number
  { std::ofstream(file) << triaxial_csv({TriaxialRow{}}) << "0,0,0\n"; }
  EXPECT_THROW(read_triaxial_csv(file), std::runtime_error);  // a short row
  { std::ofstream(file) << "time_s,x\n"; }
  EXPECT_THROW(read_triaxial_csv(file), std::runtime_error);  // another file's header
  std::filesystem::remove(file);
}
