// The linear spring-dashpot model against its closed forms: an elastic impact (contact time
// pi sqrt(m*/k_n), peak overlap v sqrt(m*/k_n), rebound = impact speed), the restitution of its
// no-tension dashpot, the stored energy k_n dn^2 / 2 in the books, the tangential spring k_t x slip up to
// Coulomb's limit, and the critical time step sqrt(m / k_n) that the automatic step follows.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sigran/contact/contact_law.hpp"
#include "sigran/contact/linear_spring_dashpot.hpp"
#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

namespace {

constexpr double kR = 1e-3, kRho = 2450.0, kKn = 1e5;  // m, kg/m^3, N/m

PairInput linear_pair(double beta = 0.0, double mu = 0.0) {
  PairInput in;
  in.model = ContactModel::LinearSpringDashpot;
  in.normal_stiffness = kKn;
  in.damping = DampingModel::DampingRatio;
  in.damping_ratio = beta;
  in.sliding_friction = mu;
  return in;
}

struct SphereOnWall {
  Impact impact;
  double rebound;  // rebound / impact normal speed
  double dt;
};

// A sphere falling at v onto a floor of the same linear pair; dt a fraction of pi sqrt(m / k_n).
SphereOnWall drop(const PairInput& in, double v, double dt_fraction_of_tc, Simulation* keep = nullptr) {
  const SingleThread one_thread;
  Simulation local;
  Simulation& sim = keep ? *keep : local;
  set_up(sim, in, 1);
  sim.particles.add({0, 0, kR + 1e-7}, {0, 0, -v}, {}, kR, kRho, 0);
  sim.walls.push_back(floor_wall(1));
  const double m = sphere_mass(kR, kRho);
  sim.time_step = dt_fraction_of_tc * kPi * std::sqrt(m / kKn);
  sim.initialise();
  SphereOnWall out;
  out.impact = run_impact(sim, wall_overlap);
  out.rebound = sim.particles.velocity[0].z / v;
  out.dt = sim.time_step;
  return out;
}

}  // namespace

TEST(LinearContact, ElasticImpactFollowsTheHarmonicOscillator) {
  const double m = sphere_mass(kR, kRho), v = 0.5;
  const double tc = kPi * std::sqrt(m / kKn), dn_max = v * std::sqrt(m / kKn);
  // 200 steps per contact: velocity Verlet's phase error (omega dt)^2 / 24 = 1e-5 and the interpolated
  // crossings' O(dt^2): 1e-4 relative covers both.
  const SphereOnWall r = drop(linear_pair(), v, 1.0 / 200.0);
  ASSERT_TRUE(r.impact.completed);
  std::printf("  t_c %.6e s (pred %.6e), dn_max %.6e m (pred %.6e), rebound - 1 = %+.1e\n",
              r.impact.contact_time, tc, r.impact.max_overlap, dn_max, r.rebound - 1.0);
  EXPECT_NEAR(r.impact.contact_time / tc, 1.0, 1e-4);
  EXPECT_NEAR(r.impact.max_overlap / dn_max, 1.0, 1e-4);
  EXPECT_NEAR(r.impact.max_force / (kKn * dn_max), 1.0, 1e-4);
  EXPECT_NEAR(r.rebound, 1.0, 1e-6);  // a symplectic integrator returns the speed of a linear contact
  // Linear, not Hertz: the contact time does not change with the speed (Hertz's falls as v^(-1/5)).
  const SphereOnWall fast = drop(linear_pair(), 4.0 * v, 1.0 / 200.0);
  EXPECT_NEAR(fast.impact.contact_time / r.impact.contact_time, 1.0, 1e-4);
}

TEST(LinearContact, RestitutionOfTheNoTensionDashpot) {
  for (double e : {0.9, 0.5, 0.2}) {
    const double beta = linear::damping_ratio_from_restitution(e);
    PairInput in = linear_pair();
    in.damping = DampingModel::RestitutionLiggghts;  // named mapping ignored: the linear model's own
    in.restitution = e;
    const SphereOnWall r = drop(in, 0.5, 1.0 / 400.0);
    ASSERT_TRUE(r.impact.completed);
    // The formula for a dashpot that may pull, exp(-pi beta / s), which a no-tension contact exceeds.
    const double tension_free = std::exp(-kPi * beta / std::sqrt(1.0 - beta * beta));
    std::printf("  e %.2f: beta %.5f, measured %.5f, with tension %.5f\n", e, beta, r.rebound, tension_free);
    // The clamp's zero crossing falls within a step: an error of O(omega dt) x the speed change there,
    // 1e-3 at 400 steps per period.
    EXPECT_NEAR(r.rebound, e, 2e-3);
    if (e <= 0.5) {
      EXPECT_GT(std::abs(tension_free - e), 0.05) << "the test could not tell the two dashpots apart";
    }
  }
}

