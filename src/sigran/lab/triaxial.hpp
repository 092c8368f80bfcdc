// The drained triaxial compression test in a cubical cell: the direct shear's prepared sample in the
// lower half of its box (box.lower_height above the sample: the four lower walls are the cell's sides),
// consolidated isotropically to the confining stress by servos on the platen and the four side walls,
// then compressed axially by the platen at constant velocity while the side walls' servos hold the
// confining stress on their changing areas. Records: axial and volumetric strain, the principal stresses,
// the deviator; reductions: peak and final friction angles, the largest dilatancy rate, E50. Built on the
// stage driver (stage_driver.hpp). SI units (m, s, Pa).
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "sigran/shear/series.hpp"

namespace sigran {

struct TriaxialSpec {
  double confining_stress = 100e3;  // Pa, sigma_3
  double axial_strain = 0.15;       // compression ends here
  double record_interval = 1e-3;    // of axial strain between rows
};

struct TriaxialRow {
  double axial_strain = 0.0;       // (H0 - H) / H0, compression positive
  double volumetric_strain = 0.0;  // (V0 - V) / V0, compression positive (dilation negative)
  double sigma_1 = 0.0;            // Pa, axial: the platen's force over the cell's section
  double sigma_3 = 0.0;            // Pa, lateral: the four side walls' forces over their areas, averaged
  double deviator = 0.0;           // Pa, sigma_1 - sigma_3
  double height = 0.0, length = 0.0, width = 0.0;  // m, the cell between its walls' faces
  double time = 0.0;                               // s since the compression started
};

struct TriaxialResult {
  std::vector<TriaxialRow> rows;
  double peak_ratio = 0.0;         // the largest sigma_1 / sigma_3
  double peak_axial_strain = 0.0;  // where it is reached
  double phi_peak_deg = 0.0;       // asin((R - 1) / (R + 1)) of the peak ratio R
  double final_ratio = 0.0;        // mean sigma_1 / sigma_3 over the last fifth of the axial strain
  double phi_final_deg = 0.0;
  double max_dilatancy = 0.0;  // the largest -d(eps_v) / d(eps_a), least squares over 5 rows
  double e50 = 0.0;            // Pa, secant modulus at half the peak deviator
};
TriaxialResult analyse_triaxial(std::vector<TriaxialRow> rows);

struct TriaxialRequest {
  SeriesRequest run;
  TriaxialSpec triaxial;
};

// Runs the test into run.directory: triaxial.csv, triaxial_consolidation.csv, triaxial.json,
// triaxial.png (with matplotlib); resumes from checkpoint/triaxial.ckpt. Throws as run_series does, and
// std::runtime_error when the sample reaches above box.lower_height (the side walls would not hold it).
TriaxialResult run_triaxial(const TriaxialRequest& request, std::ostream& log);

std::string triaxial_csv(const std::vector<TriaxialRow>& rows);
// The rows of a triaxial.csv written by triaxial_csv (std::runtime_error naming the file when it is not).
std::vector<TriaxialRow> read_triaxial_csv(const std::filesystem::path& path);

// The Mohr-Coulomb envelope of triaxial states (sigma_3, sigma_1 / sigma_3): the least-squares line
// t = c' cos(phi') + s sin(phi') through s = (sigma_1 + sigma_3) / 2, t = (sigma_1 - sigma_3) / 2, or
// through the origin (c' = 0). Standard errors from the residual variance (0 when the fit is exact in
// count: two points with a cohesion, one without); c''s is the intercept's over cos(phi'), leaving out the
// angle's share (approximate where c' is far from 0). NaN when the points allow no angle (a slope >= 1, or
// no finite point). Each test's nominal sigma_3.
struct TriaxialEnvelope {
  double friction_angle_deg = 0.0, friction_angle_se_deg = 0.0;
  double cohesion_pa = 0.0, cohesion_se_pa = 0.0;
  std::size_t points = 0;
};
TriaxialEnvelope triaxial_envelope(const std::vector<double>& sigma_3_pa, const std::vector<double>& ratio,
                                   bool with_cohesion);

// A series: one test per confining stress (ascending) on the one prepared sample of the run directory,
// each in test_<stress>kPa/ as run_triaxial writes it, then triaxial_series.csv (each test's numbers) and
// triaxial_envelope.json (the envelopes of the peaks and of the final states, with and without a
// cohesion). Resumable like one test: the finished tests are read back, the one in progress continues.
struct TriaxialSeriesResult {
  std::vector<double> confining_stresses;  // Pa
  std::vector<TriaxialResult> tests;
  TriaxialEnvelope peak, peak_through_origin, final, final_through_origin;
};
TriaxialSeriesResult run_triaxial_series(const TriaxialRequest& request, const std::vector<double>& stresses,
                                         std::ostream& log);

}  // namespace sigran
