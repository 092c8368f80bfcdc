// Direct shear data reduction against curves with known answers (tests/support/synthetic_shear.hpp): the
// peak, dilation and critical-state angles, the characteristic states, the moving regression, the
// Mohr-Coulomb fits, the paper's Table 3 and the summary writers (Markdown, CSV parsed back, JSON checked).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "sigran/analysis/direct_shear_analysis.hpp"
#include "sigran/shear/direct_shear.hpp"
#include "support/synthetic_shear.hpp"

using namespace sigran;
using sigran::testing::SyntheticShear;

namespace {

double deg(double rad) { return rad * 180.0 / std::numbers::pi; }
double rad(double d) { return d * std::numbers::pi / 180.0; }

// Runs f, expects std::invalid_argument whose message contains `reason`.
template <class F>
void expect_invalid(F f, const std::string& reason) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one about '" << reason << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
  }
}

// A JSON well-formedness check (RFC 8259 grammar, no semantic checks): enough to catch a missing comma,
// a trailing comma, an unquoted key or a nan. Python's json module checks the plotting test's summary.
class JsonChecker {
 public:
  explicit JsonChecker(const std::string& s) : s_(s) {}
  bool valid() {
    ws();
    if (!value()) return false;
    ws();
    return i_ == s_.size();
  }

 private:
  bool value() {
    ws();
    if (i_ >= s_.size()) return false;
    const char c = s_[i_];
    if (c == '{') return object();
    if (c == '[') return array();
    if (c == '"') return string();
    if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) return number();
    for (const char* lit : {"true", "false", "null"})
      if (s_.compare(i_, std::string(lit).size(), lit) == 0) {
        i_ += std::string(lit).size();
        return true;
      }
    return false;
  }
  bool object() {
    ++i_;
    ws();
    if (peek('}')) return ++i_, true;
    while (true) {
      ws();
      if (!peek('"') || !string()) return false;
      ws();
      if (!peek(':')) return false;
      ++i_;
      if (!value()) return false;
      ws();
      if (peek('}')) return ++i_, true;
      if (!peek(',')) return false;
      ++i_;
    }
  }
  bool array() {
    ++i_;
    ws();
    if (peek(']')) return ++i_, true;
    while (true) {
      if (!value()) return false;
      ws();
      if (peek(']')) return ++i_, true;
      if (!peek(',')) return false;
      ++i_;
    }
  }
  bool string() {
    ++i_;
    while (i_ < s_.size()) {
      const char c = s_[i_++];
      if (c == '"') return true;
      if (static_cast<unsigned char>(c) < 0x20) return false;
      if (c == '\\') {
        if (i_ >= s_.size()) return false;
        const char e = s_[i_++];
        if (e == 'u') {
          for (int k = 0; k < 4; ++k)
            if (i_ >= s_.size() || !std::isxdigit(static_cast<unsigned char>(s_[i_++]))) return false;
        } else if (std::string("\"\\/bfnrt").find(e) == std::string::npos) {
          return false;
        }
      }
    }
    return false;
  }
  bool number() {
    const std::size_t start = i_;
    if (peek('-')) ++i_;
    if (peek('0')) {
      ++i_;
    } else if (!digits()) {
      return false;
    }
    if (peek('.')) {
      ++i_;
      if (!digits()) return false;
    }
    if (peek('e') || peek('E')) {
      ++i_;
      if (peek('+') || peek('-')) ++i_;
      if (!digits()) return false;
    }
    return i_ > start;
  }
  bool digits() {
    const std::size_t start = i_;
    while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    return i_ > start;
  }
  bool peek(char c) const { return i_ < s_.size() && s_[i_] == c; }
  void ws() {
    while (i_ < s_.size() && std::string(" \t\n\r").find(s_[i_]) != std::string::npos) ++i_;
  }
  const std::string& s_;
  std::size_t i_ = 0;
};

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, sep)) out.push_back(field);
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

// CSV text -> rows of header name -> field.
std::vector<std::map<std::string, std::string>> parse_csv(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line, ',');
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split(line, ',');
    EXPECT_EQ(f.size(), header.size()) << line;
    std::map<std::string, std::string> row;
    for (std::size_t k = 0; k < header.size() && k < f.size(); ++k) row[header[k]] = f[k];
    rows.push_back(row);
  }
  return rows;
}

// The peak as a laboratory reads it (the largest sample): the synthetic series' peaks are single samples.
ShearResult analyse_raw_peak(const ShearCurve& c) {
  AnalysisOptions o;
  o.peak_from_smoothed_ratio = false;
  return analyse_shear(c, o);
}

}  // namespace

// ---- One test ----------------------------------------------------------------------------------------