TEST(LinearContact, StoredEnergyAndBooksCloseThroughAnImpact) {
  Simulation sim;
  const double m = sphere_mass(kR, kRho), v = 0.5;
  {
    const SingleThread one_thread;
    set_up(sim, linear_pair(), 1);
    sim.particles.add({0, 0, kR + 1e-7}, {0, 0, -v}, {}, kR, kRho, 0);
    sim.walls.push_back(floor_wall(1));
    sim.time_step = kPi * std::sqrt(m / kKn) / 200.0;
    sim.initialise();
    // Step to about the deepest point: a quarter period after touching.
    while (wall_overlap(sim) <= 0.0) sim.step();
    const int quarter = 50;
    for (int k = 0; k < quarter; ++k) sim.step();
    const double dn = wall_overlap(sim);
    const EnergyState e = sim.energy_state();
    EXPECT_NEAR(e.elastic_normal, 0.5 * kKn * dn * dn, 1e-12 * kKn * dn * dn);
    // The sum of kinetic and elastic energy is the impact's, to the integrator's O(dt^2).
    const double total = e.kinetic_translational + e.elastic_normal;
    EXPECT_NEAR(total / (0.5 * m * v * v), 1.0, 1e-3);
  }
}

TEST(LinearContact, TangentialSpringUpToCoulomb) {
  PairTable t({glass(), steel()});
  t.set(0, 0, linear_pair(0.0, 0.5));
  const PairConstants c = t.constants(0, 0);
  const double kt = 2.0 / 7.0 * kKn;  // the default
  EXPECT_DOUBLE_EQ(t(0, 0).tangential_stiffness, kt);
  ContactGeometry g;
  g.normal = {0, 0, 1};
  g.overlap = 1e-5;  // F_n = 1 N
  g.r_eff = kR;
  g.m_eff = 1e-5;
  g.inertia_eff = 1e-12;
  g.v_rel = {1e-3, 0, 0};
  TangentialHistory h;
  const double dt = 1e-6;
  // Each step slips 1e-9 m: the spring grows by k_t x 1e-9 until mu F_n = 0.5 N, which it reaches at
  // 0.5 / (k_t 1e-9) = 17.5 steps.
  for (int k = 1; k <= 30; ++k) {
    const ContactForces f = contact_force(c, g, h, dt);
    EXPECT_DOUBLE_EQ(f.elastic_normal, kKn * g.overlap);
    const double expected = std::min(kt * k * 1e-9, 0.5);
    EXPECT_NEAR(-f.force.x, expected, 1e-12) << "step " << k;
    EXPECT_EQ(f.sliding, kt * k * 1e-9 > 0.5) << "step " << k;
  }
}

TEST(LinearContact, AutomaticTimeStepFollowsItsCriticalStep) {
  const SingleThread one_thread;
  Simulation sim;
  set_up(sim, linear_pair(), 1);
  sim.particles.add({0, 0, 0.01}, {}, {}, kR, kRho, 0);
  sim.particles.add({0, 0, 0.02}, {}, {}, 0.5 * kR, kRho, 0);
  sim.walls.push_back(floor_wall(1));
  sim.time_step_fraction = 0.2;
  sim.initialise();
  const double lightest = sphere_mass(0.5 * kR, kRho);
  EXPECT_DOUBLE_EQ(sim.critical_time_step(), std::sqrt(lightest / kKn));
  EXPECT_DOUBLE_EQ(sim.time_step, 0.2 * std::sqrt(lightest / kKn));
  // A tangential spring as stiff as the normal one (PFC users often set k_t = k_n): its mode, 3.5 k_t / m
  // for a solid sphere, is then the faster one and sets the step.
  Simulation stiff_tangent;
  PairInput in = linear_pair();
  in.tangential_stiffness = kKn;
  set_up(stiff_tangent, in, 1);
  stiff_tangent.particles.add({0, 0, 0.01}, {}, {}, kR, kRho, 0);
  stiff_tangent.walls.push_back(floor_wall(1));
  stiff_tangent.initialise();
  EXPECT_DOUBLE_EQ(stiff_tangent.critical_time_step(), std::sqrt(sphere_mass(kR, kRho) / (3.5 * kKn)));
  // A fixed step above it is refused.
  Simulation too_coarse;
  set_up(too_coarse, linear_pair(), 1);
  too_coarse.particles.add({0, 0, 0.01}, {}, {}, kR, kRho, 0);
  too_coarse.time_step = 2.0 * std::sqrt(sphere_mass(kR, kRho) / kKn);
  EXPECT_THROW(too_coarse.initialise(), std::invalid_argument);
}
