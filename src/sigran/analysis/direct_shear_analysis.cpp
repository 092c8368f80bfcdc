// Data reduction of direct shear tests (see direct_shear_analysis.hpp): moving regression, the results
// of one test, Mohr-Coulomb fits, the paper's Table 3 and the series summary writers.
#include "sigran/analysis/direct_shear_analysis.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string_view>

namespace sigran {

namespace {

constexpr std::size_t kMinSamples = 10;

double degrees(double radians) { return radians * 180.0 / std::numbers::pi; }

void require(bool ok, std::string_view what) {
  if (!ok) throw std::invalid_argument(fmt::format("analyse_shear: {}", what));
}

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double a) { return std::isfinite(a); });
}

// Index of the sample nearest to x (the earlier one on a tie) in a strictly increasing x.
std::size_t nearest_sample(const std::vector<double>& x, double target) {
  const auto it = std::lower_bound(x.begin(), x.end(), target);
  if (it == x.begin()) return 0;
  if (it == x.end()) return x.size() - 1;
  const std::size_t hi = static_cast<std::size_t>(it - x.begin());
  return (target - x[hi - 1] <= x[hi] - target) ? hi - 1 : hi;
}

}  // namespace

const CharacteristicState& ShearResult::state(char name) const {
  for (const CharacteristicState& s : states)
    if (s.name == name) return s;
  throw std::invalid_argument(fmt::format("ShearResult::state: no state '{}' (O, A, B, C, D, E)", name));
}

MovingRegression moving_regression(const std::vector<double>& x, const std::vector<double>& y,
                                   double window) {
  const std::size_t n = x.size();
  const auto fail = [](std::string_view what) {
    throw std::invalid_argument(fmt::format("moving_regression: {}", what));
  };
  if (y.size() != n) fail(fmt::format("{} abscissae but {} values", n, y.size()));
  if (n < 2) fail("fewer than 2 samples");
  if (!(window > 0.0)) fail("the window must be positive");
  for (std::size_t i = 1; i < n; ++i)
    if (!(x[i] > x[i - 1])) fail(fmt::format("x does not increase at sample {}", i));
  MovingRegression out;
  out.value.resize(n);
  out.slope.resize(n);
  out.complete.resize(n);
  // A relative allowance so that samples exactly half a window away (uniform recording, window a
  // multiple of the interval) are inside despite round-off in x.
  const double half = 0.5 * window * (1.0 + 1e-9);
  std::size_t lo = 0, hi = 0;  // window [lo, hi], both moving forward only
  for (std::size_t i = 0; i < n; ++i) {
    while (x[i] - x[lo] > half) ++lo;
    while (hi + 1 < n && x[hi + 1] - x[i] <= half) ++hi;  // also brings hi up to i
    const std::size_t first = (lo == i && i > 0) ? i - 1 : lo;
    const std::size_t last = (hi == i && i + 1 < n) ? i + 1 : hi;
    // Centred sums, not raw moments: exact to round-off on a straight line whatever the offset of x.
    double xm = 0.0, ym = 0.0;
    for (std::size_t j = first; j <= last; ++j) {
      xm += x[j];
      ym += y[j];
    }
    const double count = static_cast<double>(last - first + 1);
    xm /= count;
    ym /= count;
    double sxx = 0.0, sxy = 0.0;
    for (std::size_t j = first; j <= last; ++j) {
      sxx += (x[j] - xm) * (x[j] - xm);
      sxy += (x[j] - xm) * (y[j] - ym);
    }
    out.slope[i] = sxy / sxx;
    out.value[i] = ym + out.slope[i] * (x[i] - xm);
    out.complete[i] =
        x[i] - x.front() >= 0.5 * window * (1.0 - 1e-9) && x.back() - x[i] >= 0.5 * window * (1.0 - 1e-9);
  }
  return out;
}