TEST(DirectShearAnalysis, SyntheticCurveGivesKnownAnglesAndStates) {
  const SyntheticShear syn;
  AnalysisOptions raw_peak;
  raw_peak.peak_from_smoothed_ratio = false;
  const ShearResult r = analyse_shear(syn.curve(), raw_peak);

  // The peak is a sample (x = 2 mm); phi_max from the ratio itself.
  EXPECT_DOUBLE_EQ(r.peak_stress_ratio, syn.r_peak);
  EXPECT_NEAR(r.phi_max_deg, deg(std::atan(syn.r_peak)), 1e-12);
  EXPECT_NEAR(r.peak_displacement_m, syn.x_peak_m, 1e-15);

  // psi_max: on a complete window the moving regression's slope is a positive-weight mean of the slopes
  // between samples, so it is at most s_max; at the steepest point the tanh's f' = s (1 - u^2/L^2 + ...)
  // averaged with the regression's kernel (3/4)(h^2 - u^2)/h^3, h = w/2, gives s (1 - h^2 / (5 L^2)),
  // here 1 - 0.0125. The 5e-4 allows for the discrete window (51 samples: a correction 4 % larger, -5e-4)
  // and the next order (+2 h^4 / (35 L^4) = +2e-4); together -3e-4, as measured.
  const double h = 0.5 * r.smoothing_window_m, l = syn.dilation_length_m;
  const double slope = std::tan(rad(r.psi_max_deg));
  EXPECT_LE(slope, syn.s_max);
  EXPECT_NEAR(slope / syn.s_max, 1.0 - h * h / (5.0 * l * l), 5e-4);
  EXPECT_NEAR(r.psi_max_deg, 10.0, 0.15);
  // The window about the steepest point lies in the tanh, whose slope is symmetric there.
  EXPECT_NEAR(r.psi_max_displacement_m, syn.x_steep(), 0.5 * syn.spacing_m);

  // Critical state: the last quarter, 6-8 mm, where the ratio is r_cv to 1e-10 and the platen is
  // flat to within the tanh's tail (slope s_max sech^2(4.1) = 2e-4 at 6 mm, falling to 4e-6 at 8 mm).
  EXPECT_NEAR(r.cv_window_start_m, 6e-3, 1e-12);
  EXPECT_NEAR(r.cv_window_end_m, 8e-3, 1e-12);
  EXPECT_EQ(r.cv_samples, 201u);
  EXPECT_NEAR(r.phi_cv_deg, deg(std::atan(syn.r_cv)), 1e-8);
  EXPECT_GT(r.cv_volume_rate, 0.0);
  EXPECT_LT(r.cv_volume_rate, 2e-4);

  // States: O start, A lowest platen position (0.5 mm), C peak (2 mm), B half-way (1.25 mm),
  // D half-way to the end (5 mm), E end (8 mm).
  const std::map<char, std::size_t> expected{{'O', 0},   {'A', 50},  {'B', 125},
                                             {'C', 200}, {'D', 500}, {'E', 800}};
  const std::string order = "OABCDE";
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(r.states[k].name, order[k]);
    EXPECT_EQ(r.states[k].index, expected.at(order[k])) << "state " << order[k];
    EXPECT_DOUBLE_EQ(r.states[k].shear_displacement_m,
                     static_cast<double>(r.states[k].index) * syn.spacing_m);
  }
  EXPECT_EQ(r.state('C').index, 200u);
  EXPECT_THROW((void)r.state('F'), std::invalid_argument);
  EXPECT_EQ(r.normal_stress_pa, syn.normal_stress_pa);
  EXPECT_EQ(r.smoothing_window_m, 0.5e-3);
  EXPECT_FALSE(r.peak_from_smoothed_ratio);
}

// A straight dilation segment longer than the window: the moving regression is exact there, so psi_max
// is the segment's angle to round-off. The V-shaped bottom is symmetric, so A is its vertex.
TEST(DirectShearAnalysis, StraightDilationSegmentGivesExactAngle) {
  const double s = std::tan(rad(8.0));
  ShearCurve c;
  c.normal_stress_pa = 50e3;
  for (int i = 0; i <= 600; ++i) {
    const double x = i * 1e-5;
    c.shear_displacement_m.push_back(x);
    c.stress_ratio.push_back(0.5 + 0.1 * std::sin(std::numbers::pi * x / 6e-3));  // peak at 3 mm
    const double z = x <= 1e-3 ? -s * x : (x <= 4e-3 ? -s * 1e-3 + s * (x - 1e-3) : 2.0 * s * 1e-3);
    c.vertical_displacement_m.push_back(z);
  }
  const ShearResult r = analyse_shear(c);
  EXPECT_NEAR(r.psi_max_deg, 8.0, 1e-9);
  EXPECT_EQ(r.state('A').index, 100u);
  EXPECT_EQ(r.state('C').index, 300u);
  EXPECT_EQ(r.state('B').index, 200u);
  EXPECT_EQ(r.state('D').index, 450u);
  EXPECT_NEAR(r.cv_volume_rate, 0.0, 1e-12);  // flat from 4 mm; the window is 4.5-6 mm
}

