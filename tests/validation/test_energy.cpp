// Energy books (docs/physics.md): a closed box of spheres without friction or damping conserves total energy;
// with friction, rolling resistance, damping, gravity and a moving wall the books close against the
// work put in. Also: two runs with the same thread count are bit-identical.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "support/box_scene.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace sigran;

namespace {

Simulation gas_box(const PairInput& pp, Vec3 gravity, std::size_t count) {
  Simulation sim;
  // Soft spheres (E = 1e7 Pa): 1e5 steps then span ~0.3 s, time for thousands of collisions.
  sim.pairs = PairTable({test::glass(1e7), test::steel(1e7)});
  sim.set_pair(0, 0, pp);
  sim.set_pair(0, 1, pp);
  const double length = 0.02;
  test::add_box(sim, length, 1);
  test::add_gas(sim, {0, 0, 0}, {length, length, length}, count, 0.25e-3, 0.5e-3, 0.05, 11);
  sim.gravity = gravity;
  return sim;
}

}  // namespace

TEST(Energy, FrictionlessUndampedBoxConservesEnergy) {
  Simulation sim = gas_box(PairInput{}, {0, 0, 0}, 3000);
  ASSERT_EQ(sim.particles.size(), 3000u);
  sim.initialise();
  const double kinetic0 = sim.energy_report().initial.kinetic();
  double worst = 0.0;
  std::size_t max_contacts = 0;
  for (int block = 0; block < 100; ++block) {
    sim.run(1000);
    worst = std::max(worst, std::fabs(sim.energy_report().closure_error()));
    max_contacts = std::max(max_contacts, sim.contact_count());
  }
  EXPECT_EQ(sim.step_count(), 100000u);
  EXPECT_GT(max_contacts, 10u);  // the gas really collides
  EXPECT_EQ(sim.energy_report().books.sliding + sim.energy_report().books.damping, 0.0);
  // The bound: total energy drift below 1e-4 of the kinetic energy over 1e5 steps.
  EXPECT_LT(worst / kinetic0, 1e-4) << "worst closure " << worst << " J, E_kin0 " << kinetic0;
}

TEST(Energy, DissipativeBooksCloseAgainstWorkPutIn) {
  PairInput pp;
  pp.sliding_friction = 0.3;
  pp.rolling_friction = 2e-5;
  pp.damping_ratio = 0.3;
  Simulation sim = gas_box(pp, {0, 0, -9.81}, 2000);
  // The lid pushes down into the falling gas: boundary work goes in, gravity does work, all of it ends
  // as heat, kinetic or stored energy.
  sim.walls[5].motion = WallMotion::Velocity;
  sim.walls[5].velocity = {0, 0, -0.02};
  sim.initialise();
  sim.run(60000);
  const EnergyReport r = sim.energy_report();
  EXPECT_GT(r.books.boundary_work, 0.0);
  EXPECT_GT(r.books.gravity_work, 0.0);
  EXPECT_GT(r.books.sliding, 0.0);
  EXPECT_GT(r.books.rolling, 0.0);
  EXPECT_GT(r.books.damping, 0.0);
  EXPECT_LT(std::fabs(r.relative_closure_error()), 0.01)
      << "closure " << r.closure_error() << " J of input " << r.input() << " J";
}

// Grains poured with a speed into a running simulation (a sample's layers, sample.pour_velocity) bring
// their kinetic energy in. An elastic, frictionless pair: one sphere at rest, then a second appended on a
// collision course at 0.5 m/s; through their impact the books close to the integrator's energy error
// (about 1e-4 of the energy at 40 steps a contact, as the Python interface's test measures), where
// without the appended sphere's energy in the baseline the closure error would be minus all of it.
TEST(Energy, ParticlesAppendedMovingBringTheirKineticEnergyIn) {
  Simulation sim;
  sim.pairs = PairTable({test::glass(1e7), test::steel(1e7)});
  PairInput elastic;
  elastic.damping_ratio = 0.0;
  sim.set_pair(0, 0, elastic);
  sim.domain.lo = {-0.01, -0.01, -0.01};
  sim.domain.hi = {0.01, 0.01, 0.01};
  sim.particles.add({0, 0, 0}, {}, {}, 1e-3, 2450.0, 0);
  sim.initialise();
  sim.run(10);
  sim.particles.add({3e-3, 0, 0}, {-0.5, 0, 0}, {}, 1e-3, 2450.0, 0);
  const double brought = 0.5 * sim.particles.mass.back() * 0.25;
  sim.initialise();
  EXPECT_NEAR(sim.energy_report().now.kinetic() - sim.energy_report().initial.kinetic(), 0.0,
              1e-15 * brought);
  // Until the spheres touch, then until they part (the contact count is complete within a step).
  sim.run_while(100000, [&](const Simulation::StepView&) { return sim.contact_count() == 0; });
  ASSERT_GT(sim.contact_count(), 0u);
  sim.run_while(100000, [&](const Simulation::StepView&) { return sim.contact_count() > 0; });
  sim.run(50);
  const EnergyReport r = sim.energy_report();
  EXPECT_LT(std::fabs(r.closure_error()), 1e-3 * brought)
      << "closure " << r.closure_error() << " J of " << brought << " J brought in";
  EXPECT_NEAR(norm(sim.particles.velocity[0]), 0.5, 1e-3);  // an elastic head-on impact of equal spheres
}

