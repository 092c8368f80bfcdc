// Run directory of one scenario run, and the loop that fills it:
//   scenario.toml        the resolved scenario (after overrides), rerunnable as is
//   series.csv           energy books, contacts, lost particles, wall forces and positions at `interval`
//   trajectory.csv       state of the tracked particles at `trajectory_interval` (only when tracking)
//   final_particles.csv  every particle at the end (id, name, material, radius, position, velocities)
//   summary.json         counts, time step, wall-clock and throughput, final energies and closure
// Files grow under "<name>.part" and are renamed when the run completes, so a finished name always
// means a finished file; a failed run leaves its flushed .part files for inspection.
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "sigran/io/progress.hpp"
#include "sigran/scene/scenario.hpp"

namespace sigran {

struct RunStats {
  std::uint64_t steps = 0;
  double wall_seconds = 0.0;  // the step loop only (set-up excluded)
  double particle_steps_per_second = 0.0;
  int threads = 1;
};

class RunOutput {
 public:
  // Creates the directory and writes scenario.toml. Refuses (ConfigError) a directory that exists and
  // is not empty unless `force`, so that earlier results are never overwritten by accident.
  RunOutput(const Scenario& sc, bool force);
  ~RunOutput();
  RunOutput(const RunOutput&) = delete;
  RunOutput& operator=(const RunOutput&) = delete;

  void write_series(const Simulation& sim);
  void write_trajectory(const Simulation& sim);
  void flush();
  // Writes final_particles.csv and summary.json and gives every file its final name.
  void finish(const Scenario& sc, const RunStats& stats);

  const std::filesystem::path& directory() const { return dir_; }

 private:
  struct File {
    std::FILE* handle = nullptr;
    std::filesystem::path part, final;
  };
  File open(const std::string& name);
  void write(File& f);  // writes and clears row_
  void complete(File& f);

  std::filesystem::path dir_;
  File series_, trajectory_;
  std::vector<std::size_t> tracked_;          // particle indices, resolved at load
  std::vector<std::string> tracked_names_;
  fmt::memory_buffer row_;                    // reused: writing a row allocates nothing once warm
};

// Runs the scenario to its duration, writing rows as it goes; `progress` may be null (quiet).
RunStats run_scenario(Scenario& sc, RunOutput& out, Progress* progress);

}  // namespace sigran
