// Checkpoints of the engine: a simulation saved mid-run and loaded into a fresh object continues with
// the same bytes as the uninterrupted run (positions, velocities, contact history, servo memory, books,
// clocks), on one thread and on two (the team size is part of the state); a damaged state is refused.
#include <gtest/gtest.h>
#include <omp.h>

#include "sigran/geometry/box.hpp"
#include "sigran/io/simulation_checkpoint.hpp"
#include "support/box_scene.hpp"

using namespace sigran;

namespace {

// A frictional, damped, rolling gas settling in a box under gravity, its lid pushed down by a filtered
// PI force servo: every kind of state the engine carries (history, servo memory, moving wall, books).
Simulation scene() {
  Simulation sim;
  sim.pairs = PairTable({test::glass(1e7), test::steel(1e7)});
  PairInput pp;
  pp.sliding_friction = 0.3;
  pp.rolling_friction = 1e-5;
  pp.damping_ratio = 0.3;
  sim.set_pair(0, 0, pp);
  sim.set_pair(0, 1, pp);
  const double length = 0.01;
  test::add_box(sim, length, 1);
  sim.walls[5].motion = WallMotion::Controlled;
  sim.walls[5].controller = std::make_shared<ForceServo>(0.05, 1e-2, 0.5, 50.0, 1e-3);
  test::add_gas(sim, {0, 0, 0}, {length, length, length}, 600, 0.3e-3, 0.6e-3, 0.1, 3);
  sim.gravity = {0, 0, -9.81};
  return sim;
}

std::string state(const Simulation& sim) {
  BinaryWriter w;
  save_simulation(sim, w);
  return w.take();
}

void resume_equals_uninterrupted(int threads) {
  omp_set_num_threads(threads);
  Simulation a = scene();
  a.initialise();
  ASSERT_EQ(a.team(), threads);
  a.run(3000);
  const std::string saved = state(a);
  a.run(3000);

  omp_set_num_threads(1);  // the loaded simulation keeps its own team
  Simulation b;
  BinaryReader in(saved, "test state");
  load_simulation(b, in);
  EXPECT_TRUE(in.at_end());
  EXPECT_EQ(b.team(), threads);
  b.run(3000);
  EXPECT_GT(a.contact_count(), 200u);  // a dense, touching packing, not a dilute gas
  EXPECT_GT(a.list_builds(), 1u);
  EXPECT_EQ(b.step_count(), a.step_count());
  EXPECT_EQ(b.time(), a.time());
  EXPECT_EQ(b.walls[5].center.z, a.walls[5].center.z);  // the servo's lid, to the bit
  EXPECT_EQ(b.energy_report().books.sliding, a.energy_report().books.sliding);
  EXPECT_TRUE(state(b) == state(a)) << "the resumed state differs from the uninterrupted one";
}

}  // namespace

TEST(Checkpoint, ResumeEqualsUninterruptedOneThread) { resume_equals_uninterrupted(1); }
TEST(Checkpoint, ResumeEqualsUninterruptedTwoThreads) { resume_equals_uninterrupted(2); }

TEST(Checkpoint, DamagedStateIsRefused) {
  Simulation a = scene();
  a.initialise();
  a.run(10);
  const std::string saved = state(a);
  Simulation b;
  BinaryReader truncated(std::string_view(saved).substr(0, saved.size() / 2), "half.ckpt");
  EXPECT_THROW(
      {
        try {
          load_simulation(b, truncated);
        } catch (const std::runtime_error& e) {
          EXPECT_NE(std::string(e.what()).find("half.ckpt: "), std::string::npos) << e.what();
          throw;
        }
      },
      std::runtime_error);
  std::string wrong = saved;
  wrong[0] ^= 0x55;
  BinaryReader bad(wrong, "wrong.ckpt");
  EXPECT_THROW(load_simulation(b, bad), std::runtime_error);
}