ShearResult analyse_shear(const ShearCurve& c, const AnalysisOptions& o) {
  const std::vector<double>& x = c.shear_displacement_m;
  const std::vector<double>& r = c.stress_ratio;
  const std::vector<double>& z = c.vertical_displacement_m;
  const std::size_t n = x.size();
  require(r.size() == n && z.size() == n,
          fmt::format(
              "curves differ in length (shear displacement {}, stress ratio {}, vertical displacement {})", n,
              r.size(), z.size()));
  require(n >= kMinSamples, fmt::format("{} samples, at least {} needed", n, kMinSamples));
  require(std::isfinite(c.normal_stress_pa) && c.normal_stress_pa > 0.0,
          fmt::format("normal stress {} Pa, must be positive", c.normal_stress_pa));
  require(all_finite(x) && all_finite(r) && all_finite(z), "a sample is not a finite number");
  for (std::size_t i = 1; i < n; ++i)
    require(x[i] > x[i - 1],
            fmt::format("shear displacement does not increase at sample {} ({} m after {} m)", i, x[i],
                        x[i - 1]));
  require(std::isfinite(o.smoothing_window_m) && o.smoothing_window_m > 0.0,
          fmt::format("smoothing window {} m, must be positive", o.smoothing_window_m));
  require(o.cv_window_m >= 0.0,
          fmt::format("cv_window_m {}, must be 0 (cv_fraction) or positive", o.cv_window_m));
  require(o.cv_fraction > 0.0 && o.cv_fraction <= 1.0,
          fmt::format("cv_fraction {}, must be in (0, 1]", o.cv_fraction));

  ShearResult res;
  res.normal_stress_pa = c.normal_stress_pa;
  res.smoothing_window_m = o.smoothing_window_m;
  res.peak_from_smoothed_ratio = o.peak_from_smoothed_ratio;

  // Peak (C).
  const std::vector<double> ratio =
      o.peak_from_smoothed_ratio ? moving_regression(x, r, o.smoothing_window_m).value : r;
  const std::size_t ic =
      static_cast<std::size_t>(std::max_element(ratio.begin(), ratio.end()) - ratio.begin());
  require(ratio[ic] > 0.0, "the stress ratio is never positive");
  res.peak_stress_ratio = ratio[ic];
  res.phi_max_deg = degrees(std::atan(res.peak_stress_ratio));
  res.peak_displacement_m = x[ic];

  // Dilation: slope and smoothed position of the platen.
  const MovingRegression zr = moving_regression(x, z, o.smoothing_window_m);
  const bool any_complete = std::find(zr.complete.begin(), zr.complete.end(), true) != zr.complete.end();
  std::size_t ipsi = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (any_complete && !zr.complete[i]) continue;
    if (ipsi == n || zr.slope[i] > zr.slope[ipsi]) ipsi = i;
  }
  res.psi_max_deg = degrees(std::atan(zr.slope[ipsi]));
  res.psi_max_displacement_m = x[ipsi];
  std::size_t ia = static_cast<std::size_t>(std::min_element(zr.value.begin(), zr.value.begin() + ic + 1) -
                                            zr.value.begin());
  // A dense sample does not contract: its lowest smoothed position is O, or within half a smoothing
  // window of it. A is then the onset of dilation: the first sample before C whose smoothed slope
  // reaches a tenth of the largest (tan psi_max).
  if (x[ia] - x[0] < 0.5 * o.smoothing_window_m && zr.slope[ipsi] > 0.0) {
    const double onset = kDilationOnsetShare * zr.slope[ipsi];
    for (std::size_t i = 1; i <= std::max(ic, ipsi); ++i)
      if (zr.slope[i] >= onset) {
        ia = i;
        break;
      }
  }

  // Critical state: the last cv_window_m, or the last cv_fraction, of the displacement.
  const double x_cv =
      o.cv_window_m > 0.0 ? x.back() - o.cv_window_m : x.back() - o.cv_fraction * (x.back() - x.front());
  // The allowance keeps a sample that lies on the window's start (uniform recording) inside despite
  // round-off.
  const double x_first = x_cv - 1e-9 * (x.back() - x.front());
  std::size_t icv = static_cast<std::size_t>(std::lower_bound(x.begin(), x.end(), x_first) - x.begin());
  icv = std::min(icv, n - 2);  // at least two samples, so that the window has a length and a slope
  double integral = 0.0;
  for (std::size_t i = icv + 1; i < n; ++i) integral += 0.5 * (r[i] + r[i - 1]) * (x[i] - x[i - 1]);
  res.cv_window_start_m = x[icv];
  res.cv_window_end_m = x.back();
  res.cv_samples = n - icv;
  res.cv_stress_ratio = integral / (x.back() - x[icv]);
  res.phi_cv_deg = degrees(std::atan(res.cv_stress_ratio));
  {
    double xm = 0.0, zm = 0.0;
    for (std::size_t i = icv; i < n; ++i) {
      xm += x[i];
      zm += z[i];
    }
    xm /= static_cast<double>(res.cv_samples);
    zm /= static_cast<double>(res.cv_samples);
    double sxx = 0.0, sxz = 0.0;
    for (std::size_t i = icv; i < n; ++i) {
      sxx += (x[i] - xm) * (x[i] - xm);
      sxz += (x[i] - xm) * (z[i] - zm);
    }
    res.cv_volume_rate = sxz / sxx;
  }

  // Characteristic states, each its own sample: O < A < B < C < D < E (a peak on the last samples, or an
  // onset at the peak, moves a neighbour by the samples it needs; n >= 10 leaves room).
  const std::size_t ie = n - 1;
  std::array<std::size_t, 6> idx{0, ia, nearest_sample(x, 0.5 * (x[ia] + x[ic])), ic, 0, ie};
  idx[4] = nearest_sample(x, 0.5 * (x[ic] + x[ie]));
  for (std::size_t k = 1; k < idx.size(); ++k) idx[k] = std::max(idx[k], idx[k - 1] + 1);
  idx.back() = ie;
  for (std::size_t k = idx.size() - 1; k-- > 0;) idx[k] = std::min(idx[k], idx[k + 1] - 1);
  const std::array<std::pair<char, std::size_t>, 6> at{
      {{'O', idx[0]}, {'A', idx[1]}, {'B', idx[2]}, {'C', idx[3]}, {'D', idx[4]}, {'E', idx[5]}}};
  for (std::size_t k = 0; k < at.size(); ++k) res.states[k] = {at[k].first, at[k].second, x[at[k].second]};
  return res;
}

