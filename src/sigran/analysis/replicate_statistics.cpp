// Replicate statistics of direct shear series (see replicate_statistics.hpp): spreads, envelopes with
// standard errors, and the Table 3 summary over replicates.
#include "sigran/analysis/replicate_statistics.hpp"

#include <fmt/format.h>

#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace sigran {

namespace {

constexpr double kRadToDeg = 57.29577951308232;

// "0.642 ± 0.012" (n = 1: the value alone).
std::string pm(const Spread& s, int decimals) {
  if (s.n < 2) return fmt::format("{:.{}f}", s.mean, decimals);
  return fmt::format("{:.{}f} ± {:.{}f}", s.mean, decimals, s.sd, decimals);
}

// (ours - paper) in units of our sd; "–" where the sd is 0 (one replicate, or none spread).
std::string in_sd(const Spread& s, double paper) {
  if (s.n < 2 || !(s.sd > 0.0)) return "–";
  return fmt::format("{:+.1f}", (s.mean - paper) / s.sd);
}

std::string json_spread(const Spread& s) {
  return fmt::format("{{\"mean\": {:.10g}, \"sd\": {:.10g}, \"n\": {}}}", s.mean, s.sd, s.n);
}

std::string json_envelope(const EnvelopeWithErrors& e) {
  return fmt::format(
      "{{\"friction_angle_deg\": {:.10g}, \"friction_angle_se_deg\": {:.10g}, \"cohesion_kpa\": {:.10g}, "
      "\"cohesion_se_kpa\": {:.10g}, \"r_squared\": {:.10g}, \"points\": {}}}",
      e.envelope.friction_angle_deg, e.friction_angle_se_deg, e.envelope.cohesion_pa / 1e3,
      e.cohesion_se_pa / 1e3, e.envelope.r_squared, e.points);
}

std::string envelope_line(const EnvelopeWithErrors& e, bool cohesion) {
  if (cohesion)
    return fmt::format("φ' = {:.2f} ± {:.2f} deg, c = {:.2f} ± {:.2f} kPa, R² = {:.4f} ({} points)",
                       e.envelope.friction_angle_deg, e.friction_angle_se_deg, e.envelope.cohesion_pa / 1e3,
                       e.cohesion_se_pa / 1e3, e.envelope.r_squared, e.points);
  return fmt::format("φ' = {:.2f} ± {:.2f} deg, R² = {:.4f} ({} points)", e.envelope.friction_angle_deg,
                     e.friction_angle_se_deg, e.envelope.r_squared, e.points);
}

}  // namespace

Spread spread_of(const std::vector<double>& values) {
  if (values.empty()) throw std::invalid_argument("spread_of: no values");
  Spread s;
  s.n = values.size();
  for (double v : values) {
    if (!std::isfinite(v)) throw std::invalid_argument("spread_of: a value is not finite");
    s.mean += v;
  }
  s.mean /= static_cast<double>(s.n);
  if (s.n > 1) {
    double ss = 0.0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.sd = std::sqrt(ss / static_cast<double>(s.n - 1));
  }
  return s;
}

EnvelopeWithErrors fit_envelope_with_errors(const std::vector<double>& sigma, const std::vector<double>& tau,
                                            bool with_cohesion) {
  EnvelopeWithErrors out;
  out.envelope = fit_envelope(sigma, tau, with_cohesion);  // validates the points
  out.points = sigma.size();
  const double slope = std::tan(out.envelope.friction_angle_deg / kRadToDeg);
  const double c = out.envelope.cohesion_pa;
  const std::size_t n = sigma.size(), p = with_cohesion ? 2 : 1;
  if (n <= p) return out;
  double ss_res = 0.0, mean_sigma = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = tau[i] - c - slope * sigma[i];
    ss_res += r * r;
    mean_sigma += sigma[i];
  }
  mean_sigma /= static_cast<double>(n);
  const double variance = ss_res / static_cast<double>(n - p);
  double sxx = 0.0;
  for (double s : sigma) sxx += with_cohesion ? (s - mean_sigma) * (s - mean_sigma) : s * s;
  const double slope_se = std::sqrt(variance / sxx);
  out.friction_angle_se_deg = kRadToDeg * slope_se / (1.0 + slope * slope);
  if (with_cohesion)
    out.cohesion_se_pa = std::sqrt(variance * (1.0 / static_cast<double>(n) + mean_sigma * mean_sigma / sxx));
  return out;
}

