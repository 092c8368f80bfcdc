// Calibration of the sample's density to a target: the deposition friction (the density knob) is
// adjusted until the mean psi_max and phi'_max of replicates at one normal stress match a target (by
// default the paper's DEM), then the series is run with it. Every iteration is a replicates run
// (src/sigran/shear/replicates.hpp) of its own directory, reported as it ends.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "sigran/shear/shear_config.hpp"

namespace sigran {

struct CalibrationRequest {
  std::string config_file;  // the direct shear configuration (its own overrides applied)
  std::vector<std::string> overrides;
  double normal_stress_pa = 200e3;
  double target_psi_max_deg = 0.0, target_phi_max_deg = 0.0;
  // Done when the mismatch (psi - target) + (phi - target) is within this. With one knob for two
  // numbers the search balances them: psi 1 deg high and phi 1 deg low is a mismatch of 0, and the
  // report gives both deviations.
  double tolerance_deg = 0.5;
  double friction_low = 0.0, friction_high = 0.0;  // the bracket searched; high 0: the sliding friction
  int max_iterations = 6;
  int replicates = 3, jobs = 1, threads_per_job = 1;
  std::filesystem::path program, directory;
  double checkpoint_minutes = 10.0;
  bool force = false, resume = false, quiet = false;
  std::string plot_script;
  std::function<bool()> stop_requested;
};

struct CalibrationIteration {
  double deposition_friction = 0.0;
  double psi_max_deg = 0.0, psi_max_sd = 0.0, phi_max_deg = 0.0, phi_max_sd = 0.0, solid_fraction = 0.0;
  double mismatch_deg = 0.0;  // (psi - target) + (phi - target): both fall as the friction rises
};

struct CalibrationOutcome {
  std::vector<CalibrationIteration> iterations;
  double chosen_friction = 0.0;
  bool converged = false;
};

// The next deposition friction from the iterations so far (deterministic, for tests): the secant
// through the two latest, regula falsi once the mismatch has changed sign, clipped to [low, high] and
// bisected where the secant would leave the bracket or has no slope. The first two are low + 1/3 and
// low + 2/3 of the bracket unless given.
double next_deposition_friction(const std::vector<CalibrationIteration>& so_far, double low, double high);

// Runs the calibration into directory/iteration_<k>/, writes calibration.csv and calibration.md (every
// iteration), then the series with the chosen friction into directory/series/ (with the configuration's
// replicates). Throws ConfigError for a configuration it cannot use, and as run_replicates does.
CalibrationOutcome run_calibration(const CalibrationRequest& request, std::ostream& log);

}  // namespace sigran
