// The spatial sort (Simulation::sort_spatially) changes where particles sit in memory, not the physics:
// a shaken, polydisperse box with walls, gravity, friction, rolling resistance and contact history, run
// once as it is and once renumbered midway, ends in the same state (up to the renumbering) within the
// rounding that the changed order of the force sums brings, and keeps the same energy books.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "sigran/io/binary_io.hpp"
#include "support/box_scene.hpp"

using namespace sigran;


TEST(SpatialSort, RenumberedRunEndsInTheSameState) {
  Simulation plain = test::settling_box();
  plain.run(12000);  // contacts formed, histories loaded, the gas settling onto the floor
  Simulation sorted = plain;
  const std::vector<std::int32_t> new_of_old = sorted.sort_spatially();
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

// A simulation read from a checkpoint sorts exactly as the one it was saved from (a resumed series sorts
// its prepared sample at the start of each test): the order comes from the positions, not from scratch
// that a checkpoint does not keep.
TEST(SpatialSort, LoadedSimulationSortsAsTheSavedOne) {
  Simulation original = test::settling_box();
  original.run(2000);
  BinaryWriter w;
  original.save(w);
  const std::string bytes = w.take();
  BinaryReader in(bytes, "checkpoint");
  Simulation loaded;
  loaded.load(in);
  const std::vector<std::int32_t> a = original.sort_spatially();
  const std::vector<std::int32_t> b = loaded.sort_spatially();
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