bool at_constant_volume(const ShearResult& r, double max_volume_rate) {
  return std::fabs(r.cv_volume_rate) <= max_volume_rate;
}

double phi_cv_taylor_deg(const ShearResult& r) {
  return degrees(std::atan(r.cv_stress_ratio - r.cv_volume_rate));
}

Envelope fit_envelope(const std::vector<double>& sigma, const std::vector<double>& tau, bool with_cohesion) {
  const auto fail = [](std::string_view what) {
    throw std::invalid_argument(fmt::format("fit_envelope: {}", what));
  };
  const std::size_t n = sigma.size();
  if (tau.size() != n) fail(fmt::format("{} normal stresses but {} shear stresses", n, tau.size()));
  if (n < (with_cohesion ? 2u : 1u))
    fail(fmt::format("{} points, at least {} needed {}", n, with_cohesion ? 2 : 1,
                     with_cohesion ? "with a cohesion" : "through the origin"));
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(sigma[i]) || sigma[i] <= 0.0)
      fail(fmt::format("normal stress {} Pa at point {}, must be positive", sigma[i], i));
    if (!std::isfinite(tau[i])) fail(fmt::format("shear stress at point {} is not finite", i));
  }
  double sm = 0.0, tm = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    sm += sigma[i];
    tm += tau[i];
  }
  sm /= static_cast<double>(n);
  tm /= static_cast<double>(n);
  double slope = 0.0, intercept = 0.0;
  if (with_cohesion) {
    // Centred sums: exact to round-off on points on a line.
    double sss = 0.0, sst = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      sss += (sigma[i] - sm) * (sigma[i] - sm);
      sst += (sigma[i] - sm) * (tau[i] - tm);
    }
    if (!(sss > 0.0)) fail("all points at the same normal stress: no slope with a cohesion");
    slope = sst / sss;
    intercept = tm - slope * sm;
  } else {
    double sss = 0.0, sst = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      sss += sigma[i] * sigma[i];
      sst += sigma[i] * tau[i];
    }
    slope = sst / sss;
  }
  double ss_res = 0.0, ss_tot = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = tau[i] - (intercept + slope * sigma[i]);
    ss_res += e * e;
    ss_tot += (tau[i] - tm) * (tau[i] - tm);
  }
  Envelope env;
  env.friction_angle_deg = degrees(std::atan(slope));
  env.cohesion_pa = intercept;
  // An exact fit leaves residuals of round-off, relative to tau, not zero.
  double tau_scale = 0.0;
  for (double t : tau) tau_scale = std::max(tau_scale, std::abs(t));
  const double round_off = 1e-24 * static_cast<double>(n) * tau_scale * tau_scale;
  if (ss_tot > round_off)
    env.r_squared = 1.0 - ss_res / ss_tot;
  else
    env.r_squared = ss_res <= round_off ? 1.0 : 0.0;
  return env;
}

