// The TOML configuration of a direct shear test series (schema: examples/README.md, "Direct shear
// configurations"): the DirectShearSpec, the normal stresses, threads and the run directory. Every
// refusal is a ConfigError with one line "FILE:LINE: key 'a.b': reason", as for scenario files.
#pragma once

#include <toml++/toml.h>

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sigran/io/toml_reader.hpp"
#include "sigran/scene/scenario.hpp"
#include "sigran/shear/direct_shear.hpp"

namespace sigran {

struct ShearSeriesConfig {
  std::string file, name;              // as given (for messages); stem of the file name
  std::vector<std::string> overrides;  // "key.path=value", as given
  // The file after the overrides: what the run directory records. Only the keys given (in the file or
  // by --set); absent keys take DirectShearSpec's defaults, so rereading it with the same build
  // reproduces the spec.
  toml::table resolved;
  DirectShearSpec spec;
  std::string kind = "direct_shear";    // test.kind: "direct_shear", "oedometer" or "triaxial"
  std::vector<double> normal_stresses;  // Pa, in the order given (direct shear)
  std::vector<double> oedometer_stresses;  // Pa, the oedometer's load path in order
  // The triaxial test's (lab/triaxial.hpp, TriaxialSpec): sigma_3 (Pa), the final axial strain, the axial
  // strain between rows; several confining stresses make a series with its envelope (ascending).
  double triaxial_confining_stress = 100e3, triaxial_axial_strain = 0.15, triaxial_record_interval = 1e-3;
  std::vector<double> triaxial_confining_stresses;  // Pa: triaxial.confining_stress, a stress or a list
  std::string output_directory;         // "runs/<stem>" unless given
  int threads = 0;                      // 0: OpenMP's default
  int replicates = 1;                   // samples from seeds seed, seed + 1, ...: one series each
  int jobs = 0;                         // replicate processes at a time; 0: one per core
  std::string description;              // free text: the scalings used, written into the results
};

// Parses, applies the overrides (the same "key.path=value" syntax as scenario files, checked against
// this schema), validates. `file` is used only for messages and the default run directory.
ShearSeriesConfig parse_shear_config(std::string_view text, const std::string& file,
                                     const std::vector<std::string>& overrides = {});
ShearSeriesConfig load_shear_config(const std::string& path, const std::vector<std::string>& overrides = {});

// The sections and keys of the schema, as apply_overrides takes them.
std::span<const OverrideSection> shear_config_schema();

// A prepared sample can start the tests of another configuration when what made it is the same: the
// sections [box], [grain], [wall], [sample] and [contact] of the two resolved configurations. Returns ""
// when they agree, else the first key that differs with both values ("key 'box.width': 0.01 there, 0.02
// here"; "absent" for a missing one).
std::string prepared_sample_mismatch(const toml::table& here, const toml::table& there);

}  // namespace sigran