ReplicateSummary summarise_replicates(const std::vector<std::vector<ShearResult>>& series) {
  if (series.empty()) throw std::invalid_argument("summarise_replicates: no replicates");
  ReplicateSummary out;
  out.replicates = series.size();
  const std::vector<ShearResult>& first = series.front();
  if (first.empty()) throw std::invalid_argument("summarise_replicates: replicate 1 has no test");
  for (std::size_t k = 1; k < series.size(); ++k) {
    bool same = series[k].size() == first.size();
    for (std::size_t j = 0; same && j < first.size(); ++j)
      same = std::abs(series[k][j].normal_stress_pa - first[j].normal_stress_pa) <=
             1e-9 * std::abs(first[j].normal_stress_pa);
    if (!same)
      throw std::invalid_argument(fmt::format(
          "summarise_replicates: replicate {} has other normal stresses than replicate 1 ({} tests, {})",
          k + 1, series[k].size(), first.size()));
  }
  std::vector<double> all_sigma, all_tau, angles;
  for (std::size_t j = 0; j < first.size(); ++j) {
    ReplicateRow row;
    row.normal_stress_pa = first[j].normal_stress_pa;
    std::vector<double> ratio, phi_max, psi, phi_cv, taylor, rate;
    for (const auto& rep : series) {
      const ShearResult& r = rep[j];
      row.replicates.push_back(r);
      ratio.push_back(r.peak_stress_ratio);
      phi_max.push_back(r.phi_max_deg);
      psi.push_back(r.psi_max_deg);
      phi_cv.push_back(r.phi_cv_deg);
      taylor.push_back(phi_cv_taylor_deg(r));
      rate.push_back(r.cv_volume_rate);
      if (at_constant_volume(r)) ++row.at_constant_volume;
      all_sigma.push_back(r.normal_stress_pa);
      all_tau.push_back(r.peak_stress_ratio * r.normal_stress_pa);
    }
    row.ratio = spread_of(ratio);
    row.phi_max_deg = spread_of(phi_max);
    row.psi_max_deg = spread_of(psi);
    row.phi_cv_deg = spread_of(phi_cv);
    row.phi_cv_taylor_deg = spread_of(taylor);
    row.cv_volume_rate = spread_of(rate);
    out.rows.push_back(std::move(row));
  }
  bool distinct = false;
  for (const ShearResult& r : first)
    distinct = distinct || r.normal_stress_pa != first.front().normal_stress_pa;
  out.has_cohesion_fit = distinct;
  if (distinct) out.with_cohesion = fit_envelope_with_errors(all_sigma, all_tau, true);
  out.through_origin = fit_envelope_with_errors(all_sigma, all_tau, false);
  for (const auto& rep : series) {
    std::vector<double> s, t;
    for (const ShearResult& r : rep) {
      s.push_back(r.normal_stress_pa);
      t.push_back(r.peak_stress_ratio * r.normal_stress_pa);
    }
    angles.push_back(fit_envelope(s, t, distinct).friction_angle_deg);
  }
  out.replicate_friction_angle_deg = spread_of(angles);
  return out;
}

