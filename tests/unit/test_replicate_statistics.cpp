// Replicate statistics on inputs whose answers are known by hand: mean and sample standard deviation,
// the least-squares standard errors of an envelope, and the grouping of replicates by normal stress.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "sigran/analysis/replicate_statistics.hpp"

namespace {

using sigran::ShearResult;

constexpr double kDeg = 57.29577951308232;

ShearResult result(double stress_pa, double ratio, double psi_deg, double phi_cv_deg, double cv_rate) {
  ShearResult r;
  r.normal_stress_pa = stress_pa;
  r.peak_stress_ratio = ratio;
  r.phi_max_deg = kDeg * std::atan(ratio);
  r.psi_max_deg = psi_deg;
  r.phi_cv_deg = phi_cv_deg;
  r.cv_stress_ratio = std::tan(phi_cv_deg / kDeg);
  r.cv_volume_rate = cv_rate;
  return r;
}

TEST(ReplicateStatistics, SpreadIsTheSampleMeanAndStandardDeviation) {
  // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, sd sqrt(32 / 7).
  const sigran::Spread s = sigran::spread_of({2, 4, 4, 4, 5, 5, 7, 9});
  EXPECT_EQ(s.n, 8u);
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
  EXPECT_NEAR(s.sd, std::sqrt(32.0 / 7.0), 1e-15);
  EXPECT_EQ(sigran::spread_of({3.5}).sd, 0.0);
  EXPECT_THROW(sigran::spread_of({}), std::invalid_argument);
  EXPECT_THROW(sigran::spread_of({1.0, NAN}), std::invalid_argument);
}

TEST(ReplicateStatistics, EnvelopeErrorsAreTheLeastSquaresStandardErrors) {
  // tau = 10 kPa + 0.5 sigma with residuals +e, -e, -e, +e at sigma = 100, 100, 300, 300 kPa: the slope
  // stays 0.5 and the intercept 10 kPa; SS_res = 4 e^2, s^2 = 4 e^2 / 2, Sxx = 4 (100 kPa)^2, so
  // se(slope) = sqrt(s^2 / Sxx) = e / (141.42 kPa) and se(c) = sqrt(s^2 (1/4 + (200 kPa)^2 / Sxx)).
  const double e = 2e3;
  const std::vector<double> sigma{1e5, 1e5, 3e5, 3e5};
  const std::vector<double> tau{1e4 + 5e4 + e, 1e4 + 5e4 - e, 1e4 + 1.5e5 - e, 1e4 + 1.5e5 + e};
  const auto fit = sigran::fit_envelope_with_errors(sigma, tau, true);
  EXPECT_NEAR(fit.envelope.friction_angle_deg, kDeg * std::atan(0.5), 1e-9);
  EXPECT_NEAR(fit.envelope.cohesion_pa, 1e4, 1e-6);
  const double s2 = 4 * e * e / 2, sxx = 4 * 1e10;
  const double slope_se = std::sqrt(s2 / sxx);
  EXPECT_NEAR(fit.friction_angle_se_deg, kDeg * slope_se / (1 + 0.25), 1e-9);
  EXPECT_NEAR(fit.cohesion_se_pa, std::sqrt(s2 * (0.25 + 4e10 / sxx)), 1e-6);
  EXPECT_EQ(fit.points, 4u);
  // Points exactly on a line: no error; two points with a cohesion: an exact fit, no error either.
  const auto exact = sigran::fit_envelope_with_errors({1e5, 2e5, 4e5}, {6e4, 1.1e5, 2.1e5}, true);
  EXPECT_NEAR(exact.friction_angle_se_deg, 0.0, 1e-9);
  EXPECT_EQ(sigran::fit_envelope_with_errors({1e5, 2e5}, {6e4, 1.2e5}, true).friction_angle_se_deg, 0.0);
}

TEST(ReplicateStatistics, ReplicatesAreGroupedByStress) {
  // Three replicates at 50 and 200 kPa; ratios 0.70/0.72/0.74 and 0.62/0.64/0.66: sd 0.02 each.
  std::vector<std::vector<ShearResult>> series;
  for (int k = 0; k < 3; ++k)
    series.push_back({result(5e4, 0.70 + 0.02 * k, 12 + k, 27 + k, k == 0 ? 0.005 : 0.05),
                      result(2e5, 0.62 + 0.02 * k, 9 + k, 25 + k, 0.0)});
  const sigran::ReplicateSummary s = sigran::summarise_replicates(series);
  ASSERT_EQ(s.rows.size(), 2u);
  EXPECT_EQ(s.replicates, 3u);
  EXPECT_NEAR(s.rows[0].ratio.mean, 0.72, 1e-12);
  EXPECT_NEAR(s.rows[0].ratio.sd, 0.02, 1e-12);
  EXPECT_NEAR(s.rows[1].psi_max_deg.mean, 10.0, 1e-12);
  EXPECT_NEAR(s.rows[1].phi_cv_deg.sd, 1.0, 1e-12);
  EXPECT_EQ(s.rows[0].at_constant_volume, 1u);
  EXPECT_EQ(s.rows[1].at_constant_volume, 3u);
  // The pooled envelope goes through the mean points: slope (0.64 x 200 - 0.72 x 50) / 150 kPa.
  ASSERT_TRUE(s.has_cohesion_fit);
  EXPECT_NEAR(s.with_cohesion.envelope.friction_angle_deg, kDeg * std::atan((128.0 - 36.0) / 150.0), 1e-9);
  EXPECT_EQ(s.with_cohesion.points, 6u);
  EXPECT_GT(s.with_cohesion.friction_angle_se_deg, 0.0);
  EXPECT_EQ(s.replicate_friction_angle_deg.n, 3u);
  // The tables carry the spread and every replicate.
  const std::string md = sigran::replicate_table_markdown(s);
  EXPECT_NE(md.find("0.720 ± 0.020"), std::string::npos) << md;
  EXPECT_NE(md.find("| 200 kPa | 3 | 0.660 |"), std::string::npos) << md;
  const std::string csv = sigran::replicate_table_csv(s);
  EXPECT_NE(csv.find("50,mean,0.72"), std::string::npos) << csv;
  EXPECT_NE(csv.find("200,sd,0.02"), std::string::npos) << csv;
  // No sample fractions known: no line about them.
  EXPECT_EQ(md.find("solid fraction"), std::string::npos) << md;
}

TEST(ReplicateStatistics, SampleSolidFractionsAreReportedWithTheirSpread) {
  std::vector<std::vector<ShearResult>> series;
  for (int k = 0; k < 3; ++k) series.push_back({result(5e4, 0.70 + 0.02 * k, 12 + k, 27 + k, 0.0)});
  sigran::ReplicateSummary s = sigran::summarise_replicates(series);
  s.sample_solid_fractions = {0.655, 0.660, 0.665};  // mean 0.660, sd 0.005
  const std::string md = sigran::replicate_table_markdown(s);
  EXPECT_NE(md.find("solid fraction: 0.6600 ± 0.0050 (0.6550, 0.6600, 0.6650)"), std::string::npos) << md;
  const std::string js = sigran::replicate_table_json(s);
  EXPECT_NE(js.find("\"sample_solid_fraction\": {\"mean\": 0.66, \"sd\": 0.005, \"n\": 3}"),
            std::string::npos)
      << js;
}

TEST(ReplicateStatistics, ReplicatesWithOtherStressesAreRefused) {
  std::vector<std::vector<ShearResult>> series{{result(5e4, 0.7, 12, 27, 0)}, {result(1e5, 0.7, 12, 27, 0)}};
  try {
    sigran::summarise_replicates(series);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("replicate 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(sigran::summarise_replicates({}), std::invalid_argument);
}

}  // namespace