namespace {
// The determinism tests' scene: a frictional, rolling, damped gas of 1500 spheres settling under gravity
// in a closed box, after `steps` steps.
Simulation settling_gas(std::uint64_t steps) {
  PairInput pp;
  pp.sliding_friction = 0.3;
  pp.rolling_friction = 2e-5;
  pp.damping_ratio = 0.2;
  Simulation sim = gas_box(pp, {0, 0, -9.81}, 1500);
  sim.initialise();
  sim.run(steps);
  return sim;
}

// Two runs of one scene whose sums ran in another order: positions within 1e-12 m (far below what a
// contact dropped or counted twice would move), the same contacts, and some of them.
void expect_same_state_to_rounding(const Simulation& a, const Simulation& b) {
  ASSERT_EQ(a.particles.size(), b.particles.size());
  double max_dx = 0.0;
  for (std::size_t i = 0; i < a.particles.size(); ++i)
    max_dx = std::max(max_dx, norm(a.particles.position[i] - b.particles.position[i]));
  EXPECT_LT(max_dx, 1e-12) << "m";
  EXPECT_EQ(a.contact_count(), b.contact_count());
  EXPECT_GT(a.contact_count(), 0u);
}
}  // namespace

TEST(Determinism, SameThreadCountSameBytes) {
  // Two threads whatever the environment says (ctest sets one): the reductions must be in a fixed order.
#ifdef _OPENMP
  const int previous = omp_get_max_threads();
  omp_set_num_threads(2);
#endif
  auto final_state = [] {
    Simulation sim = settling_gas(5000);
    std::vector<double> bytes;
    for (std::size_t i = 0; i < sim.particles.size(); ++i)
      for (const Vec3* v :
           {&sim.particles.position[i], &sim.particles.velocity[i], &sim.particles.angular_velocity[i]})
        bytes.insert(bytes.end(), {v->x, v->y, v->z});
    bytes.push_back(sim.energy_report().books.sliding);
    return bytes;
  };
  const auto a = final_state();
  const auto b = final_state();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
#ifdef _OPENMP
  omp_set_num_threads(previous);
#endif
}

TEST(Determinism, TwoThreadsAgreeWithOne) {
  // Each thread owns a block of particles with their pair rows and wall contacts (compute_forces): a
  // contact dropped or counted twice at a block's edge would show here, far above the rounding that the
  // other order of the sums brings.
#ifdef _OPENMP
  const int previous = omp_get_max_threads();
#endif
  auto run_with = [](int threads) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    return settling_gas(3000);
  };
  const Simulation one = run_with(1);
  const Simulation two = run_with(2);
#ifdef _OPENMP
  omp_set_num_threads(previous);
  EXPECT_EQ(two.team(), 2);
#endif
  expect_same_state_to_rounding(one, two);
  for (std::size_t w = 0; w < one.walls.size(); ++w)
    EXPECT_LT(norm(one.walls[w].force_from_particles - two.walls[w].force_from_particles),
              1e-9 * (norm(one.walls[w].force_from_particles) + 1e-12))
        << one.walls[w].name;
}

TEST(Determinism, TeamFixedAtInitialise) {
  // A simulation keeps the thread team it was initialised with: lowering the OpenMP thread count later
  // (a caller's omp_set_num_threads) must neither leave a per-thread buffer stale nor change the result.
#ifdef _OPENMP
  const int previous = omp_get_max_threads();
  auto final_state = [](bool change) {
    omp_set_num_threads(2);
    PairInput pp;
    pp.sliding_friction = 0.3;
    pp.damping_ratio = 0.2;
    Simulation sim = gas_box(pp, {0, 0, -9.81}, 800);
    sim.initialise();
    if (change) omp_set_num_threads(1);
    sim.run(2000);
    std::vector<double> out;
    for (const Vec3& v : sim.particles.velocity) out.insert(out.end(), {v.x, v.y, v.z});
    out.push_back(sim.energy_report().books.gravity_work);
    return out;
  };
  const auto a = final_state(false);
  const auto b = final_state(true);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  omp_set_num_threads(previous);
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

TEST(Determinism, TeamChangedBetweenSteps) {
  // set_threads() between steps (a benchmark of a 2-thread checkpoint on 1 thread): the blocks and the
  // contacts' segments are split again, nothing spilled is lost; the state agrees with the run that kept
  // its team to the rounding of the sums' order (as TwoThreadsAgreeWithOne), the contacts exactly.
#ifdef _OPENMP
  const int previous = omp_get_max_threads();
  omp_set_num_threads(2);
  Simulation kept = settling_gas(1500), changed = settling_gas(1500);
  omp_set_num_threads(previous);
  changed.set_threads(1);
  EXPECT_EQ(changed.team(), 1);
  kept.run(1500);
  changed.run(1500);
  changed.set_threads(2);  // and back
  kept.run(500);
  changed.run(500);
  expect_same_state_to_rounding(kept, changed);
  EXPECT_THROW(changed.set_threads(0), std::invalid_argument);
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}
