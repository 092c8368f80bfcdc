// The spatial sort (Simulation::sort_spatially, both orders) changes where particles sit in memory, not
// the physics: a shaken, polydisperse box with walls, gravity, friction, rolling resistance and contact
// history, run once as it is and once renumbered midway, ends in the same state (up to the renumbering)
// within the rounding that the changed order of the force sums brings, and keeps the same energy books.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "sigran/core/binary_io.hpp"
#include "sigran/io/simulation_checkpoint.hpp"
#include "support/box_scene.hpp"

using namespace sigran;


namespace {
void renumbered_run_ends_in_the_same_state(Simulation::SpatialOrder order) {
  Simulation plain = test::settling_box();
  plain.run(12000);  // contacts formed, histories loaded, the gas settling onto the floor
  Simulation sorted = plain;
  const std::vector<std::int32_t> new_of_old = sorted.sort_spatially(order);
  ASSERT_EQ(new_of_old.size(), plain.particles.size());
  std::size_t moved = 0;
  for (std::size_t i = 0; i < new_of_old.size(); ++i) moved += new_of_old[i] != static_cast<std::int32_t>(i);
  EXPECT_GT(moved, new_of_old.size() / 2);  // the random gas was far from the grid's order

  plain.run(1000);
  sorted.run(1000);
  double max_dx = 0.0, max_dv = 0.0, v_scale = 0.0;
  for (std::size_t i = 0; i < new_of_old.size(); ++i) {
    const std::size_t k = static_cast<std::size_t>(new_of_old[i]);
    max_dx = std::max(max_dx, norm(plain.particles.position[i] - sorted.particles.position[k]));
    max_dv = std::max(max_dv, norm(plain.particles.velocity[i] - sorted.particles.velocity[k]));
    v_scale = std::max(v_scale, norm(plain.particles.velocity[i]));
    EXPECT_EQ(plain.particles.radius[i], sorted.particles.radius[k]);
  }
  // Summation order alone: double rounding (1e-16) grown over 1000 steps of a dense, frictional contact
  // network stays many orders below a nanometre (1e-9 of a 1 mm bead) and 1e-9 of the speeds.
  EXPECT_LT(max_dx, 1e-12) << "m";
  EXPECT_LT(max_dv, 1e-9 * v_scale) << "m/s";
  std::printf("%zu particles, %zu contacts, max |dx| %.2e m, max |dv| %.2e m/s of %.2e\n",
              plain.particles.size(), plain.contact_count(), max_dx, max_dv, v_scale);
  EXPECT_GT(plain.contact_count(), plain.particles.size());  // a settling bed, not a gas
  EXPECT_EQ(plain.contact_count(), sorted.contact_count());
  const EnergyBooks a = plain.energy_report().books;
  const EnergyBooks b = sorted.energy_report().books;
  EXPECT_NEAR(a.sliding, b.sliding, 1e-9 * std::fabs(a.sliding));
  EXPECT_NEAR(a.damping, b.damping, 1e-9 * std::fabs(a.damping));
  EXPECT_NEAR(a.rolling, b.rolling, 1e-9 * std::fabs(a.rolling) + 1e-30);
}
}  // namespace

TEST(SpatialSort, RenumberedRunEndsInTheSameState) { renumbered_run_ends_in_the_same_state(Simulation::SpatialOrder::Grid); }

TEST(SpatialSort, FineOrderRunEndsInTheSameState) { renumbered_run_ends_in_the_same_state(Simulation::SpatialOrder::Fine); }

