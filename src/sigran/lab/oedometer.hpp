// The oedometer test (one-dimensional compression): the direct shear's prepared sample in its box, held
// fixed as a rigid ring, loaded by the servo platen through a path of vertical stresses, each held like
// a consolidation (two windows of 2 000 steps within the tolerance). Each step gives the sample's height,
// solid fraction and void ratio; the path gives the compression and swelling indices and the constrained
// modulus of each increment. Built on the stage driver (stage_driver.hpp). SI units (m, s, Pa).
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "sigran/shear/series.hpp"

namespace sigran {

struct OedometerRow {
  double target_stress = 0.0;   // Pa
  double stress = 0.0;          // Pa, the platen's mean over the last window held
  double height = 0.0;          // m, the platen's face above the floor
  double solid_fraction = 0.0;  // solids volume / (box area x height)
  double void_ratio = 0.0;      // 1 / solid_fraction - 1
  double strain = 0.0;          // vertical, compression positive, from the first step's height
  std::uint64_t steps = 0;      // time steps of this load step
  double time = 0.0;            // s of simulated time of this load step
};

struct OedometerResult {
  std::vector<OedometerRow> rows;  // one per load step, in the order of the path
  // -d(void ratio) / d(log10 stress), least squares over the loading branch (the steps up to the largest
  // stress) and over the unloading branch (from the largest stress on); NaN where a branch has fewer than
  // two steps.
  double compression_index = 0.0;
  double swelling_index = 0.0;
  // Pa, of each increment k >= 1: (stress_k - stress_k-1) / (strain_k - strain_k-1) (NaN for no strain).
  std::vector<double> constrained_modulus;
};
OedometerResult analyse_oedometer(std::vector<OedometerRow> rows);

struct OedometerRequest {
  SeriesRequest run;              // the spec, the run directory, the sample, checkpoints, flags
  std::vector<double> stresses;   // Pa, the load path
};

// Runs the test into run.directory: oedometer.csv (a row per step), oedometer_windows.csv (the platen's
// windows), oedometer.json (the indices and moduli), oedometer.png (with matplotlib). Resumes from
// checkpoint/oedometer.ckpt when run.resume. Throws as run_series does.
OedometerResult run_oedometer(const OedometerRequest& request, std::ostream& log);

std::string oedometer_csv(const std::vector<OedometerRow>& rows);
// The rows of an oedometer.csv written by oedometer_csv (std::runtime_error naming the file otherwise).
std::vector<OedometerRow> read_oedometer_csv(const std::filesystem::path& path);

}  // namespace sigran