// On a symmetric window the local linear fit of a parabola f = r0 - q u^2 has the value f(x) - q mean(u^2):
// the smoothed peak sits at the parabola's vertex whatever a single noisy sample does elsewhere.
TEST(DirectShearAnalysis, SmoothedPeakIgnoresASpike) {
  const SyntheticShear syn;
  ShearCurve c = syn.curve();
  const double r0 = 0.6, q = 1e4;  // per m^2
  for (std::size_t i = 0; i < c.stress_ratio.size(); ++i) {
    const double u = c.shear_displacement_m[i] - 2e-3;
    c.stress_ratio[i] = r0 - q * u * u;
  }
  c.stress_ratio[400] += 0.2;  // a spike at 4 mm, above the true peak
  AnalysisOptions raw_peak;
  raw_peak.peak_from_smoothed_ratio = false;
  EXPECT_EQ(analyse_shear(c, raw_peak).state('C').index, 400u);
  const ShearResult r = analyse_shear(c);  // the default: the smoothed ratio
  EXPECT_TRUE(r.peak_from_smoothed_ratio);
  EXPECT_EQ(r.state('C').index, 200u);
  // 51 samples 0.01 mm apart: mean(u^2) = (0.01 mm)^2 * 25 * 26 / 3.
  const double mean_u2 = 1e-10 * 25.0 * 26.0 / 3.0;
  EXPECT_NEAR(r.peak_stress_ratio, r0 - q * mean_u2, 1e-12);
}

// A dense sample that never contracts: z = (s L / 2)(1 + tanh((x - x0) / L)) rises from the start, so the
// lowest platen position is O. A is then the onset of dilation, where the slope (s / 2) sech^2((x - x0) / L)
// reaches a tenth of its largest value s / 2: x0 - L acosh(sqrt(10)) = 2.5 - 1.818 = 0.682 mm. The
// regression shifts the slope there by about f''' h^2 / 10 (relative 0.4 h^2 / L^2 = 2.5 %), which moves
// the crossing by 0.01 mm: within 0.03 mm.
TEST(DirectShearAnalysis, DenseSampleWithoutContractionHasItsOnsetAsA) {
  const double s = 0.4, l = 1e-3, x0 = 2.5e-3;
  ShearCurve c;
  c.normal_stress_pa = 200e3;
  for (int i = 0; i <= 800; ++i) {
    const double x = i * 1e-5;
    c.shear_displacement_m.push_back(x);
    c.stress_ratio.push_back(0.5 + 0.1 * std::exp(-(x - x0) * (x - x0) / (2 * l * l)));  // peak at x0
    c.vertical_displacement_m.push_back(0.5 * s * l * (1 + std::tanh((x - x0) / l)));
  }
  const ShearResult r = analyse_shear(c);
  EXPECT_NEAR(r.state('A').shear_displacement_m, x0 - l * std::acosh(std::sqrt(10.0)), 3e-5);
  EXPECT_EQ(r.state('C').index, 250u);
  for (std::size_t k = 1; k < 6; ++k) EXPECT_GT(r.states[k].index, r.states[k - 1].index);
}

// A loose sample that contracts by half a millimetre first keeps the end of contraction as A, although
// its dilation also starts there.
TEST(DirectShearAnalysis, LooseSampleKeepsTheEndOfContractionAsA) {
  ShearCurve c;
  c.normal_stress_pa = 50e3;
  for (int i = 0; i <= 800; ++i) {
    const double x = i * 1e-5;
    c.shear_displacement_m.push_back(x);
    c.stress_ratio.push_back(0.5 * (1 - std::exp(-x / 1e-3)));  // rising to a plateau: no peak before E
    c.vertical_displacement_m.push_back(1e2 * (x - 1.5e-3) * (x - 1.5e-3) - 2.25e-4);  // lowest at 1.5 mm
  }
  const ShearResult r = analyse_shear(c);
  EXPECT_EQ(r.state('A').index, 150u);
  // The ratio rises to the end: C would be E; each state keeps a sample of its own.
  EXPECT_EQ(r.state('E').index, 800u);
  for (std::size_t k = 1; k < 6; ++k) EXPECT_GT(r.states[k].index, r.states[k - 1].index) << k;
}

// A late bump 0.2 mm wide lifts the raw ratio to 0.621, above the true peak 0.6; the smoothed ratio (on
// the bump's symmetric 0.5 mm window the local fit's value is the window's mean) averages it down to
// 0.501 + 0.12 x 0.1 / 0.5 = 0.525, and the peak stays where it is.
TEST(DirectShearAnalysis, SmoothedPeakIgnoresALateBump) {
  ShearCurve c;
  c.normal_stress_pa = 400e3;
  for (int i = 0; i <= 800; ++i) {
    const double x = i * 1e-5;
    c.shear_displacement_m.push_back(x);
    double ratio = 0.5 + 0.1 * std::exp(-(x - 2e-3) * (x - 2e-3) / 2e-6);  // 0.6 at 2 mm, 0.5 at 5 mm
    if (std::abs(x - 5e-3) < 1e-4) ratio += 0.06 * (1 + std::cos(std::numbers::pi * (x - 5e-3) / 1e-4));
    c.stress_ratio.push_back(ratio);
    c.vertical_displacement_m.push_back(1e-4 * std::tanh(x / 1e-3));
  }
  AnalysisOptions raw_peak;
  raw_peak.peak_from_smoothed_ratio = false;
  EXPECT_EQ(analyse_shear(c, raw_peak).state('C').index, 500u);
  EXPECT_EQ(analyse_shear(c).state('C').index, 200u);
}

