// Stiffness ramps (prepare/settle.hpp): a glass sphere resting on a steel floor under gravity, stiffened
// from 1e7 Pa to real glass, ends at the static Hertz overlap of the real stiffness, and the automatic
// time step follows the Rayleigh step of the new modulus.
#include <gtest/gtest.h>

#include <cmath>

#include "sigran/prepare/settle.hpp"
#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

TEST(StiffnessRamp, RestingSphereEndsAtTheStaticHertzOverlap) {
  const SingleThread one_thread;
  PairInput in;
  in.sliding_friction = 0.2;
  in.damping_ratio = 1.0;
  Simulation sim;
  set_up(sim, in, 1);
  sim.pairs.set_elastic(0, 1e7);
  const double r = 1e-3;
  sim.particles.add({0, 0, r}, {}, {}, r, 2450.0, 0);
  sim.walls.push_back(floor_wall(1));
  sim.gravity = {0, 0, -9.81};
  sim.initialise();
  sim.run(20000);  // settle at the soft stiffness

  const int stages = ramp_stiffness(sim, 0, 6.89e10, 1.3, 400);
  EXPECT_EQ(stages, 34);  // ln(6890) / ln(1.3) = 33.7
  sim.run(2000);
  EXPECT_DOUBLE_EQ(sim.pairs.material(0).youngs_modulus, 6.89e10);
  // Shear modulus re-derived from nu; the Rayleigh step and the automatic time step follow.
  const Material glass_now = sim.pairs.material(0);
  EXPECT_NEAR(glass_now.shear_modulus, 6.89e10 / (2 * 1.21), 1.0);
  EXPECT_NEAR(sim.time_step / (0.2 * rayleigh_time_step(r, glass_now)), 1.0, 1e-12);

  // Static Hertz: m g = 4/3 E* sqrt(R) dn^(3/2). Damped (beta = 1) and at rest, the overlap must match to
  // the integrator's round-off; 1e-6 leaves room for a residual oscillation of a nanometre's thousandth.
  const double m = sphere_mass(r, 2450.0);
  const double e_star = effective_youngs(glass(), steel());  // the harness's glass is the real one
  const double expected = std::pow(m * 9.81 / (4.0 / 3.0 * e_star * std::sqrt(r)), 2.0 / 3.0);
  const double overlap = r - sim.particles.position[0].z;
  EXPECT_NEAR(overlap / expected, 1.0, 1e-6) << "overlap " << overlap << " m, Hertz " << expected << " m";
  EXPECT_LT(std::fabs(sim.particles.velocity[0].z), 1e-6);
}