SeriesEnvelopes fit_series_envelopes(const std::vector<ShearResult>& tests) {
  std::vector<double> s, t;
  for (const ShearResult& r : tests) {
    s.push_back(r.normal_stress_pa);
    t.push_back(r.peak_stress_ratio * r.normal_stress_pa);
  }
  SeriesEnvelopes env;
  env.through_origin = fit_envelope(s, t, false);
  const bool two_stresses = std::any_of(s.begin(), s.end(), [&](double a) { return a != s.front(); });
  if (two_stresses) env.with_cohesion = fit_envelope(s, t, true);
  return env;
}

const std::array<PaperRow, 3>& paper_table3_experiment() {
  static const std::array<PaperRow, 3> rows{{
      {50.0, 0.65, 32.96, 9.97, 28.23},
      {200.0, 0.58, 30.14, 6.08, 26.56},
      {400.0, 0.57, 29.66, 5.92, 25.96},
  }};
  return rows;
}

const std::array<PaperRow, 3>& paper_table3_dem() {
  static const std::array<PaperRow, 3> rows{{
      {50.0, 0.71, 35.46, 10.57, 27.06},
      {200.0, 0.60, 31.08, 9.36, 25.54},
      {400.0, 0.53, 28.04, 9.15, 24.21},
  }};
  return rows;
}

SeriesEnvelopes paper_envelopes(const std::array<PaperRow, 3>& table) {
  std::vector<double> s, t;
  for (const PaperRow& row : table) {
    s.push_back(row.normal_stress_kpa * 1e3);
    t.push_back(row.ratio * row.normal_stress_kpa * 1e3);
  }
  return {fit_envelope(s, t, true), fit_envelope(s, t, false)};
}

std::optional<PaperRow> paper_row_at(const std::array<PaperRow, 3>& table, double normal_stress_pa) {
  for (const PaperRow& row : table)
    if (std::abs(normal_stress_pa - row.normal_stress_kpa * 1e3) <= 0.01 * row.normal_stress_kpa * 1e3)
      return row;
  return std::nullopt;
}

// ---- Writers ---------------------------------------------------------------------------------------

