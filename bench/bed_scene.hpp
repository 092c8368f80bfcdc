// The benchmark scene "dense_bed": a settled packing of glass beads with the seed paper's size
// distribution (Table 1, by mass, 0.5-2 mm) and material (E 6.89e10 Pa, G 2.96e10 Pa, nu 0.21,
// 2450 kg/m^3; mu 0.2, mu_r 5e-6 m, beta 1; steel walls, mu 0.3) in a closed square box under gravity.
// Prepared once (poured soft, then stiffened to real glass) and cached as CSV, because preparing costs
// minutes and the timed part must start from the same state every time.
#pragma once

#include <cstddef>
#include <string>

#include "sigran/solver/simulation.hpp"

namespace sigran::bench {

struct BedSpec {
  std::size_t count = 20000;
  std::uint64_t seed = 1;
  double pour_youngs = 1e6;  // Pa, the softened glass the bed is poured with
};

// The box's inner width (m) for `count` beads: about 1.5 x as wide as the settled bed is high.
double bed_width(std::size_t count);

// A simulation of the settled bed at real stiffness, at rest, contact history rebuilt by a short
// relaxation. Reads `cache` if it exists (CSV: x, y, z, radius per bead), else prepares it and writes it;
// progress goes to stderr.
Simulation dense_bed(const BedSpec& spec, const std::string& cache);

}  // namespace sigran::bench