std::string replicate_table_markdown(const ReplicateSummary& s) {
  std::ostringstream md;
  md << fmt::format(
      "Mean ± standard deviation over {} replicate{} (samples from different seeds, each prepared, "
      "consolidated and sheared on its own).\n\n",
      s.replicates, s.replicates == 1 ? "" : "s");
  md << "| σ_n | n | τ_max/σ_n | φ'_max (deg) | ψ_max (deg) | φ'_cv (deg) | at constant volume | φ'_cv "
        "Taylor "
        "(deg) | dz/dx in the cv window |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const ReplicateRow& r : s.rows)
    md << fmt::format("| {:g} kPa | {} | {} | {} | {} | {} | {} of {} | {} | {:+.3f} ± {:.3f} |\n",
                      r.normal_stress_pa / 1e3, r.ratio.n, pm(r.ratio, 3), pm(r.phi_max_deg, 2),
                      pm(r.psi_max_deg, 2), pm(r.phi_cv_deg, 2), r.at_constant_volume, r.replicates.size(),
                      pm(r.phi_cv_taylor_deg, 2), r.cv_volume_rate.mean, r.cv_volume_rate.sd);
  if (!s.sample_solid_fractions.empty()) {
    md << "\nThe samples' interior solid fraction: " << pm(spread_of(s.sample_solid_fractions), 4) << " (";
    for (std::size_t k = 0; k < s.sample_solid_fractions.size(); ++k)
      md << (k == 0 ? "" : ", ") << fmt::format("{:.4f}", s.sample_solid_fractions[k]);
    md << ").\n";
  }
  md << "\nThe paper's values and how far our mean is from them, in units of our standard deviation "
        "((ours - paper) / sd; '–' where there is no spread):\n\n"
        "| σ_n | source | τ_max/σ_n | φ'_max (deg) | ψ_max (deg) | φ'_cv (deg) "
        "|\n|---|---|---|---|---|---|\n";
  for (const ReplicateRow& r : s.rows) {
    for (const auto& [name, table] :
         {std::pair{"paper DEM", &paper_table3_dem()}, std::pair{"experiment", &paper_table3_experiment()}}) {
      const std::optional<PaperRow> p = paper_row_at(*table, r.normal_stress_pa);
      if (!p) continue;
      md << fmt::format(
          "| {:g} kPa | {} | {:.2f} ({} sd) | {:.2f} ({} sd) | {:.2f} ({} sd) | {:.2f} ({} sd) |\n",
          r.normal_stress_pa / 1e3, name, p->ratio, in_sd(r.ratio, p->ratio), p->phi_max,
          in_sd(r.phi_max_deg, p->phi_max), p->psi_max, in_sd(r.psi_max_deg, p->psi_max), p->phi_cv,
          in_sd(r.phi_cv_deg, p->phi_cv));
    }
  }
  md << "\nEvery replicate:\n\n| σ_n | replicate | τ_max/σ_n | φ'_max (deg) | ψ_max (deg) | φ'_cv (deg) | "
        "dz/dx in "
        "the cv window | φ'_cv Taylor (deg) |\n|---|---|---|---|---|---|---|---|\n";
  for (const ReplicateRow& r : s.rows)
    for (std::size_t k = 0; k < r.replicates.size(); ++k) {
      const ShearResult& x = r.replicates[k];
      md << fmt::format("| {:g} kPa | {} | {:.3f} | {:.2f} | {:.2f} | {:.2f} | {:+.3f} | {:.2f} |\n",
                        r.normal_stress_pa / 1e3, k + 1, x.peak_stress_ratio, x.phi_max_deg, x.psi_max_deg,
                        x.phi_cv_deg, x.cv_volume_rate, phi_cv_taylor_deg(x));
    }
  md << "\nPeak failure envelope over all replicates (least squares, ± one standard error as if every test "
        "were independent; the tests of one replicate share its preparation, so the spread of the "
        "replicates' "
        "own envelopes below is the safer measure):\n\n";
  if (s.has_cohesion_fit) md << "- with a cohesion: " << envelope_line(s.with_cohesion, true) << '\n';
  md << "- through the origin: " << envelope_line(s.through_origin, false) << '\n';
  const Spread& own = s.replicate_friction_angle_deg;
  md << fmt::format(
      "- each replicate's own envelope{}: φ' = {} deg (± sd; standard error of the mean {:.2f} deg)\n",
      s.has_cohesion_fit ? " (with a cohesion)" : "", pm(own, 2),
      own.sd / std::sqrt(static_cast<double>(own.n)));
  const SeriesEnvelopes dem = paper_envelopes(paper_table3_dem());
  if (dem.with_cohesion && s.has_cohesion_fit)
    md << fmt::format("- the paper's DEM (its Table 3): φ' = {:.2f} deg, c = {:.2f} kPa\n",
                      dem.with_cohesion->friction_angle_deg, dem.with_cohesion->cohesion_pa / 1e3);
  return md.str();
}