TEST(DirectShearAnalysis, MovingRegressionExactOnLinesAndParabolas) {
  std::vector<double> x, line;
  for (int i = 0; i < 200; ++i) {
    // Non-uniform recording, offset far from 0: the centred sums keep the fit exact.
    x.push_back(1.0 + i * 1e-5 + (i % 3) * 2e-6);
    line.push_back(-3.0 + 0.25 * x.back());
  }
  const MovingRegression ml = moving_regression(x, line, 2e-4);
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_NEAR(ml.slope[i], 0.25, 1e-9) << i;  // including the cut windows at the ends
    EXPECT_NEAR(ml.value[i], line[i], 1e-12) << i;
  }
  EXPECT_FALSE(ml.complete.front());
  EXPECT_FALSE(ml.complete.back());
  EXPECT_TRUE(ml.complete[100]);
  // A window narrower than the sampling still uses the two neighbours.
  const MovingRegression narrow = moving_regression(x, line, 1e-9);
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(narrow.slope[i], 0.25, 1e-9) << i;
  // Uniform sampling: on a symmetric complete window the slope of a parabola is exact.
  std::vector<double> xu, pu;
  for (int i = 0; i < 101; ++i) {
    xu.push_back(i * 1e-5);
    pu.push_back(3e3 * xu.back() * xu.back());
  }
  expect_invalid([&] { moving_regression(xu, {1.0}, 2e-4); }, "101 abscissae but 1 values");
  expect_invalid([&] { moving_regression({1.0}, {1.0}, 2e-4); }, "fewer than 2");
  expect_invalid([&] { moving_regression({1.0, 1.0}, {1.0, 2.0}, 2e-4); }, "does not increase");
  expect_invalid([&] { moving_regression(xu, pu, 0.0); }, "positive");
  const MovingRegression mp = moving_regression(xu, pu, 2e-4);  // 21 samples
  for (std::size_t i = 10; i + 10 < xu.size(); ++i) {
    EXPECT_TRUE(mp.complete[i]);
    EXPECT_NEAR(mp.slope[i], 6e3 * xu[i], 1e-10) << i;
  }
}

TEST(DirectShearAnalysis, BadInputThrowsWithReason) {
  const ShearCurve good = SyntheticShear{}.curve();
  {
    ShearCurve c = good;
    c.stress_ratio.pop_back();
    expect_invalid([&] { analyse_shear(c); }, "differ in length");
  }
  {
    ShearCurve c = good;
    c.shear_displacement_m.resize(9);
    c.stress_ratio.resize(9);
    c.vertical_displacement_m.resize(9);
    expect_invalid([&] { analyse_shear(c); }, "at least 10");
  }
  {
    ShearCurve c = good;
    c.shear_displacement_m[5] = c.shear_displacement_m[4];
    expect_invalid([&] { analyse_shear(c); }, "does not increase at sample 5");
  }
  {
    ShearCurve c = good;
    c.shear_displacement_m[5] = c.shear_displacement_m[3];
    expect_invalid([&] { analyse_shear(c); }, "does not increase");
  }
  for (double s : {0.0, -50e3, std::nan("")}) {
    ShearCurve c = good;
    c.normal_stress_pa = s;
    expect_invalid([&] { analyse_shear(c); }, "normal stress");
  }
  {
    ShearCurve c = good;
    c.vertical_displacement_m[7] = std::nan("");
    expect_invalid([&] { analyse_shear(c); }, "finite");
  }
  {
    ShearCurve c = good;
    for (double& v : c.stress_ratio) v = -std::abs(v);
    expect_invalid([&] { analyse_shear(c); }, "never positive");
  }
  for (double w : {0.0, -1e-3}) {
    AnalysisOptions o;
    o.smoothing_window_m = w;
    expect_invalid([&] { analyse_shear(good, o); }, "smoothing window");
  }
  for (double f : {0.0, 1.5}) {
    AnalysisOptions o;
    o.cv_fraction = f;
    expect_invalid([&] { analyse_shear(good, o); }, "cv_fraction");
  }
}

// ---- Envelope ----------------------------------------------------------------------------------------

TEST(MohrCoulombEnvelope, ExactLinesRecovered) {
  const std::vector<double> sigma{50e3, 200e3, 400e3};
  const double t31 = std::tan(rad(31.0)), c = 7.5e3;
  std::vector<double> tau;
  for (double s : sigma) tau.push_back(c + s * t31);
  const Envelope e = fit_envelope(sigma, tau, true);
  EXPECT_NEAR(e.friction_angle_deg, 31.0, 31.0 * 1e-12);
  EXPECT_NEAR(e.cohesion_pa, c, 1e-12 * tau.back());
  EXPECT_NEAR(e.r_squared, 1.0, 1e-12);

  const double t29 = std::tan(rad(29.0));
  std::vector<double> tau0;
  for (double s : sigma) tau0.push_back(s * t29);
  const Envelope o = fit_envelope(sigma, tau0, false);
  EXPECT_NEAR(o.friction_angle_deg, 29.0, 29.0 * 1e-12);
  EXPECT_EQ(o.cohesion_pa, 0.0);
  EXPECT_NEAR(o.r_squared, 1.0, 1e-12);
  // A line through the origin fitted with a cohesion: c = 0 to round-off.
  const Envelope oc = fit_envelope(sigma, tau0, true);
  EXPECT_NEAR(oc.friction_angle_deg, 29.0, 29.0 * 1e-12);
  EXPECT_NEAR(oc.cohesion_pa, 0.0, 1e-12 * tau0.back());
  // One point through the origin: the secant, R^2 = 1 by definition (SS_tot = 0, exact fit).
  const Envelope one = fit_envelope({100e3}, {60e3}, false);
  EXPECT_NEAR(one.friction_angle_deg, deg(std::atan(0.6)), 1e-12);
  EXPECT_EQ(one.r_squared, 1.0);
}

