// The inner list (ForceEngineOptions::inner_list) and the adaptive skin (ForceEngineOptions::adaptive_skin)
// only shorten what the force loop scans: the same touching pairs are met in the same order, so a run with
// them and one scanning the whole fixed-skin list must end in the same bytes, through settling (the inner
// list filtered again and again as the grains move, switched off while they fly, back once they rest; the
// skin shrunk and grown with the motion) and through rebuilds of the skin list.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "support/box_scene.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace sigran;

namespace {

Simulation settling_box(bool inner) {
  Simulation sim = test::settling_box();
  sim.engine_options.inner_list = inner;
  sim.engine_options.adaptive_skin = false;  // the inner list is used only while the skin is the largest
  return sim;
}

bool same_bytes(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

}  // namespace

TEST(InnerList, SameBytesAsTheSkinList) {
  Simulation with = settling_box(true);
  Simulation without = settling_box(false);
  for (int chunk = 0; chunk < 14; ++chunk) {
    with.run(1000);
    without.run(1000);
    ASSERT_TRUE(same_bytes(with.particles.position, without.particles.position)) << "after " << with.step_count();
    ASSERT_TRUE(same_bytes(with.particles.velocity, without.particles.velocity)) << "after " << with.step_count();
    ASSERT_TRUE(same_bytes(with.particles.angular_velocity, without.particles.angular_velocity));
    ASSERT_EQ(with.contact_count(), without.contact_count());
  }
  const EnergyBooks a = with.energy_report().books, b = without.energy_report().books;
  EXPECT_EQ(a.damping, b.damping);
  EXPECT_EQ(a.sliding, b.sliding);
  EXPECT_EQ(a.rolling, b.rolling);
  EXPECT_EQ(without.inner_list_filters(), 0u);
  // The inner list was really used, and filtered again many times as the grains moved.
  EXPECT_GT(with.inner_list_filters(), 10u);
  EXPECT_GT(with.list_builds(), 5u);
  EXPECT_GT(with.contact_count(), with.particles.size());  // a settling bed, not a gas
  std::printf("%zu particles, %zu contacts, %llu skin-list builds, %llu inner filters\n", with.particles.size(),
              with.contact_count(), static_cast<unsigned long long>(with.list_builds()),
              static_cast<unsigned long long>(with.inner_list_filters()));
}

TEST(InnerList, NegativeFractionRefused) {
  Simulation sim = test::settling_box();
  sim.engine_options.inner_skin_fraction = -0.1;  // would drop touching pairs from the scan
  EXPECT_THROW(sim.initialise(), std::invalid_argument);
}

// Particles appended without initialise() again: the next step initialises (their lists, the reference
// positions) instead of reading past the end of the per-particle state.
TEST(SimulationLists, StepAfterAppendingInitialisesAgain) {
  Simulation sim = test::settling_box();
  sim.run(200);
  const std::size_t n = sim.particles.size();
  sim.particles.add({0.006, 0.006, 0.0105}, {}, {}, 0.3e-3, sim.pairs.material(0).density, 0);
  sim.run(200);
  EXPECT_EQ(sim.particles.size(), n + 1);
  EXPECT_EQ(sim.lost_particles(), 0u);
  EXPECT_LT(sim.particles.position[n].z, 0.0105);  // it falls
}

// The scan's two walks (rows, entries with a row index each) meet the same pairs in the same order:
// through settling (a gas at first, where the automatic choice walks entries; a bed at the end, rows).
TEST(ScanWalk, RowsAndEntriesGiveTheSameBytes) {
  Simulation rows = test::settling_box(), entries = test::settling_box(), automatic = test::settling_box();
  rows.engine_options.scan_walk = ForceEngineOptions::ScanWalk::Rows;
  entries.engine_options.scan_walk = ForceEngineOptions::ScanWalk::Entries;
  for (int chunk = 0; chunk < 14; ++chunk) {
    rows.run(1000);
    entries.run(1000);
    automatic.run(1000);
    ASSERT_TRUE(same_bytes(rows.particles.position, entries.particles.position)) << rows.step_count();
    ASSERT_TRUE(same_bytes(rows.particles.velocity, entries.particles.velocity)) << rows.step_count();
    ASSERT_TRUE(same_bytes(rows.particles.angular_velocity, entries.particles.angular_velocity));
    ASSERT_TRUE(same_bytes(rows.particles.velocity, automatic.particles.velocity)) << rows.step_count();
  }
  EXPECT_EQ(rows.energy_report().books.damping, entries.energy_report().books.damping);
  EXPECT_EQ(rows.energy_report().books.sliding, entries.energy_report().books.sliding);
  EXPECT_GT(rows.list_builds(), 3u);
  EXPECT_GT(rows.contact_count(), rows.particles.size());  // a settled bed at the end
}

// Prefetching the partners' data (ForceEngineOptions::prefetch_partners) only asks the memory for lines
// early, and the batches it goes with (256 contacts, not 128) only cut the same scan elsewhere: on or off,
// the same bytes through settling, books included (more than 512 pair contacts at the end: more than one
// batch of either size).
TEST(Prefetch, OnAndOffGiveTheSameBytes) {
  Simulation on = test::settling_box(), off = test::settling_box();
  on.engine_options.prefetch_partners = ForceEngineOptions::Prefetch::On;
  off.engine_options.prefetch_partners = ForceEngineOptions::Prefetch::Off;
  for (int chunk = 0; chunk < 14; ++chunk) {
    on.run(1000);
    off.run(1000);
    ASSERT_TRUE(same_bytes(on.particles.position, off.particles.position)) << on.step_count();
    ASSERT_TRUE(same_bytes(on.particles.velocity, off.particles.velocity)) << on.step_count();
    ASSERT_TRUE(same_bytes(on.particles.angular_velocity, off.particles.angular_velocity));
  }
  EXPECT_EQ(on.energy_report().books.damping, off.energy_report().books.damping);
  EXPECT_EQ(on.energy_report().books.sliding, off.energy_report().books.sliding);
  EXPECT_GT(on.contact_count(), on.particles.size());  // a settled bed at the end
  EXPECT_GT(on.neighbors().contacts.size(), 2u * 256u);
}

// With one thread (as ctest runs it, and forced here): with several, the force blocks are balanced on the
// lists at each rebuild, so the order of their sums follows the rebuilds and the last bits may differ.
TEST(AdaptiveSkin, SameBytesAsTheFixedSkin) {
#ifdef _OPENMP
  const int previous = omp_get_max_threads();
  omp_set_num_threads(1);
#endif
  Simulation adaptive = test::settling_box(), fixed = test::settling_box();
  // The shaken box uses its skin up every ~160 steps: a target of 50 makes the rule shrink it.
  adaptive.engine_options.skin_rebuild_steps = 50;
  fixed.engine_options.adaptive_skin = false;
  fixed.engine_options.inner_list = false;
  double smallest = 1.0, largest = 0.0;
  for (int chunk = 0; chunk < 14; ++chunk) {
    adaptive.run(1000);
    fixed.run(1000);
    ASSERT_TRUE(same_bytes(adaptive.particles.position, fixed.particles.position)) << adaptive.step_count();
    ASSERT_TRUE(same_bytes(adaptive.particles.velocity, fixed.particles.velocity)) << adaptive.step_count();
    ASSERT_TRUE(same_bytes(adaptive.particles.angular_velocity, fixed.particles.angular_velocity));
    ASSERT_EQ(adaptive.contact_count(), fixed.contact_count());
    smallest = std::min(smallest, adaptive.list_skin());
    largest = std::max(largest, adaptive.list_skin());
  }
  EXPECT_EQ(adaptive.energy_report().books.damping, fixed.energy_report().books.damping);
  EXPECT_EQ(adaptive.energy_report().books.sliding, fixed.energy_report().books.sliding);
  EXPECT_EQ(adaptive.energy_report().books.rolling, fixed.energy_report().books.rolling);
  // The skin really followed the motion: large while the grains fly, far less once they rest.
  EXPECT_EQ(fixed.list_skin(), fixed.skin);
  EXPECT_GT(largest, 0.5 * adaptive.skin);
  EXPECT_LT(smallest, 0.2 * adaptive.skin);
  EXPECT_GT(adaptive.list_builds(), fixed.list_builds());
  EXPECT_GT(adaptive.contact_count(), adaptive.particles.size());  // a settled bed at the end
  std::printf("skin %.3g m; adaptive from %.3g to %.3g m, %llu builds (fixed: %llu)\n", adaptive.skin,
              smallest, largest, static_cast<unsigned long long>(adaptive.list_builds()),
              static_cast<unsigned long long>(fixed.list_builds()));
#ifdef _OPENMP
  omp_set_num_threads(previous);
#endif
}

// Grains drifting together at one velocity v, no contact, no gravity: each rebuild after the first sees
// the largest displacement 2 v dt per step used up (twice: the rebuild test's bound on a pair), so the
// skin becomes 2 v dt skin_rebuild_steps and the lists are rebuilt every skin_rebuild_steps steps.
TEST(AdaptiveSkin, FollowsASteadyDrift) {
  Simulation sim;
  sim.pairs = PairTable({test::glass(5e7)});
  sim.domain.lo = {-0.05, -0.05, -0.05};
  sim.domain.hi = {0.05, 0.05, 0.05};
  const Vec3 v{0.03, -0.01, 0.02};  // m/s: 1.4e-7 m per step
  for (int k = 0; k < 27; ++k)
    sim.particles.add({-0.02 + 0.002 * (k % 3), 0.002 * ((k / 3) % 3), 0.002 * (k / 9)}, v, {}, 0.5e-3,
                      sim.pairs.material(0).density, 0);
  sim.engine_options.skin_rebuild_steps = 400;
  sim.initialise();
  const double expected = 2.0 * norm(v) * sim.time_step * 400.0;
  ASSERT_LT(expected, 0.5 * sim.skin);  // within the clamp
  sim.run(3000);
  EXPECT_NEAR(sim.list_skin(), expected, 1e-9 * expected);
  const std::uint64_t builds = sim.list_builds();
  sim.run(4000);
  EXPECT_NEAR(static_cast<double>(sim.list_builds() - builds), 10.0, 1.0);  // every 400 steps
}