std::string replicate_table_csv(const ReplicateSummary& s) {
  std::ostringstream os;
  os << "normal_stress_kpa,replicate,ratio,phi_max_deg,psi_max_deg,phi_cv_deg,phi_cv_taylor_deg,cv_volume_"
        "rate,"
        "cv_constant_volume\n";
  for (const ReplicateRow& r : s.rows) {
    const double kpa = r.normal_stress_pa / 1e3;
    for (std::size_t k = 0; k < r.replicates.size(); ++k) {
      const ShearResult& x = r.replicates[k];
      os << fmt::format("{:g},{},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{}\n", kpa, k + 1,
                        x.peak_stress_ratio, x.phi_max_deg, x.psi_max_deg, x.phi_cv_deg, phi_cv_taylor_deg(x),
                        x.cv_volume_rate, at_constant_volume(x) ? 1 : 0);
    }
    for (const bool mean : {true, false}) {
      auto v = [mean](const Spread& sp) { return mean ? sp.mean : sp.sd; };
      os << fmt::format("{:g},{},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{}\n", kpa,
                        mean ? "mean" : "sd", v(r.ratio), v(r.phi_max_deg), v(r.psi_max_deg), v(r.phi_cv_deg),
                        v(r.phi_cv_taylor_deg), v(r.cv_volume_rate),
                        mean ? std::to_string(r.at_constant_volume) : std::string());
    }
  }
  return os.str();
}

std::string replicate_table_json(const ReplicateSummary& s) {
  std::ostringstream js;
  js << "{\n  \"replicates\": " << s.replicates << ",\n";
  if (!s.sample_solid_fractions.empty()) {
    js << "  \"sample_solid_fraction\": " << json_spread(spread_of(s.sample_solid_fractions)) << ",\n";
  }
  js << "  \"tests\": [";
  for (std::size_t j = 0; j < s.rows.size(); ++j) {
    const ReplicateRow& r = s.rows[j];
    js << (j ? "," : "")
       << "\n    {\"normal_stress_kpa\": " << fmt::format("{:.10g}", r.normal_stress_pa / 1e3)
       << ", \"ratio\": " << json_spread(r.ratio) << ", \"phi_max_deg\": " << json_spread(r.phi_max_deg)
       << ", \"psi_max_deg\": " << json_spread(r.psi_max_deg)
       << ", \"phi_cv_deg\": " << json_spread(r.phi_cv_deg)
       << ", \"phi_cv_taylor_deg\": " << json_spread(r.phi_cv_taylor_deg)
       << ", \"cv_volume_rate\": " << json_spread(r.cv_volume_rate)
       << ", \"at_constant_volume\": " << r.at_constant_volume << "}";
  }
  js << "\n  ],\n  \"envelopes\": {";
  if (s.has_cohesion_fit) js << "\"with_cohesion\": " << json_envelope(s.with_cohesion) << ", ";
  js << "\"through_origin\": " << json_envelope(s.through_origin)
     << ", \"replicate_friction_angle_deg\": " << json_spread(s.replicate_friction_angle_deg) << "}\n}\n";
  return js.str();
}

}  // namespace sigran