TEST(MohrCoulombEnvelope, NoisyDataLeastSquaresAndRSquared) {
  const std::vector<double> sigma{50e3, 100e3, 200e3, 300e3, 400e3};
  const std::vector<double> noise{1.5e3, -2.0e3, 0.5e3, 2.5e3, -1.0e3};
  std::vector<double> tau;
  for (std::size_t i = 0; i < sigma.size(); ++i) tau.push_back(4e3 + 0.6 * sigma[i] + noise[i]);
  for (bool with_c : {true, false}) {
    const Envelope e = fit_envelope(sigma, tau, with_c);
    const double b = std::tan(rad(e.friction_angle_deg));
    // Normal equations: residuals orthogonal to sigma (and to 1 with a cohesion).
    double sum_e = 0.0, sum_es = 0.0, ss_res = 0.0, ss_tot = 0.0, mean = 0.0;
    for (double t : tau) mean += t / static_cast<double>(tau.size());
    for (std::size_t i = 0; i < sigma.size(); ++i) {
      const double r = tau[i] - e.cohesion_pa - b * sigma[i];
      sum_e += r;
      sum_es += r * sigma[i];
      ss_res += r * r;
      ss_tot += (tau[i] - mean) * (tau[i] - mean);
    }
    EXPECT_NEAR(sum_es / (sigma.back() * tau.back()), 0.0, 1e-12) << with_c;
    if (with_c) {
      EXPECT_NEAR(sum_e / tau.back(), 0.0, 1e-12);
    } else {
      EXPECT_EQ(e.cohesion_pa, 0.0);
    }
    EXPECT_NEAR(e.r_squared, 1.0 - ss_res / ss_tot, 1e-12) << with_c;
    EXPECT_LT(e.r_squared, 1.0) << with_c;
    EXPECT_GT(e.r_squared, 0.99) << with_c;
  }
}

TEST(MohrCoulombEnvelope, BadInputThrows) {
  expect_invalid([] { fit_envelope({1e3, 2e3}, {1e3}, true); }, "2 normal stresses but 1 shear");
  expect_invalid([] { fit_envelope({1e3}, {1e3}, true); }, "at least 2");
  expect_invalid([] { fit_envelope({}, {}, false); }, "at least 1");
  expect_invalid([] { fit_envelope({1e3, 0.0}, {1e3, 1e3}, false); }, "must be positive");
  expect_invalid([] { fit_envelope({1e3, 1e3}, {1e3, 2e3}, true); }, "same normal stress");
  expect_invalid([] { fit_envelope({1e3, 2e3}, {1e3, std::nan("")}, true); }, "not finite");
}

TEST(MohrCoulombEnvelope, SeriesEnvelopesFromPeakRatios) {
  std::vector<ShearResult> tests;
  for (double s : {50e3, 200e3, 400e3}) {
    SyntheticShear syn;
    syn.normal_stress_pa = s;
    syn.r_peak = 0.7;  // the same ratio at every stress: the envelope is a line through the origin
    tests.push_back(analyse_raw_peak(syn.curve()));
  }
  const SeriesEnvelopes e = fit_series_envelopes(tests);
  ASSERT_TRUE(e.with_cohesion.has_value());
  EXPECT_NEAR(e.with_cohesion->friction_angle_deg, deg(std::atan(0.7)), 1e-10);
  EXPECT_NEAR(e.with_cohesion->cohesion_pa, 0.0, 1e-6);
  EXPECT_NEAR(e.through_origin.friction_angle_deg, deg(std::atan(0.7)), 1e-10);
  // One normal stress: no fit with a cohesion.
  EXPECT_FALSE(fit_series_envelopes({tests[0]}).with_cohesion.has_value());
}

// ---- The paper's Table 3 and the writers ----------------------------------------------------------------

