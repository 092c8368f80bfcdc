// Test scenes shared by the energy, determinism, deposition, spatial-sort and inner-list tests: a closed box of six walls
// (normals inward, faces overlapping at the edges so there are no gaps) filled with random polydisperse
// spheres. Kept in one place so each test states only what it varies.
#pragma once

#include <random>

#include "sigran/core/generate.hpp"
#include "sigran/geometry/box.hpp"
#include "sigran/solver/simulation.hpp"

namespace sigran::test {

inline Material glass(double youngs = 6.89e10) {
  Material m{"glass", youngs, 0.0, 0.21, 2450.0};
  m.shear_modulus = youngs == 6.89e10 ? 2.96e10 : youngs / (2 * 1.21);
  return m;
}
inline Material steel(double youngs = 2.0e11) { return {"steel", youngs, 0.0, 0.3, 7850.0}; }

// Six walls of a cube [0, L]^3, 1 mm thick (material index `mat`); the top one is walls[5].
inline void add_box(Simulation& sim, double length, int mat) {
  for (Wall& w : box_walls({0, 0, 0}, {length, length, length}, mat, 1e-3, true)) sim.walls.push_back(w);
  sim.domain.lo = {-2e-3, -2e-3, -2e-3};
  sim.domain.hi = {length + 2e-3, length + 2e-3, length + 2e-3};
}

// Fills [lo, hi] with `count` spheres of radius in [r_min, r_max] and random velocities of scale `speed`.
inline void add_gas(Simulation& sim, Vec3 lo, Vec3 hi, std::size_t count, double r_min, double r_max,
                    double speed, std::uint64_t seed, int mat = 0) {
  PlacementRequest req;
  req.lo = lo;
  req.hi = hi;
  req.count = count;
  req.radius_min = r_min;
  req.radius_max = r_max;
  req.seed = seed;
  const Placement pl = place_spheres(req);
  std::mt19937_64 rng(seed + 1);
  std::normal_distribution<double> gauss(0.0, speed);
  const double density = sim.pairs.material(mat).density;
  for (std::size_t i = 0; i < pl.position.size(); ++i)
    sim.particles.add(pl.position[i], {gauss(rng), gauss(rng), gauss(rng)},
                      {gauss(rng) / r_max, gauss(rng) / r_max, gauss(rng) / r_max}, pl.radius[i], density, mat);
}

// A shaken, polydisperse box settling under strong gravity (a bed forms within some thousand steps):
// walls, friction, rolling resistance, contact history, many list builds. For tests of what must not
// change the physics (the spatial sort, the inner list).
inline Simulation settling_box() {
  Simulation sim;
  sim.pairs = PairTable({glass(5e7), steel(2e8)});
  PairInput grains;
  grains.sliding_friction = 0.3;
  grains.rolling_friction = 1e-5;
  grains.damping_ratio = 0.3;
  sim.set_pair(0, 0, grains);
  sim.set_pair(0, 1, grains);
  sim.gravity = {0, 0, -100.0};  // m/s^2
  add_box(sim, 0.012, 1);
  add_gas(sim, {0, 0, 0}, {0.012, 0.012, 0.005}, 900, 0.25e-3, 0.6e-3, 0.05, 11);  // about 0.4 solid
  return sim;
}

}  // namespace sigran::test