namespace {

// The four quantities of Table 3 for one source.
struct Row4 {
  double ratio, phi_max, psi_max, phi_cv;
};
Row4 row4(const ShearResult& r) { return {r.peak_stress_ratio, r.phi_max_deg, r.psi_max_deg, r.phi_cv_deg}; }
Row4 row4(const PaperRow& p) { return {p.ratio, p.phi_max, p.psi_max, p.phi_cv}; }
Row4 minus(const Row4& a, const Row4& b) {
  return {a.ratio - b.ratio, a.phi_max - b.phi_max, a.psi_max - b.psi_max, a.phi_cv - b.phi_cv};
}

// Everything the writers say about one test.
struct TestRows {
  double sigma_kpa;
  Row4 ours;
  std::optional<Row4> exp, dem, minus_dem, minus_exp;
};
TestRows test_rows(const ShearResult& r) {
  TestRows t{r.normal_stress_pa / 1e3, row4(r), {}, {}, {}, {}};
  if (const auto e = paper_row_at(paper_table3_experiment(), r.normal_stress_pa)) {
    t.exp = row4(*e);
    t.minus_exp = minus(t.ours, *t.exp);
  }
  if (const auto d = paper_row_at(paper_table3_dem(), r.normal_stress_pa)) {
    t.dem = row4(*d);
    t.minus_dem = minus(t.ours, *t.dem);
  }
  return t;
}

// The paper's DEM envelope angle below its experiment's, as a fraction of the experiment's.
double deficit(const Envelope& dem, const Envelope& exp) {
  return (exp.friction_angle_deg - dem.friction_angle_deg) / exp.friction_angle_deg;
}

std::string kpa_label(double kpa) { return fmt::format("{:g} kPa", kpa); }

// JSON number: 6 significant digits (the inputs are DEM measurements; the paper prints 2 to 4); null for
// a non-finite value, which JSON cannot hold.
std::string jnum(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : std::string("null"); }

std::string jstring(std::string_view s) {
  std::string out = "\"";
  for (char ch : s) {
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20)
          out += fmt::format("\\u{:04x}", static_cast<unsigned>(static_cast<unsigned char>(ch)));
        else
          out += ch;
    }
  }
  return out + "\"";
}

std::string jrow4(const std::optional<Row4>& r) {
  if (!r) return "null";
  return fmt::format(R"({{"ratio": {}, "phi_max_deg": {}, "psi_max_deg": {}, "phi_cv_deg": {}}})",
                     jnum(r->ratio), jnum(r->phi_max), jnum(r->psi_max), jnum(r->phi_cv));
}

std::string jenvelope(const std::optional<Envelope>& e) {
  if (!e) return "null";
  return fmt::format(R"({{"friction_angle_deg": {}, "cohesion_kpa": {}, "r_squared": {}}})",
                     jnum(e->friction_angle_deg), jnum(e->cohesion_pa / 1e3), jnum(e->r_squared));
}

std::string jpaper(const std::array<PaperRow, 3>& table) {
  std::string out = "[";
  for (std::size_t i = 0; i < table.size(); ++i)
    out += fmt::format(
        R"({}{{"normal_stress_kpa": {}, "ratio": {}, "phi_max_deg": {}, "psi_max_deg": {}, "phi_cv_deg": {}}})",
        i ? ", " : "", jnum(table[i].normal_stress_kpa), jnum(table[i].ratio), jnum(table[i].phi_max),
        jnum(table[i].psi_max), jnum(table[i].phi_cv));
  return out + "]";
}

std::string md_row(std::string_view label, const Row4& r, bool signed_values) {
  if (signed_values)
    return fmt::format("| {} | {:+.3f} | {:+.2f} | {:+.2f} | {:+.2f} |\n", label, r.ratio, r.phi_max,
                       r.psi_max, r.phi_cv);
  return fmt::format("| {} | {:.3f} | {:.2f} | {:.2f} | {:.2f} |\n", label, r.ratio, r.phi_max, r.psi_max,
                     r.phi_cv);
}

std::string md_envelope(std::string_view label, const std::optional<Envelope>& e) {
  if (!e) return fmt::format("| {} | - | - | - |\n", label);
  return fmt::format("| {} | {:.2f} | {:.2f} | {:.4f} |\n", label, e->friction_angle_deg,
                     e->cohesion_pa / 1e3, e->r_squared);
}

std::string csv_num(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : std::string(); }

}  // namespace