TEST(PaperTable3, ValuesAndEnvelopes) {
  const auto& e = paper_table3_experiment();
  const auto& d = paper_table3_dem();
  EXPECT_EQ(e[0].normal_stress_kpa, 50.0);
  EXPECT_EQ(e[0].ratio, 0.65);
  EXPECT_EQ(e[0].phi_max, 32.96);
  EXPECT_EQ(e[1].psi_max, 6.08);
  EXPECT_EQ(e[2].phi_cv, 25.96);
  EXPECT_EQ(d[0].phi_max, 35.46);
  EXPECT_EQ(d[1].psi_max, 9.36);
  EXPECT_EQ(d[2].ratio, 0.53);
  EXPECT_EQ(d[2].phi_cv, 24.21);
  // Fitted independently (numpy.polyfit on tau = ratio * sigma, kPa).
  const SeriesEnvelopes pe = paper_envelopes(e), pd = paper_envelopes(d);
  EXPECT_NEAR(pe.with_cohesion->friction_angle_deg, 29.189850, 1e-5);
  EXPECT_NEAR(pe.with_cohesion->cohesion_pa, 4459.4595, 1e-3);
  EXPECT_NEAR(pe.through_origin.friction_angle_deg, 29.811111, 1e-5);
  EXPECT_NEAR(pd.with_cohesion->friction_angle_deg, 26.651703, 1e-5);
  EXPECT_NEAR(pd.with_cohesion->cohesion_pa, 13756.757, 1e-2);
  EXPECT_NEAR(pd.through_origin.friction_angle_deg, 28.636720, 1e-5);
  EXPECT_EQ(kPaperDemEnvelopeAngleDeficit, 0.06);
  EXPECT_TRUE(paper_row_at(e, 200.5e3).has_value());  // within 1 %
  EXPECT_FALSE(paper_row_at(e, 210e3).has_value());
}

namespace {

// A series at the paper's three stresses and one it did not test.
std::vector<ShearResult> series() {
  std::vector<ShearResult> out;
  for (double s : {50e3, 200e3, 400e3, 100e3}) {
    SyntheticShear syn;
    syn.normal_stress_pa = s;
    syn.r_peak = 0.6 + 5e3 / s;  // 0.7, 0.625, 0.6125, 0.65
    out.push_back(analyse_raw_peak(syn.curve()));
  }
  return out;
}

}  // namespace

TEST(Table3Writers, MarkdownHasOursThePapersAndTheDifferences) {
  const std::vector<ShearResult> t = series();
  const SeriesEnvelopes env = fit_series_envelopes(t);
  const std::string md = table3_markdown(t, env.with_cohesion, env.through_origin);
  const double phi50 = deg(std::atan(0.7));
  EXPECT_NE(md.find("| 50 kPa, SiGran | 0.700 | " + fmt::format("{:.2f} |", phi50)), std::string::npos) << md;
  EXPECT_NE(md.find("| 50 kPa, experiment | 0.650 | 32.96 | 9.97 | 28.23 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 200 kPa, paper's DEM | 0.600 | 31.08 | 9.36 | 25.54 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 400 kPa, experiment | 0.570 | 29.66 | 5.92 | 25.96 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 50 kPa, SiGran - paper's DEM | -0.010 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 50 kPa, SiGran - experiment | +0.050 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 100 kPa, paper | (not tested at this stress)"), std::string::npos) << md;
  EXPECT_NE(md.find("| experiment, c = 0 | 29.81 | 0.00 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| paper's DEM, with cohesion | 26.65 | 13.76 |"), std::string::npos) << md;
  EXPECT_NE(md.find("6 % below the laboratory one; Table 3 gives 8.7 % (with cohesion) and 3.9 % (c = 0)"),
            std::string::npos)
      << md;
  // States and windows of the 50 kPa test.
  EXPECT_NE(
      md.find("| 50 kPa | 0.000 (0) | 0.500 (50) | 1.250 (125) | 2.000 (200) | 5.000 (500) | 8.000 (800) | "
              "1.900 | 0.500 | measured ratio | 6.000-8.000 (201 samples) |"),
      std::string::npos)
      << md;
}

