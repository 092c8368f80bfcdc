// Simulation::advance() leaves a step's closing half kick to the next step's opening pass, which adds
// the same two half kicks in the same order, and with several threads the merge of the force blocks'
// spill with it: a run of advance() calls must end in exactly the bytes of the same run of step() calls,
// and nothing may read the state while a kick is pending.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cstring>
#include <stdexcept>

#include "sigran/io/binary_io.hpp"
#include "support/box_scene.hpp"

using namespace sigran;

namespace {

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
    for (int s = 0; s < steps; ++s) advanced.advance();
    EXPECT_TRUE(advanced.kick_pending());
    advanced.complete_step();
    EXPECT_FALSE(advanced.kick_pending());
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
  EXPECT_FALSE(stepped.kick_pending());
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
  sim.advance();
  EXPECT_THROW((void)sim.energy_state(), std::logic_error);
  EXPECT_THROW((void)sim.energy_report(), std::logic_error);
  BinaryWriter out;
  EXPECT_THROW(sim.save(out), std::logic_error);
  sim.complete_step();
  EXPECT_NO_THROW((void)sim.energy_state());
  EXPECT_NO_THROW(sim.save(out));
}
