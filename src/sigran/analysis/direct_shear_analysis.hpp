// Data reduction of direct shear tests: the results of one test (peak, dilation and critical-state angles,
// the characteristic states O-E) from its recorded curves, the Mohr-Coulomb envelope of a series, and the
// series summary side by side with the seed paper's Table 3 (Markdown, CSV, JSON).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace sigran {

// The curves of one test, one entry per recorded sample, in recording order.
struct ShearCurve {
  double normal_stress_pa = 0.0;                // target normal stress of the test (> 0)
  std::vector<double> shear_displacement_m;     // strictly increasing
  std::vector<double> stress_ratio;             // measured tau / sigma_n
  std::vector<double> vertical_displacement_m;  // of the platen, positive = dilation (upward)
};

struct AnalysisOptions {
  // Width of the moving window of the local linear least-squares fit (a moving linear regression) that
  // smooths the vertical displacement: at each sample, the samples within +-smoothing_window_m / 2 of it.
  // Its slope gives d(dz)/d(dx) for psi_max and its value the smoothed platen position for state A.
  // 0.5 mm is about half a mean grain (d50 of the seed's beads is about 1 mm): it removes the grain-scale
  // jitter of a DEM platen and lowers the largest slope of a smooth tanh-shaped rise of length L only by
  // a fraction (w/2)^2 / (5 L^2), 1.25 % for L = 1 mm (see analyse_shear).
  double smoothing_window_m = 0.5e-3;
  // Critical-state window: the last cv_window_m of shear displacement (the stop rule's window,
  // DirectShearSpec::constant_volume_window); 0: the last cv_fraction of the total displacement.
  double cv_fraction = 0.25;
  double cv_window_m = 0.0;
  // true (default): the peak is the largest value of the stress ratio smoothed with the same moving
  // regression (0.5 mm), which a single noisy sample of a small DEM sample cannot lift (at a rounded peak
  // it is slightly lower than the raw one; a late bump must be half a window wide to count). false: the
  // largest measured stress ratio, as a laboratory reads it off its curve.
  bool peak_from_smoothed_ratio = true;
};

// A characteristic state of the paper's Figure 2: O start, A onset of dilation, B half-way from A to C,
// C peak, D half-way from C to E, E end of shearing.
struct CharacteristicState {
  char name = '?';
  std::size_t index = 0;  // sample of the curve
  double shear_displacement_m = 0.0;
};

struct ShearResult {
  double normal_stress_pa = 0.0;
  double peak_stress_ratio = 0.0;  // tau_max / sigma_n
  double phi_max_deg = 0.0;        // atan(tau_max / sigma_n)
  double psi_max_deg = 0.0;        // max atan(d(dz)/d(dx)) of the smoothed vertical displacement
  double phi_cv_deg = 0.0;         // atan(mean stress ratio over the critical-state window)
  double peak_displacement_m = 0.0;
  double psi_max_displacement_m = 0.0;          // where the dilation rate is largest
  std::array<CharacteristicState, 6> states{};  // O, A, B, C, D, E in this order
  // The windows used.
  double smoothing_window_m = 0.0;
  bool peak_from_smoothed_ratio = false;
  double cv_window_start_m = 0.0;  // first sample of the critical-state window
  double cv_window_end_m = 0.0;    // the last sample
  std::size_t cv_samples = 0;
  double cv_stress_ratio = 0.0;  // its mean stress ratio, tan(phi_cv)
  // Least-squares slope of dz on dx over the critical-state window: near 0 when the volume is constant
  // there, as phi_cv presumes; a clearly positive value says that the test was too short.
  double cv_volume_rate = 0.0;

  const CharacteristicState& state(char name) const;  // throws std::invalid_argument if not O-E
};

// State A of a sample that does not contract: where the dilation rate first reaches this share of its
// largest value.
inline constexpr double kDilationOnsetShare = 0.1;

// Whether the critical-state window is at constant volume: |cv_volume_rate| <= max_volume_rate (the stop
// rule's tolerance, DirectShearSpec::constant_volume_slope).
inline constexpr double kConstantVolumeRate = 0.01;
bool at_constant_volume(const ShearResult& r, double max_volume_rate = kConstantVolumeRate);
// phi'_cv corrected for the dilation still going on in its window, by Taylor's energy correction for the
// shear box: the boundary work tau dx = mu sigma_n dx + sigma_n dz, so tan(phi) = tau / sigma_n - dz/dx,
// with the window's mean stress ratio and least-squares dz/dx. An estimate where the test stopped short
// of constant volume (equal to phi_cv to the window's dz/dx where it did not).
double phi_cv_taylor_deg(const ShearResult& r);