TEST(Table3Writers, CsvParsesBackToTheValues) {
  const std::vector<ShearResult> t = series();
  const auto rows = parse_csv(table3_csv(t));
  ASSERT_EQ(rows.size(), 3u * 5u + 1u);  // 3 matched tests x 5 sources + the unmatched one
  std::map<std::pair<std::string, std::string>, std::map<std::string, std::string>> by;
  for (const auto& r : rows) by[{r.at("normal_stress_kpa"), r.at("source")}] = r;
  const auto num = [&](const std::string& s, const std::string& src, const std::string& col) {
    return std::stod(by.at({s, src}).at(col));
  };
  EXPECT_NEAR(num("50", "sigran", "ratio"), 0.7, 1e-6);
  EXPECT_NEAR(num("50", "sigran", "phi_max_deg"), deg(std::atan(0.7)), 1e-4);
  EXPECT_NEAR(num("50", "sigran", "phi_cv_deg"), t[0].phi_cv_deg, 1e-4);
  EXPECT_NEAR(num("50", "sigran", "psi_max_deg"), t[0].psi_max_deg, 1e-4);
  EXPECT_NEAR(num("50", "sigran", "smoothing_window_mm"), 0.5, 1e-12);
  EXPECT_NEAR(num("50", "sigran", "cv_window_start_mm"), 6.0, 1e-9);
  EXPECT_NEAR(num("50", "sigran", "peak_displacement_mm"), 2.0, 1e-9);
  EXPECT_EQ(num("50", "experiment", "phi_max_deg"), 32.96);
  EXPECT_EQ(num("200", "experiment", "psi_max_deg"), 6.08);
  EXPECT_EQ(num("400", "paper_dem", "phi_cv_deg"), 24.21);
  EXPECT_TRUE(by.at({"400", "paper_dem"}).at("smoothing_window_mm").empty());
  EXPECT_NEAR(num("200", "sigran_minus_paper_dem", "ratio"), 0.625 - 0.60, 1e-6);
  EXPECT_NEAR(num("400", "sigran_minus_experiment", "phi_max_deg"), t[2].phi_max_deg - 29.66, 1e-4);
  EXPECT_NEAR(num("400", "sigran_minus_paper_dem", "psi_max_deg"), t[2].psi_max_deg - 9.15, 1e-4);
  EXPECT_EQ(by.count({"100", "experiment"}), 0u);
  EXPECT_EQ(by.count({"100", "sigran"}), 1u);

  const SeriesEnvelopes env = fit_series_envelopes(t);
  const auto erows = parse_csv(envelopes_csv(env.with_cohesion, env.through_origin));
  ASSERT_EQ(erows.size(), 6u);
  EXPECT_EQ(erows[0].at("source"), "sigran");
  EXPECT_EQ(erows[0].at("fit"), "with_cohesion");
  EXPECT_NEAR(std::stod(erows[0].at("friction_angle_deg")), env.with_cohesion->friction_angle_deg, 1e-4);
  EXPECT_NEAR(std::stod(erows[1].at("cohesion_kpa")), 0.0, 0.0);
  EXPECT_EQ(erows[3].at("source"), "experiment");
  EXPECT_NEAR(std::stod(erows[3].at("friction_angle_deg")), 29.8111, 1e-4);
  // Without a fit with cohesion its row is left out.
  EXPECT_EQ(parse_csv(envelopes_csv(std::nullopt, env.through_origin)).size(), 5u);
}

TEST(Table3Writers, JsonIsValidAndComplete) {
  const std::vector<ShearResult> t = series();
  const SeriesEnvelopes env = fit_series_envelopes(t);
  const std::string js =
      table3_json(t, env.with_cohesion, env.through_origin, {"a.csv", "b/b.csv", "c \"q\".csv", "d.csv"});
  EXPECT_TRUE(JsonChecker(js).valid()) << js;
  for (const char* key :
       {"\"tests\"", "\"curve_csv\": \"b/b.csv\"", "\"c \\\"q\\\".csv\"", "\"sigran\"",
        "\"experiment\": {\"ratio\": 0.65, \"phi_max_deg\": 32.96, \"psi_max_deg\": 9.97, "
        "\"phi_cv_deg\": 28.23}",
        "\"paper_dem\": null", "\"sigran_minus_paper_dem\"", "\"states\": [{\"name\": \"O\"",
        "{\"name\": \"C\", \"index\": 200, \"shear_displacement_mm\": 2}", "\"smoothing_window_mm\": 0.5",
        "\"cv_window_start_mm\": 6", "\"envelopes\"", "\"through_origin\"", "\"paper_table3\"",
        "\"stated\": 0.06"})
    EXPECT_NE(js.find(key), std::string::npos) << key << "\n" << js;
  // No envelope with a cohesion, no curve files, no tests: still valid.
  EXPECT_TRUE(JsonChecker(table3_json(t, std::nullopt, env.through_origin)).valid());
  EXPECT_TRUE(JsonChecker(table3_json({}, std::nullopt, std::nullopt)).valid());
  EXPECT_THROW((void)table3_json(t, std::nullopt, std::nullopt, {"a.csv"}), std::invalid_argument);
  // The checker itself refuses what Python's json would.
  EXPECT_FALSE(JsonChecker("{\"a\": 1,}").valid());
  EXPECT_FALSE(JsonChecker("{\"a\": nan}").valid());
  EXPECT_FALSE(JsonChecker("[1 2]").valid());
}

// The stop rule (constant_volume_check) on piecewise-linear curves whose least-squares slopes over a
// window are known exactly: dz/dx 0.2 up to x_k, then a late slope just inside the tolerance; the stress
// ratio rising to its peak at x_p, then flat. Over [x - w, x] the fitted dz/dx is the late slope once
// x - w >= x_k (one record of the steep part inside the window lifts it by 2e-4, beyond the 1e-4 margin),
// and the window is past the peak once x - w >= x_p: the rule must first hold at max(x_k, x_p) + w.
namespace {
std::vector<ShearRow> kinked_rows(double x_end, double x_kink, double x_peak, double late_slope) {
  std::vector<ShearRow> rows;
  const double dx = 2e-5;
  for (int k = 0; k * dx <= x_end + 1e-12; ++k) {
    ShearRow r;
    r.shear_displacement = k * dx;
    const double x = r.shear_displacement;
    r.vertical_displacement = x <= x_kink ? 0.2 * x : 0.2 * x_kink + late_slope * (x - x_kink);
    r.stress_ratio = x <= x_peak ? 0.3 + 0.3 * x / x_peak : 0.6 - 1e-9 * (x - x_peak);  // falls a hair after
    rows.push_back(r);
  }
  return rows;
}
double first_constant_volume(double x_kink, double x_peak, double late_slope, const DirectShearSpec& s) {
  std::vector<ShearRow> all = kinked_rows(10e-3, x_kink, x_peak, late_slope), rows;
  for (const ShearRow& r : all) {
    rows.push_back(r);
    if (constant_volume_check(rows, s).reached) return r.shear_displacement;
  }
  return -1.0;
}
}  // namespace

