// Simulation::run_while() (through its private advance()) leaves a step's closing half kick to the next
// step's opening pass, which adds the same two half kicks in the same order, and with several threads
// the merge of the force blocks' spill with it: a run of advanced steps must end in exactly the bytes of
// the same run of step() calls, nothing may read the state while a kick is pending, and run_while's
// caller never sees a pending kick.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cstring>
#include <stdexcept>

#include "sigran/core/binary_io.hpp"
#include "sigran/io/simulation_checkpoint.hpp"
#include "support/box_scene.hpp"

using namespace sigran;

namespace sigran {
struct SimulationTestAccess {
  static void advance(Simulation& s) { s.advance(); }
  static void complete_step(Simulation& s) { s.complete_step(); }
  static bool kick_pending(const Simulation& s) { return s.kick_pending(); }
};
}  // namespace sigran

namespace {
using Access = SimulationTestAccess;

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

void same_bytes_as_complete_steps(int threads) {
#ifdef _OPENMP
  const int previous = omp_get_max_threads();
  omp_set_num_threads(threads);  // the team is fixed at the first step (initialise)
#endif
  Simulation stepped = test::settling_box();
  Simulation advanced = test::settling_box();
  stepped.step();
  advanced.step();
#ifdef _OPENMP
  omp_set_num_threads(previous);
  ASSERT_EQ(stepped.team(), threads);
  ASSERT_EQ(advanced.team(), threads);
#endif
  // Through settling (list builds, contacts forming and opening); completed at irregular points, as
  // the drivers do when they read the state.
  for (int chunk = 0; chunk < 8; ++chunk) {
    const int steps = 600 + 97 * chunk;
    for (int s = 0; s < steps; ++s) stepped.step();
    for (int s = 0; s < steps; ++s) Access::advance(advanced);
    EXPECT_TRUE(Access::kick_pending(advanced));
    Access::complete_step(advanced);
    EXPECT_FALSE(Access::kick_pending(advanced));
    ASSERT_TRUE(same_bytes(stepped.particles.position, advanced.particles.position)) << stepped.step_count();
    ASSERT_TRUE(same_bytes(stepped.particles.velocity, advanced.particles.velocity)) << stepped.step_count();
    ASSERT_TRUE(same_bytes(stepped.particles.angular_velocity, advanced.particles.angular_velocity));
    ASSERT_TRUE(same_bytes(stepped.particles.force, advanced.particles.force));
    // The spill's shares of the energy dissipated at each particle arrive with its force.
    ASSERT_TRUE(same_bytes(stepped.particles.dissipated_sliding, advanced.particles.dissipated_sliding));
    ASSERT_TRUE(same_bytes(stepped.particles.dissipated_rolling, advanced.particles.dissipated_rolling));
  }
  const EnergyBooks a = stepped.energy_report().books, b = advanced.energy_report().books;
  EXPECT_EQ(a.damping, b.damping);
  EXPECT_EQ(a.sliding, b.sliding);
  EXPECT_EQ(a.rolling, b.rolling);
  EXPECT_EQ(a.gravity_work, b.gravity_work);
  EXPECT_GT(stepped.list_builds(), 1u);
  EXPECT_GT(stepped.contact_count(), stepped.particles.size() / 2);  // a settling bed, not a gas
  // run() is advance() with the last kick completed: again the same bytes.
  stepped.run(250);
  for (int s = 0; s < 250; ++s) advanced.step();
  EXPECT_FALSE(Access::kick_pending(stepped));
  EXPECT_TRUE(same_bytes(stepped.particles.velocity, advanced.particles.velocity));
  EXPECT_TRUE(same_bytes(stepped.particles.force, advanced.particles.force));
}

}  // namespace

TEST(DeferredKick, SameBytesAsCompleteSteps) { same_bytes_as_complete_steps(1); }

// Two force blocks: the spill that the lower block leaves on the upper one's particles is merged at the
// next kick (advance) or at once (step); the bytes must not tell which.
TEST(DeferredKick, SameBytesAsCompleteStepsTwoThreads) { same_bytes_as_complete_steps(2); }

TEST(DeferredKick, StateIsNotReadWhileAKickIsPending) {
  Simulation sim = test::settling_box();
  Access::advance(sim);
  EXPECT_THROW((void)sim.energy_state(), std::logic_error);
  EXPECT_THROW((void)sim.energy_report(), std::logic_error);
  BinaryWriter out;
  EXPECT_THROW(save_simulation(sim, out), std::logic_error);
  Access::complete_step(sim);
  EXPECT_NO_THROW((void)sim.energy_state());
  EXPECT_NO_THROW(save_simulation(sim, out));
}

// run_while: the bytes of step() whatever its callback stops at, a pending kick within the callback (the
// state refuses to be read there) and none after it, and the count of the steps it ran.
TEST(DeferredKick, RunWhileStopsWhereItsCallbackSaysAndLeavesNoHalfStep) {
  Simulation stepped = test::settling_box();
  Simulation run = test::settling_box();
  std::uint64_t total = 0;
  bool refused_inside = true;
  for (int chunk = 0; chunk < 6; ++chunk) {
    const std::uint64_t stop_after = 150 + 61 * static_cast<std::uint64_t>(chunk);
    std::uint64_t seen = 0;
    const std::uint64_t ran = run.run_while(100000, [&](const Simulation::StepView& v) {
      ++seen;
      EXPECT_EQ(v.step, run.step_count());
      if (seen == 3) {
        try {
          (void)run.energy_state();
          refused_inside = false;
        } catch (const std::logic_error&) {
        }
      }
      return seen < stop_after;
    });
    EXPECT_EQ(ran, stop_after);
    EXPECT_FALSE(Access::kick_pending(run));
    for (std::uint64_t s = 0; s < stop_after; ++s) stepped.step();
    total += ran;
  }
  EXPECT_TRUE(refused_inside);
  EXPECT_EQ(run.step_count(), stepped.step_count());
  EXPECT_TRUE(same_bytes(stepped.particles.position, run.particles.position));
  EXPECT_TRUE(same_bytes(stepped.particles.velocity, run.particles.velocity));
  EXPECT_TRUE(same_bytes(stepped.particles.angular_velocity, run.particles.angular_velocity));
  EXPECT_EQ(run.run_while(0, [](const Simulation::StepView&) { return true; }), 0u);
  EXPECT_GT(total, 0u);
}