std::string table3_markdown(const std::vector<ShearResult>& tests,
                            const std::optional<Envelope>& with_cohesion,
                            const std::optional<Envelope>& through_origin) {
  std::string md = "## Direct shear series against the paper's Table 3\n\n";
  md +=
      "| test | tau_max/sigma_n | phi'_max (deg) | psi_max (deg) | phi'_cv (deg) |\n|---|---|---|---|---|\n";
  for (const ShearResult& r : tests) {
    const TestRows t = test_rows(r);
    const std::string s = kpa_label(t.sigma_kpa);
    md += md_row(s + ", SiGran", t.ours, false);
    if (t.exp) md += md_row(s + ", experiment", *t.exp, false);
    if (t.dem) md += md_row(s + ", paper's DEM", *t.dem, false);
    if (t.minus_dem) md += md_row(s + ", SiGran - paper's DEM", *t.minus_dem, true);
    if (t.minus_exp) md += md_row(s + ", SiGran - experiment", *t.minus_exp, true);
    if (!t.exp && !t.dem) md += fmt::format("| {}, paper | (not tested at this stress) | | | |\n", s);
  }

  const SeriesEnvelopes pexp = paper_envelopes(paper_table3_experiment());
  const SeriesEnvelopes pdem = paper_envelopes(paper_table3_dem());
  md += "\n### Mohr-Coulomb envelopes tau_peak = c + sigma_n tan(phi)\n\n";
  md +=
      "Least squares over the tests' tau_max = ratio * sigma_n; the paper's from its Table 3 (ratios as "
      "printed). "
      "R^2 = 1 - SS_res / SS_tot about the mean tau, for both fits.\n\n";
  md += "| envelope | phi (deg) | c (kPa) | R^2 |\n|---|---|---|---|\n";
  md += md_envelope("SiGran, with cohesion", with_cohesion);
  md += md_envelope("SiGran, c = 0", through_origin);
  md += md_envelope("experiment, with cohesion", pexp.with_cohesion);
  md += md_envelope("experiment, c = 0", pexp.through_origin);
  md += md_envelope("paper's DEM, with cohesion", pdem.with_cohesion);
  md += md_envelope("paper's DEM, c = 0", pdem.through_origin);
  md += fmt::format(
      "\nThe paper states its DEM envelope's peak friction angle {:.0f} % below the laboratory one; Table 3 "
      "gives "
      "{:.1f} % (with cohesion) and {:.1f} % (c = 0).",
      100.0 * kPaperDemEnvelopeAngleDeficit, 100.0 * deficit(*pdem.with_cohesion, *pexp.with_cohesion),
      100.0 * deficit(pdem.through_origin, pexp.through_origin));
  if (through_origin) {
    const double d = deficit(*through_origin, pexp.through_origin);
    md += fmt::format(" SiGran's c = 0 envelope is {:.1f} % {} the experiment's.", 100.0 * std::abs(d),
                      d >= 0.0 ? "below" : "above");
  }
  md += "\n";

  md += "\n### Characteristic states and windows\n\n";
  md +=
      "Shear displacement in mm (sample index). psi_max from the slope of a moving linear regression of the "
      "vertical displacement; phi'_cv from the mean stress ratio over the critical-state window, whose "
      "dz/dx (least squares) should be near 0.\n\n";
  md +=
      "| test | O | A | B | C | D | E | psi_max at | smoothing window | peak from | cv window | cv dz/dx | "
      "constant volume | phi'_cv Taylor-corrected (deg) |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const ShearResult& r : tests) {
    md += fmt::format("| {} |", kpa_label(r.normal_stress_pa / 1e3));
    for (const CharacteristicState& s : r.states)
      md += fmt::format(" {:.3f} ({}) |", s.shear_displacement_m * 1e3, s.index);
    md += fmt::format(" {:.3f} | {:.3f} | {} | {:.3f}-{:.3f} ({} samples) | {:+.1e} | {} | {:.2f} |\n",
                      r.psi_max_displacement_m * 1e3, r.smoothing_window_m * 1e3,
                      r.peak_from_smoothed_ratio ? "smoothed ratio" : "measured ratio",
                      r.cv_window_start_m * 1e3, r.cv_window_end_m * 1e3, r.cv_samples, r.cv_volume_rate,
                      at_constant_volume(r) ? "yes" : "**no**", phi_cv_taylor_deg(r));
  }
  bool short_of_cv = false;
  for (const ShearResult& r : tests) short_of_cv = short_of_cv || !at_constant_volume(r);
  if (short_of_cv)
    md += fmt::format(
        "\nWhere the volume is not constant (|dz/dx| > {}) phi'_cv above is read while the sample still "
        "dilates or contracts, and is not a critical state. The Taylor-corrected estimate beside it is "
        "atan(tau/sigma_n - dz/dx) over the same window (the boundary work tau dx = mu sigma_n dx + sigma_n "
        "dz): an estimate, not a measurement.\n",
        kConstantVolumeRate);
  return md;
}

