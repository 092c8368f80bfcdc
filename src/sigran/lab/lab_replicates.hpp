// Replicates of a lab test (the oedometer, a triaxial test or series): the same configuration with
// samples from N seeds, each run by a child process of the program into replicate_<k>/ (the direct
// shear's replicate runner, shear/replicates.hpp), then each test's numbers as mean and standard
// deviation over the samples, read back from the replicates' own records.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "sigran/analysis/replicate_statistics.hpp"
#include "sigran/lab/triaxial.hpp"
#include "sigran/shear/replicates.hpp"

namespace sigran {

struct LabReplicatesRequest {
  ReplicateRequest run;          // directory, config, seeds, jobs, flags (normal_stresses unused)
  std::string kind;              // "oedometer" or "triaxial"
  std::vector<double> stresses;  // Pa: the triaxial test's confining stresses (one: a single test)
};

// A number over the replicates, with each replicate's value (NaN where a replicate has none).
struct ReplicateValue {
  std::string name;     // e.g. "phi_peak_deg"
  double stress = 0.0;  // Pa: the test's (sigma_3; 0 for the oedometer's path as a whole)
  Spread spread;
  std::vector<double> values;  // replicate 1, 2, ...
};

struct LabReplicatesOutcome {
  std::vector<ReplicateValue> values;
  // A triaxial series: the envelopes over every replicate's points together (with standard errors),
  // and the spread of the replicates' own envelope angles.
  TriaxialEnvelope peak, final;
  Spread peak_angle_deg, final_angle_deg;
};

// Reduces replicate_1 .. replicate_N of request.run.directory (every one complete): writes
// replicates.csv (a row per number: name, stress, mean, sd, n, each replicate's value) and replicates.md.
LabReplicatesOutcome summarise_lab_replicates(const LabReplicatesRequest& request);

// Runs (or, with resume, continues) the replicates, then summarises them. Throws as run_replicates does.
LabReplicatesOutcome run_lab_replicates(const LabReplicatesRequest& request, std::ostream& log);

}  // namespace sigran
