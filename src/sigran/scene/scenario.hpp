// Scenario files: a TOML description (schema in examples/README.md, SI units throughout) read into a
// configured, initialised Simulation plus what the run should write. Every refusal is a ConfigError
// with one line "FILE:LINE: key 'a.b': reason"; command-line overrides ("key.path=value") are applied
// to the parsed table first, so the resolved scenario can be written back out and rerun as it ran.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "sigran/io/toml_reader.hpp"
#include "sigran/solver/simulation.hpp"

namespace sigran {

struct OutputSpec {
  std::string directory;             // run directory ("runs/<scenario stem>" unless given)
  double interval = 0.0;             // s of simulated time between rows of series.csv
  double trajectory_interval = 0.0;  // s between rows of trajectory.csv
  std::vector<std::string> track;    // names of tracked particles
  std::vector<std::size_t> track_index;  // their particle indices, resolved once at load
};

struct Scenario {
  std::string file;  // as given, for messages
  std::string name;  // stem of the file name
  std::vector<std::string> overrides;
  toml::table resolved;  // the scenario after overrides (what scenario.toml records)
  Simulation simulation;  // initialised: time step fixed, lists built, forces at t = 0
  double duration = 0.0;  // s
  int threads = 0;        // requested OpenMP threads (0: OpenMP's default)
  OutputSpec output;
  // Names of the explicit particles, which come first in the particle store ("" when unnamed).
  std::vector<std::string> particle_names;
};

// Reads, overrides, validates and builds. `file` is used only for messages and the default run name.
Scenario parse_scenario(std::string_view text, const std::string& file,
                        const std::vector<std::string>& overrides = {});
Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});

// Applies "key.path=value" overrides: value is parsed as a TOML value (a bare word that is not valid
// TOML is taken as a string); array-of-tables entries are addressed by index ("walls.2.velocity").
// A path outside the schema, or an index past the end, is a ConfigError naming the override.
void apply_overrides(toml::table& root, const std::vector<std::string>& overrides);

// One section an override may address, and the keys it allows: a [name] table ("name.KEY") or
// [[name]] entries ("name.INDEX.KEY").
struct OverrideSection {
  std::string_view name;
  bool array = false;
  std::span<const std::string_view> keys;
};
// The same for any file format with one level of sections (the direct shear configuration uses it);
// the overload above passes the scenario schema.
void apply_overrides(toml::table& root, const std::vector<std::string>& overrides,
                     std::span<const OverrideSection> schema);

// A table as TOML that reads back to the same table: sections and keys in schema order (others after
// them), floats in shortest round-trip form, strings and keys quoted and escaped as needed, sub-tables
// as dotted keys. Arrays (of tables too) are written inline: toml++ reads back at most 256 levels of them.
std::string format_toml(const toml::table& root, std::span<const OverrideSection> schema);
// format_toml with the scenario schema.
std::string format_scenario(const toml::table& root);

// Number of steps that cover `duration` with `dt` (the last step may end just past it).
std::uint64_t steps_for(double duration, double dt);

}  // namespace sigran
