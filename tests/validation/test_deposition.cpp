// Deposition of about 5 000 polydisperse spheres under gravity in a closed box: the bed comes to rest with
// a bulk solid fraction in the published range for frictional spheres (about 0.58 to 0.64; random
// close packing 0.64, random loose packing of frictional spheres down to about 0.55-0.58), no particle
// lost. Softened glass (E = 5e6 Pa) so that it settles in about 4e4 steps (measured: rest at t = 0.24 s,
// phi = 0.623, Z = 4.9, largest overlap 1.7 % of the smaller diameter, 37 s on 2 threads). Stiffness
// barely changes the packing fraction of a gently poured bed while overlaps stay at a few per cent of d:
// a uniform compression by delta/d raises phi by about 3 delta/d x phi, and the mean overlap is a
// fraction of the largest, so the bound of 2.5 % biases phi by well under 0.02.
#include <gtest/gtest.h>

#include <cmath>

#include "sigran/measure/packing.hpp"
#include "sigran/prepare/settle.hpp"
#include "support/box_scene.hpp"

using namespace sigran;

TEST(Deposition, PolydisperseBedSettlesToPublishedSolidFraction) {
  Simulation sim;
  sim.pairs = PairTable({test::glass(5e6), test::steel(5e6)});
  PairInput grains;
  grains.sliding_friction = 0.2;       // the paper's particle-particle friction
  grains.rolling_friction = 5e-6;      // the paper's rolling friction, m
  grains.damping_ratio = 1.0;          // the paper's damping
  PairInput wall = grains;
  wall.sliding_friction = 0.3;
  sim.set_pair(0, 0, grains);
  sim.set_pair(0, 1, wall);
  const double width = 0.025;
  test::add_box(sim, width, 1);
  sim.walls[5].center.z = 0.06;   // lid above the pour
  sim.domain.hi.z = 0.065;
  // A cloud near the random-sequential-addition limit for this size range (~0.13 solid fraction): the shortest fall.
  test::add_gas(sim, {0, 0, 0.001}, {width, width, 0.055}, 5000, 0.25e-3, 1.0e-3, 0.0, 5);
  ASSERT_EQ(sim.particles.size(), 5000u);
  sim.gravity = {0, 0, -9.81};
  sim.initialise();

  // At rest: kinetic energy below 1e-6 of the potential energy released so far.
  RestCriterion rest;
  rest.min_time = 0.15;
  rest.max_time = 1.0;
  rest.check_interval = 2000;
  const SettleResult settled = settle(sim, rest);
  EXPECT_TRUE(settled.at_rest) << "not at rest at t = " << sim.time() << ": E_kin / released "
                               << settled.kinetic / settled.released;
  EXPECT_EQ(sim.lost_particles(), 0u);

  double top = 0.0, max_overlap = 0.0;
  for (std::size_t i = 0; i < sim.particles.size(); ++i) top = std::max(top, sim.particles.position[i].z);
  const PairList& pl = sim.neighbors().pairs;
  for (std::size_t i = 0; i + 1 < pl.offsets.size(); ++i)
    for (int32_t k = pl.offsets[i]; k < pl.offsets[i + 1]; ++k) {
      const int32_t j = pl.neighbors[k];
      const double dn = sim.particles.radius[i] + sim.particles.radius[j] -
                        norm(sim.particles.position[i] - sim.particles.position[j]);
      max_overlap = std::max(max_overlap, dn / (2 * std::min(sim.particles.radius[i], sim.particles.radius[j])));
    }
  // Bulk probe two largest diameters away from walls and from the free surface.
  const double margin = 4e-3;
  const double phi = solid_fraction(sim.particles, {margin, margin, margin}, {width - margin, width - margin, top - margin}, 120);
  const double z = coordination_number(sim.particles, pl, sim.domain, true);
  RecordProperty("solid_fraction", std::to_string(phi));
  RecordProperty("coordination", std::to_string(z));
  std::printf("deposition: t = %.3f s, steps %llu, bed top %.2f mm, bulk solid fraction %.4f, Z = %.2f, max overlap %.2e d\n",
              sim.time(), static_cast<unsigned long long>(sim.step_count()), top * 1e3, phi, z, max_overlap);
  EXPECT_GE(phi, 0.58);
  EXPECT_LE(phi, 0.64);
  EXPECT_LT(max_overlap, 0.025);
  EXPECT_GT(z, 4.0);  // mechanically stable frictional packings: rattler-free Z between about 4 and 6
  EXPECT_LT(z, 6.5);
}
