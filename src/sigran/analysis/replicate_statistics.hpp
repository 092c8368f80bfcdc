// Statistics over replicate direct shear series (the same configuration, samples from different seeds):
// mean and standard deviation of every Table 3 number per normal stress, the failure envelope fitted
// over all replicates with its standard errors, and the summary as Markdown, CSV and JSON.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "sigran/analysis/direct_shear_analysis.hpp"

namespace sigran {

// Sample mean and standard deviation (divisor n - 1; 0 for a single value). Needs >= 1 finite value
// (std::invalid_argument otherwise).
struct Spread {
  double mean = 0.0;
  double sd = 0.0;
  std::size_t n = 0;
};
Spread spread_of(const std::vector<double>& values);

// One normal stress over the replicates.
struct ReplicateRow {
  double normal_stress_pa = 0.0;
  std::vector<ShearResult> replicates;  // in replicate order
  Spread ratio, phi_max_deg, psi_max_deg, phi_cv_deg, phi_cv_taylor_deg, cv_volume_rate;
  std::size_t at_constant_volume = 0;  // replicates whose critical-state window is at constant volume
};

// A least-squares envelope with the standard errors of its parameters (ordinary least squares with the
// residual variance SS_res / (n - p), p = 2 with a cohesion, 1 through the origin; the angle's error by
// the derivative of atan). The errors are 0 when n = p (an exact fit says nothing of the scatter).
struct EnvelopeWithErrors {
  Envelope envelope;
  double friction_angle_se_deg = 0.0;
  double cohesion_se_pa = 0.0;  // 0 through the origin
  std::size_t points = 0;
};
EnvelopeWithErrors fit_envelope_with_errors(const std::vector<double>& sigma_n_pa,
                                            const std::vector<double>& tau_pa, bool with_cohesion);

struct ReplicateSummary {
  std::vector<ReplicateRow> rows;  // in the order of the first replicate's tests
  std::size_t replicates = 0;
  // Over every replicate's tau_max = peak ratio x sigma_n: with a cohesion (when there are two or more
  // different normal stresses) and through the origin; and the spread of the replicates' own envelopes.
  bool has_cohesion_fit = false;
  EnvelopeWithErrors with_cohesion, through_origin;
  Spread replicate_friction_angle_deg;  // each replicate's own fit with a cohesion (or through the origin)
  // Each replicate's prepared sample (its interior solid fraction, sample.json), in replicate order; set
  // by whoever reads the run directories (summarise_replicates sees only the tests). Empty: unknown.
  std::vector<double> sample_solid_fractions;
};

// series[k]: replicate k's test results. Every replicate must hold the same normal stresses (within
// 1e-9 relative) and at least one test; std::invalid_argument otherwise, naming the replicate.
ReplicateSummary summarise_replicates(const std::vector<std::vector<ShearResult>>& series);

// Table 3 over the replicates (mean +- sd, n), the paper's DEM and experiment beside it with the
// distance of our mean from them in units of our sd, every replicate's row, and the envelopes.
std::string replicate_table_markdown(const ReplicateSummary& summary);
// `normal_stress_kpa,replicate,ratio,phi_max_deg,psi_max_deg,phi_cv_deg,phi_cv_taylor_deg,cv_volume_rate,
// cv_constant_volume`: one row per replicate and test, then the rows `mean` and `sd` of each stress.
std::string replicate_table_csv(const ReplicateSummary& summary);
// The statistics, the envelopes with their errors and the paper's values, as JSON.
std::string replicate_table_json(const ReplicateSummary& summary);

}  // namespace sigran