// Reduces one test. Throws std::invalid_argument, naming the reason, when the curves differ in length,
// have fewer than 10 samples, a non-finite value or a shear displacement that does not increase strictly,
// when the normal stress is not positive, the stress ratio is never positive, or the options are out of
// range (smoothing_window_m <= 0, cv_fraction outside (0, 1]).
//
// Definitions:
// - Moving regression: at sample i, a straight line fitted by least squares to the samples j with
//   |x_j - x_i| <= w / 2 (w = smoothing_window_m), and always at least to the neighbours i - 1 and i + 1,
//   so that a window narrower than the sampling still has a slope. Near the ends the window is cut by the
//   end of the curve. The fit is exact on a straight segment at least a window long. Its slope is a
//   weighted mean, with positive weights, of the slopes between consecutive samples, so it is never
//   steeper than the raw curve; on a smooth curve and a complete window it differs from f' by about
//   f''' (w/2)^2 / 10 (lower at the steepest point, where f''' < 0).
// - psi_max: the largest slope of the moving regression of dz among samples whose window is complete
//   (lies within the curve; if there is none, all samples), as atan in degrees. Its location is
//   psi_max_displacement_m.
// - C (peak): the sample of the largest stress ratio (see peak_from_smoothed_ratio); the first one on a
//   tie. phi_max = atan(peak ratio).
// - A: the lowest value of the moving regression of dz among the samples up to C (the first on a tie):
//   the end of contraction. Where that is O or within half a smoothing window of it (a dense sample that
//   never contracts), the onset of dilation instead: the first sample after O whose regression slope
//   reaches kDilationOnsetShare of tan(psi_max).
// - B, D: the sample nearest to (x_A + x_C) / 2 and to (x_C + x_E) / 2 (the earlier one on a tie).
// - O and E: the first and last samples.
// - Every state is its own sample (O < A < B < C < D < E): where two would coincide (a peak at the
//   onset, on a short curve), the later one moves to the next sample, and back from E if needed.
// - phi_cv: the samples with x >= x_E - cv_window_m (or x_E - cv_fraction (x_E - x_O) where
//   cv_window_m is 0); their stress ratio averaged over
//   displacement (trapezoidal rule divided by the window's length; the plain mean of the samples for a
//   uniform recording interval, up to the half weight of the two end samples).
ShearResult analyse_shear(const ShearCurve& curve, const AnalysisOptions& options = {});

// Moving linear regression of y(x) with window width `window` (definition above): the fitted values and
// slopes at every sample. Needs x strictly increasing, equal sizes, >= 2 samples and window > 0
// (std::invalid_argument otherwise).
struct MovingRegression {
  std::vector<double> value, slope;
  std::vector<bool> complete;  // the window lies within the curve
};
MovingRegression moving_regression(const std::vector<double>& x, const std::vector<double>& y, double window);

// Mohr-Coulomb envelope tau = c + sigma_n tan(phi) fitted by least squares.
struct Envelope {
  double friction_angle_deg = 0.0;
  double cohesion_pa = 0.0;
  // 1 - SS_res / SS_tot with SS_tot = sum (tau - mean tau)^2, for both fits. Through the origin this is
  // the same measure as with a cohesion, so the two can be compared; it may then be negative (a line
  // through the origin fitting worse than the mean). When SS_tot = 0 (one point, or equal tau) it is 1
  // for an exact fit and 0 otherwise.
  double r_squared = 0.0;
};

// with_cohesion: the ordinary least-squares line (needs >= 2 points with at least two different sigma_n);
// otherwise the line through the origin, tan(phi) = sum sigma tau / sum sigma^2 (needs >= 1 point).
// sigma_n must be positive and finite, tau finite; std::invalid_argument otherwise.
Envelope fit_envelope(const std::vector<double>& sigma_n_pa, const std::vector<double>& tau_pa,
                      bool with_cohesion);

// The envelopes of a series from each test's tau_max = peak ratio * sigma_n. The fit with a cohesion is
// absent when the series has fewer than two different normal stresses.
struct SeriesEnvelopes {
  std::optional<Envelope> with_cohesion;
  Envelope through_origin;
};
SeriesEnvelopes fit_series_envelopes(const std::vector<ShearResult>& tests);

// The seed paper's Table 3 (stress ratio tau_max / sigma_n and angles in degrees).
struct PaperRow {
  double normal_stress_kpa;
  double ratio, phi_max, psi_max, phi_cv;
};
const std::array<PaperRow, 3>& paper_table3_experiment();
const std::array<PaperRow, 3>& paper_table3_dem();
// The paper: "the peak friction angle obtained from the failure envelopes for numerical simulations is
// found to be 6% less than that of the laboratory tests".
inline constexpr double kPaperDemEnvelopeAngleDeficit = 0.06;
// The paper's envelopes, fitted to Table 3 with tau_max = ratio * sigma_n (the ratios as printed, to two
// decimals; tan(phi_max) would move the angles by about 0.1 deg).
SeriesEnvelopes paper_envelopes(const std::array<PaperRow, 3>& table);
// The paper row whose normal stress is within 1 % of sigma_n, if any.
std::optional<PaperRow> paper_row_at(const std::array<PaperRow, 3>& table, double normal_stress_pa);

// Series summary in the form of Table 3, for each test (in the order given): our values, the paper's
// experiment and DEM at the same normal stress (when the paper has it), the differences ours - paper DEM
// and ours - experiment, the characteristic states and windows; then the envelopes (ours and the
// paper's) and the angle deficit of the paper's DEM envelope against its experiment. `curve_files`
// (empty, or one per test) are the paths of the tests' curve CSVs relative to the summary, for the
// plotting script (scripts/plot_direct_shear.py); only the JSON carries them.
std::string table3_markdown(const std::vector<ShearResult>& tests,
                            const std::optional<Envelope>& with_cohesion,
                            const std::optional<Envelope>& through_origin);
// One row per test and source: `normal_stress_kpa,source,ratio,phi_max_deg,psi_max_deg,phi_cv_deg,...`
// with source sigran, experiment, paper_dem, sigran_minus_paper_dem, sigran_minus_experiment; the window
// columns are filled on the sigran rows only. The envelopes are in envelopes_csv.
std::string table3_csv(const std::vector<ShearResult>& tests);
// One row per envelope: `source,fit,friction_angle_deg,cohesion_kpa,r_squared` (source sigran,
// experiment, paper_dem; fit with_cohesion or through_origin).
std::string envelopes_csv(const std::optional<Envelope>& with_cohesion,
                          const std::optional<Envelope>& through_origin);
std::string table3_json(const std::vector<ShearResult>& tests, const std::optional<Envelope>& with_cohesion,
                        const std::optional<Envelope>& through_origin,
                        const std::vector<std::string>& curve_files = {});

}  // namespace sigran