TEST(ConstantVolume, StopsOneWindowAfterTheVolumeAndThePeakSettle) {
  DirectShearSpec s;  // window 1.5 mm, |dz/dx| <= 0.01, ratio change <= 0.02
  EXPECT_NEAR(first_constant_volume(2e-3, 1e-3, 0.0099, s), 3.5e-3, 1e-9);  // the volume settles last
  EXPECT_NEAR(first_constant_volume(1e-3, 3e-3, 0.005, s), 4.5e-3, 1e-9);   // the peak comes last
  EXPECT_LT(first_constant_volume(2e-3, 1e-3, 0.0101, s), 0.0);             // still dilating: never
  s.constant_volume_slope = 0.03;
  EXPECT_NEAR(first_constant_volume(2e-3, 1e-3, 0.0299, s), 3.5e-3, 1e-9);
  s.constant_volume_window = 0.0;  // no stop rule
  EXPECT_LT(first_constant_volume(2e-3, 1e-3, 0.005, s), 0.0);
}

TEST(ConstantVolume, ReadsTheWindowsSlopes) {
  DirectShearSpec s;
  const ConstantVolumeCheck c = constant_volume_check(kinked_rows(6e-3, 2e-3, 1e-3, -0.004), s);
  EXPECT_TRUE(c.reached);
  EXPECT_TRUE(c.past_peak);
  EXPECT_NEAR(c.window_start, 4.5e-3, 1e-12);
  EXPECT_NEAR(c.window_end, 6e-3, 1e-12);
  EXPECT_NEAR(c.volume_rate, -0.004, 1e-12);  // a contracting end counts by its magnitude
  EXPECT_NEAR(c.ratio_change, -1.5e-12, 1e-15);
  // A ratio still falling by more than the tolerance across the window: not constant.
  std::vector<ShearRow> falling = kinked_rows(6e-3, 2e-3, 1e-3, 0.0);
  for (ShearRow& r : falling) r.stress_ratio -= 20.0 * r.shear_displacement;  // -0.03 over 1.5 mm
  EXPECT_FALSE(constant_volume_check(falling, s).reached);
  EXPECT_NEAR(constant_volume_check(falling, s).ratio_change, -0.03, 1e-9);
}

// A test stopped while its sample still dilates: the window's dz/dx is reported, the table says "no" and
// why, and the Taylor-corrected estimate is atan(ratio - dz/dx). The synthetic curve with a constant
// slope 0.05 added over its whole length: the window's least-squares dz/dx is the plain curve's (4e-5,
// the tanh's tail) plus 0.05 exactly, and its stress ratio the same.
TEST(Table3Writers, ShortOfConstantVolumeIsFlaggedWithTaylorsCorrection) {
  SyntheticShear syn;
  ShearCurve c = syn.curve();
  for (std::size_t i = 0; i < c.shear_displacement_m.size(); ++i)
    c.vertical_displacement_m[i] += 0.05 * c.shear_displacement_m[i];
  const ShearResult dilating = analyse_shear(c);
  const ShearResult settled = analyse_shear(syn.curve());
  EXPECT_NEAR(dilating.cv_volume_rate - settled.cv_volume_rate, 0.05, 1e-12);
  EXPECT_EQ(dilating.cv_stress_ratio, settled.cv_stress_ratio);
  EXPECT_FALSE(at_constant_volume(dilating));
  EXPECT_TRUE(at_constant_volume(settled));
  const double corrected = deg(std::atan(settled.cv_stress_ratio - settled.cv_volume_rate - 0.05));
  EXPECT_NEAR(phi_cv_taylor_deg(dilating), corrected, 1e-9);
  EXPECT_NEAR(phi_cv_taylor_deg(settled), settled.phi_cv_deg, 0.01);  // 4e-5 of dz/dx: 0.002 deg
  const std::vector<ShearResult> t{settled, dilating};
  const std::string md = table3_markdown(t, std::nullopt, fit_series_envelopes(t).through_origin);
  EXPECT_NE(md.find(fmt::format("| +5.0e-02 | **no** | {:.2f} |", corrected)), std::string::npos) << md;
  EXPECT_NE(md.find("is not a critical state"), std::string::npos);
  EXPECT_EQ(table3_markdown({settled}, std::nullopt, std::nullopt).find("is not a critical state"),
            std::string::npos);
  const auto rows = parse_csv(table3_csv(t));
  EXPECT_EQ(rows[0].at("cv_constant_volume"), "1");
  EXPECT_EQ(rows[0].at("source"), "sigran");
  std::size_t second = 1;
  while (rows[second].at("source") != "sigran") ++second;
  EXPECT_EQ(rows[second].at("cv_constant_volume"), "0");
  EXPECT_NEAR(std::stod(rows[second].at("phi_cv_taylor_deg")), corrected, 1e-4);
}