std::string table3_csv(const std::vector<ShearResult>& tests) {
  std::string csv =
      "normal_stress_kpa,source,ratio,phi_max_deg,psi_max_deg,phi_cv_deg,peak_displacement_mm,"
      "psi_max_displacement_mm,smoothing_window_mm,cv_window_start_mm,cv_window_end_mm,cv_volume_rate,"
      "cv_constant_volume,phi_cv_taylor_deg\n";
  const auto line = [&](double kpa, std::string_view source, const Row4& v, const ShearResult* r) {
    csv += fmt::format("{},{},{},{},{},{}", csv_num(kpa), source, csv_num(v.ratio), csv_num(v.phi_max),
                       csv_num(v.psi_max), csv_num(v.phi_cv));
    if (r)
      csv += fmt::format(",{},{},{},{},{},{},{},{}\n", csv_num(r->peak_displacement_m * 1e3),
                         csv_num(r->psi_max_displacement_m * 1e3), csv_num(r->smoothing_window_m * 1e3),
                         csv_num(r->cv_window_start_m * 1e3), csv_num(r->cv_window_end_m * 1e3),
                         csv_num(r->cv_volume_rate), at_constant_volume(*r) ? 1 : 0,
                         csv_num(phi_cv_taylor_deg(*r)));
    else
      csv += ",,,,,,,,\n";
  };
  for (const ShearResult& r : tests) {
    const TestRows t = test_rows(r);
    line(t.sigma_kpa, "sigran", t.ours, &r);
    if (t.exp) line(t.sigma_kpa, "experiment", *t.exp, nullptr);
    if (t.dem) line(t.sigma_kpa, "paper_dem", *t.dem, nullptr);
    if (t.minus_dem) line(t.sigma_kpa, "sigran_minus_paper_dem", *t.minus_dem, nullptr);
    if (t.minus_exp) line(t.sigma_kpa, "sigran_minus_experiment", *t.minus_exp, nullptr);
  }
  return csv;
}

std::string envelopes_csv(const std::optional<Envelope>& with_cohesion,
                          const std::optional<Envelope>& through_origin) {
  std::string csv = "source,fit,friction_angle_deg,cohesion_kpa,r_squared\n";
  const auto line = [&](std::string_view source, std::string_view fit, const std::optional<Envelope>& e) {
    if (e)
      csv += fmt::format("{},{},{},{},{}\n", source, fit, csv_num(e->friction_angle_deg),
                         csv_num(e->cohesion_pa / 1e3), csv_num(e->r_squared));
  };
  const SeriesEnvelopes pexp = paper_envelopes(paper_table3_experiment());
  const SeriesEnvelopes pdem = paper_envelopes(paper_table3_dem());
  line("sigran", "with_cohesion", with_cohesion);
  line("sigran", "through_origin", through_origin);
  line("experiment", "with_cohesion", pexp.with_cohesion);
  line("experiment", "through_origin", pexp.through_origin);
  line("paper_dem", "with_cohesion", pdem.with_cohesion);
  line("paper_dem", "through_origin", pdem.through_origin);
  return csv;
}

