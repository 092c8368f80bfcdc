// The benchmark scene "dense_bed": a settled packing of glass beads with the seed paper's size
// distribution (Table 1, by mass, 0.5-2 mm) and material (E 6.89e10 Pa, G 2.96e10 Pa, nu 0.21,
// 2450 kg/m^3; mu 0.2, mu_r 5e-6 m, beta 1; steel walls, mu 0.3) in a closed box under gravity.
// Prepared once (poured soft, then stiffened to real glass) and cached as CSV, because preparing costs
// minutes and the timed part must start from the same state every time. The same CSV feeds LIGGGHTS
// (bench/compare_liggghts.py), so both codes start from identical positions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "sigran/solver/simulation.hpp"

namespace sigran::bench {

struct BedSpec {
  std::size_t count = 20000;
  std::uint64_t seed = 1;
  double pour_youngs = 1e6;  // Pa, the softened glass the bed is poured with
};

// A packing as stored: the inner box [0, box] (m), and per bead its centre, radius and (optionally,
// all zero when the file has no such columns) velocity and angular velocity.
struct Bed {
  Vec3 box;
  std::vector<Vec3> position, velocity, angular_velocity;
  std::vector<double> radius;
};

// The contact parameters of a bed's simulation. `paper`: the seed's (G given, beta = 1). `liggghts`:
// what LIGGGHTS's `hertz` / `tangential history` can express: G from E and nu, damping from a restitution
// coefficient through LIGGGHTS's mapping (DampingModel::RestitutionLiggghts).
struct BedPhysics {
  double shear_modulus = 2.96e10;  // Pa; 0: E / (2 (1 + nu))
  bool restitution_liggghts = false;
  double restitution = 0.16;       // when restitution_liggghts
  double rolling_friction = 5e-6;  // m
  static BedPhysics paper() { return {}; }
  static BedPhysics liggghts(double restitution) { return {0.0, true, restitution, 5e-6}; }
};

// The box's inner width (m) for `count` beads: about 1.5 x as wide as the settled bed is high.
double bed_width(std::size_t count);

// Reads a bed CSV: an optional first line "# box LX LY LZ" (m; without it the box is bed_width(count)
// square and 2 mm above the highest bead), a header, then x,y,z,radius[,vx,vy,vz,wx,wy,wz] per bead.
// Throws std::runtime_error naming the file and line on a malformed file.
Bed read_bed(const std::string& path);
// Writes it (17 significant digits, so that a reader gets the same doubles), atomically.
void write_bed(const Bed& bed, const std::string& path, bool with_velocities);

// The bed in its closed steel box under gravity, at real glass stiffness, not yet initialised.
Simulation bed_simulation(const Bed& bed, const BedPhysics& physics);

// A simulation of the settled bed at real stiffness (paper physics). Reads `cache` if it exists, else
// prepares it and writes it; progress goes to stderr.
Simulation dense_bed(const BedSpec& spec, const std::string& cache);
// The same bed as data (prepared and cached as above when `cache` does not exist).
Bed dense_bed_data(const BedSpec& spec, const std::string& cache);

}  // namespace sigran::bench
