// A study: one-at-a-time sweeps of direct shear configuration keys, each point run as replicates
// (src/sigran/shear/replicates.hpp), collected into one table of every Table 3 number with its spread
// against the swept value, and plotted (scripts/plot_study.py).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "sigran/analysis/replicate_statistics.hpp"

namespace sigran {

// The study file (schema: examples/README.md, "Study files"):
//   [study]
//   base = "direct_shear_quick.toml"   # relative to the study file
//   replicates = 3                     # per point
//   jobs = 0                           # replicate processes at a time (0: one per core)
//   set = ["box.length=0.02"]          # overrides applied to every point
//   directory = "runs/my_study"        # default runs/<study file's stem>
//   [[study.sweep]]
//   key = "shear.inertial_number"
//   values = [1e-3, 5e-4]
//   reference = 1e-3                   # the value the others are compared with (default the first)
struct StudySweep {
  std::string key;  // "section.key" of the direct shear configuration
  // TOML text of each value, as written after "key=", or "{k1 = v1, k2 = v2}" for a table of keys set
  // together.
  std::vector<std::string> values;
  std::size_t reference = 0;  // the value the others are compared with (default the first)
};
struct StudyPoint {
  std::size_t sweep = 0;  // index into sweeps
  std::string key, value;
  std::string label;            // directory name: "<key>=<value>" with unsafe characters replaced
  bool reference = false;       // its sweep's reference value
  std::string resolved_config;  // the point's configuration, as its replicates read it
  std::vector<double> normal_stresses;
  std::uint64_t first_seed = 1;
  int threads = 0;
};
struct StudyConfig {
  std::string file, name;
  std::string base;  // path of the base configuration, as resolved
  std::vector<std::string> common_overrides;
  int replicates = 3, jobs = 0;
  std::string directory;
  std::vector<StudySweep> sweeps;
  std::vector<StudyPoint> points;  // every sweep's values, in order; each configuration checked
};

// Parses and checks the study file and every point's configuration (the base with the common overrides
// and the point's key = value) before anything runs. Throws ConfigError with one line naming the file,
// the key and the reason (for a point: the sweep's key and value, and the configuration's own error).
StudyConfig load_study(const std::string& path);

struct StudyRequest {
  StudyConfig study;
  std::filesystem::path program;    // the sigran executable
  std::filesystem::path directory;  // gets study.toml (base = "base.toml") and a copy of the base
  int jobs = 1, threads_per_job = 1;
  double checkpoint_minutes = 10.0;
  bool force = false, resume = false, quiet = false;
  std::string plot_script;  // scripts/plot_study.py; "" = no figures
  std::string series_plot_script;
  std::function<bool()> stop_requested;
};

struct StudyPointResult {
  StudyPoint point;
  ReplicateSummary summary;
  std::string left_out;  // replicates that failed and are not in the statistics ("" when none)
};

// Runs every point's replicates into directory/<label>/ (resumable point by point), then writes
// study.csv, study.md and the figures. Throws as run_replicates does.
std::vector<StudyPointResult> run_study(const StudyRequest& request, std::ostream& log);

// `sweep,key,value,normal_stress_kpa,replicates,ratio_mean,ratio_sd,...` for ratio, phi_max_deg,
// psi_max_deg, phi_cv_deg and phi_cv_taylor_deg, at_constant_volume, and the mean and sd of the point's
// samples' solid fraction (empty where unknown): one row per point and stress.
std::string study_csv(const std::vector<StudyPointResult>& results);
// One table per sweep: every number as mean ± sd per value and stress, then each value's shift from the
// sweep's reference in pooled standard deviations.
std::string study_markdown(const std::vector<StudyPointResult>& results, const std::string& title);

}  // namespace sigran