std::string table3_json(const std::vector<ShearResult>& tests, const std::optional<Envelope>& with_cohesion,
                        const std::optional<Envelope>& through_origin,
                        const std::vector<std::string>& curve_files) {
  if (!curve_files.empty() && curve_files.size() != tests.size())
    throw std::invalid_argument(
        fmt::format("table3_json: {} curve files for {} tests (give none or one per test)",
                    curve_files.size(), tests.size()));
  const SeriesEnvelopes pexp = paper_envelopes(paper_table3_experiment());
  const SeriesEnvelopes pdem = paper_envelopes(paper_table3_dem());
  std::string js =
      "{\n  \"format\": \"sigran.direct_shear_series.v1\",\n  \"units\": "
      "\"stresses in kPa, displacements in mm, angles in degrees; ratio = tau_max / sigma_n\",\n";
  js += "  \"tests\": [";
  for (std::size_t k = 0; k < tests.size(); ++k) {
    const ShearResult& r = tests[k];
    const TestRows t = test_rows(r);
    js += k ? ",\n    {\n" : "\n    {\n";
    js += fmt::format("      \"normal_stress_kpa\": {},\n", jnum(t.sigma_kpa));
    js += fmt::format("      \"curve_csv\": {},\n",
                      curve_files.empty() ? std::string("null") : jstring(curve_files[k]));
    js += fmt::format("      \"sigran\": {},\n", jrow4(t.ours));
    js += fmt::format("      \"experiment\": {},\n", jrow4(t.exp));
    js += fmt::format("      \"paper_dem\": {},\n", jrow4(t.dem));
    js += fmt::format("      \"sigran_minus_paper_dem\": {},\n", jrow4(t.minus_dem));
    js += fmt::format("      \"sigran_minus_experiment\": {},\n", jrow4(t.minus_exp));
    js += fmt::format("      \"peak_displacement_mm\": {},\n", jnum(r.peak_displacement_m * 1e3));
    js += fmt::format("      \"psi_max_displacement_mm\": {},\n", jnum(r.psi_max_displacement_m * 1e3));
    js += "      \"states\": [";
    for (std::size_t i = 0; i < r.states.size(); ++i)
      js += fmt::format(R"({}{{"name": "{}", "index": {}, "shear_displacement_mm": {}}})", i ? ", " : "",
                        r.states[i].name, r.states[i].index, jnum(r.states[i].shear_displacement_m * 1e3));
    js += "],\n";
    js += fmt::format(
        "      \"windows\": {{\"smoothing_window_mm\": {}, \"smoothing\": \"moving linear least-squares fit "
        "over the "
        "window centred at each sample\", \"peak_from\": \"{}\", \"cv_window_start_mm\": {}, "
        "\"cv_window_end_mm\": "
        "{}, \"cv_samples\": {}, \"cv_stress_ratio\": {}, \"cv_volume_rate\": {}, \"cv_constant_volume\": "
        "{}, "
        "\"phi_cv_taylor_deg\": {}}}\n    }}",
        jnum(r.smoothing_window_m * 1e3), r.peak_from_smoothed_ratio ? "smoothed_ratio" : "measured_ratio",
        jnum(r.cv_window_start_m * 1e3), jnum(r.cv_window_end_m * 1e3), r.cv_samples, jnum(r.cv_stress_ratio),
        jnum(r.cv_volume_rate), at_constant_volume(r) ? "true" : "false", jnum(phi_cv_taylor_deg(r)));
  }
  js += tests.empty() ? "],\n" : "\n  ],\n";
  js += "  \"envelopes\": {\n";
  js += fmt::format("    \"sigran\": {{\"with_cohesion\": {}, \"through_origin\": {}}},\n",
                    jenvelope(with_cohesion), jenvelope(through_origin));
  js += fmt::format("    \"experiment\": {{\"with_cohesion\": {}, \"through_origin\": {}}},\n",
                    jenvelope(pexp.with_cohesion), jenvelope(pexp.through_origin));
  js += fmt::format("    \"paper_dem\": {{\"with_cohesion\": {}, \"through_origin\": {}}}\n  }},\n",
                    jenvelope(pdem.with_cohesion), jenvelope(pdem.through_origin));
  js += fmt::format(
      "  \"paper_dem_envelope_angle_deficit\": {{\"stated\": {}, \"table3_with_cohesion\": {}, "
      "\"table3_through_origin\": {}}},\n",
      jnum(kPaperDemEnvelopeAngleDeficit), jnum(deficit(*pdem.with_cohesion, *pexp.with_cohesion)),
      jnum(deficit(pdem.through_origin, pexp.through_origin)));
  js += fmt::format("  \"paper_table3\": {{\"experiment\": {}, \"paper_dem\": {}}}\n}}\n",
                    jpaper(paper_table3_experiment()), jpaper(paper_table3_dem()));
  return js;
}

}  // namespace sigran