// The fine order is what simulation.hpp says: cells of one mean diameter plus the skin, walked with the
// particles' longest extent slowest and their shortest fastest. A bed settled in a cube is wide and low,
// so z (the shortest) must vary fastest; the walk's cell triple never decreases.
TEST(SpatialSort, FineOrderWalksTheLongestExtentSlowest) {
  Simulation sim = test::settling_box();
  sim.run(12000);
  sim.sort_spatially(Simulation::SpatialOrder::Fine);
  const Particles& p = sim.particles;
  Vec3 lo = p.position[0], hi = p.position[0];
  double diameters = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p.position[i][k]), hi[k] = std::max(hi[k], p.position[i][k]);
    diameters += 2.0 * p.radius[i];
  }
  const double cell = diameters / static_cast<double>(p.size()) + sim.skin;
  const int slow = hi[0] - lo[0] >= hi[1] - lo[1] ? 0 : 1, mid = 1 - slow;
  ASSERT_LT(hi[2] - lo[2], std::min(hi[0] - lo[0], hi[1] - lo[1])) << "the settled bed should be lower than wide";
  auto cells = [&](std::size_t i) {
    auto c = [&](int k) { return static_cast<long>(std::floor((p.position[i][k] - lo[k]) / cell)); };
    return std::array<long, 3>{c(slow), c(mid), c(2)};
  };
  std::size_t slow_steps = 0;
  for (std::size_t i = 1; i < p.size(); ++i) {
    ASSERT_LE(cells(i - 1), cells(i)) << "particle " << i;
    slow_steps += cells(i - 1)[0] != cells(i)[0];
  }
  // Several cells along the slowest axis, each entered once.
  EXPECT_EQ(static_cast<long>(slow_steps), cells(p.size() - 1)[0] - cells(0)[0]);
  EXPECT_GT(slow_steps, 4u);
}

// The axes are ranked by extent, not taken in x, y, z order: a lattice long in z, middling in y and short
// in x, numbered x fastest, comes out z slowest and x fastest, each lattice site its own cell.
TEST(SpatialSort, FineOrderRanksTheAxesByExtent) {
  Simulation sim;
  sim.pairs = PairTable({test::glass()});
  sim.domain.lo = {-0.01, -0.01, -0.01};
  sim.domain.hi = {0.05, 0.05, 0.05};
  const int nx = 3, ny = 5, nz = 9;
  const double spacing = 2e-3, radius = 0.4e-3;  // cells of 0.8 mm + skin 0.32 mm: one site each
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) sim.particles.add({i * spacing, j * spacing, k * spacing}, {}, {}, radius, 2450.0, 0);
  sim.initialise();
  sim.sort_spatially(Simulation::SpatialOrder::Fine);
  for (std::size_t n = 0; n < sim.particles.size(); ++n) {
    const Vec3& x = sim.particles.position[n];
    const auto site = static_cast<std::size_t>(std::lround(x.x / spacing) + nx * (std::lround(x.y / spacing) + ny * std::lround(x.z / spacing)));
    ASSERT_EQ(site, n) << "at " << x.x << ", " << x.y << ", " << x.z;
  }
}

// A simulation read from a checkpoint sorts exactly as the one it was saved from (a resumed series sorts
// its prepared sample at the start of each test): the order comes from the positions, not from scratch
// that a checkpoint does not keep.
TEST(SpatialSort, LoadedSimulationSortsAsTheSavedOne) {
  for (const Simulation::SpatialOrder order : {Simulation::SpatialOrder::Grid, Simulation::SpatialOrder::Fine}) {
    Simulation original = test::settling_box();
    original.run(2000);
    BinaryWriter w;
    save_simulation(original, w);
    const std::string bytes = w.take();
    BinaryReader in(bytes, "checkpoint");
    Simulation loaded;
    load_simulation(loaded, in);
    const std::vector<std::int32_t> a = original.sort_spatially(order);
    const std::vector<std::int32_t> b = loaded.sort_spatially(order);
    EXPECT_EQ(a, b);
    original.run(200);
    loaded.run(200);
    ASSERT_EQ(original.particles.size(), loaded.particles.size());
    for (std::size_t i = 0; i < original.particles.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        ASSERT_EQ(original.particles.position[i][k], loaded.particles.position[i][k]) << i;
        ASSERT_EQ(original.particles.velocity[i][k], loaded.particles.velocity[i][k]) << i;
      }
    }
  }
}
