// Elastic Hertz impacts (no damping, no friction, no gravity): two identical glass spheres head-on and
// a glass sphere on a steel floor. Contact time, peak overlap and peak force against the closed-form
// Hertz solution; rebound speed against the impact speed (an elastic contact must return it).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

namespace {

// The contact-time constant, from the dimensionless Hertz oscillator. With x = dn / a, t = tau T,
// a = v T and T = (m* / (K_n sqrt v))^(2/5), m* dn'' = -K_n dn^(3/2) becomes X'' = -X^(3/2), X(0) = 0,
// X'(0) = 1; its contact time tau_c gives t_c = tau_c (m*^2 / (K_n^2 v))^(1/5)
// = tau_c (9/16)^(1/5) (m*^2 / (E*^2 R* v))^(1/5) since K_n = 4/3 E* sqrt(R*).
double dimensionless_contact_time() {
  const double h = 1e-5;
  double x = 0.0, v = 1.0, t = 0.0;
  auto acc = [](double xx) { return xx > 0.0 ? -xx * std::sqrt(xx) : 0.0; };
  while (true) {  // RK4 until X returns through zero, then linear interpolation of the crossing
    const double k1x = v, k1v = acc(x);
    const double k2x = v + 0.5 * h * k1v, k2v = acc(x + 0.5 * h * k1x);
    const double k3x = v + 0.5 * h * k2v, k3v = acc(x + 0.5 * h * k2x);
    const double k4x = v + h * k3v, k4v = acc(x + h * k3x);
    const double xn = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double vn = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (t > 0.0 && xn <= 0.0) return t + h * x / (x - xn);
    x = xn;
    v = vn;
    t += h;
  }
}

enum class Scene { SphereOnWall, TwoSpheres };

struct HertzRun {
  Impact impact;
  HertzPrediction pred;
  double rebound_ratio;  // rebound normal speed / impact normal speed
  double contact_steps_per_tc;
};

// dt_fraction_of_tc = 0: the engine's default step (0.2 x Rayleigh); otherwise dt = fraction x t_c.
HertzRun run_hertz(Scene scene, double v, double dt_fraction_of_tc) {
  const SingleThread one_thread;
  const double r = 1e-3, rho = 2450.0;
  const double m = sphere_mass(r, rho);
  Simulation sim;
  set_up(sim, PairInput{}, 1);
  HertzRun out;
  if (scene == Scene::SphereOnWall) {
    // Sphere-wall: R* = R, m* = m, E* of glass on steel.
    out.pred = hertz_prediction(effective_youngs(glass(), steel()), r, m, v);
    sim.particles.add({0, 0, r + 1e-7}, {0, 0, -v}, {}, r, rho, 0);
    sim.walls.push_back(floor_wall(1));
  } else {
    // Identical spheres closing at v: R* = R/2, m* = m/2, E* glass-glass.
    out.pred = hertz_prediction(effective_youngs(glass(), glass()), r / 2, m / 2, v);
    sim.particles.add({-r - 5e-8, 0, 0}, {0.5 * v, 0, 0}, {}, r, rho, 0);
    sim.particles.add({r + 5e-8, 0, 0}, {-0.5 * v, 0, 0}, {}, r, rho, 0);
  }
  if (dt_fraction_of_tc > 0.0) sim.time_step = dt_fraction_of_tc * out.pred.contact_time;
  sim.initialise();
  out.impact = run_impact(sim, scene == Scene::SphereOnWall ? wall_overlap : pair_overlap);
  out.rebound_ratio = scene == Scene::SphereOnWall ? sim.particles.velocity[0].z / v
                                                   : (sim.particles.velocity[1].x - sim.particles.velocity[0].x) / v;
  out.contact_steps_per_tc = out.pred.contact_time / sim.time_step;
  std::printf("  %s v = %.2f m/s, %.0f steps per contact: t_c %.6e s (pred %.6e, %+.1e), dn_max %.6e m (%+.1e), "
              "F_max %.6e N (%+.1e), rebound/impact - 1 = %+.1e\n",
              scene == Scene::SphereOnWall ? "sphere-wall" : "sphere-sphere", v, out.contact_steps_per_tc,
              out.impact.contact_time, out.pred.contact_time, out.impact.contact_time / out.pred.contact_time - 1,
              out.impact.max_overlap, out.impact.max_overlap / out.pred.max_overlap - 1, out.impact.max_force,
              out.impact.max_force / out.pred.max_force - 1, out.rebound_ratio - 1);
  return out;
}

void expect_hertz(const HertzRun& r, bool check_rebound) {
  ASSERT_TRUE(r.impact.completed);
  // 1 %: the bound. Sources of error: the integrator (velocity Verlet, O((dt/t_c)^2)), the
  // sampling of the peak at step times (relative error ~ (pi dt / t_c)^2 / 8) and the linear
  // interpolation of the zero crossings; all are below 1e-3 already at 20 steps per contact.
  EXPECT_NEAR(r.impact.contact_time / r.pred.contact_time, 1.0, 0.01);
  EXPECT_NEAR(r.impact.max_overlap / r.pred.max_overlap, 1.0, 0.01);
  EXPECT_NEAR(r.impact.max_force / r.pred.max_force, 1.0, 0.01);
  // (At 500 steps the contact time sits +9.1e-5 above the prediction: that is 2.868 vs the exact
  // 2.86827, see ContactTimeConstant.)
  // 1e-4: an undamped Hertz contact is conservative, so the rebound speed is the impact speed up to the
  // integrator's energy error at exit. Velocity Verlet leaves up to 1.8e-4 at the default 24-48 steps
  // per contact and < 1.1e-7 at 500 steps (measured), hence this check only runs at the fine step.
  if (check_rebound) {
    EXPECT_NEAR(r.rebound_ratio, 1.0, 1e-4);
  }
}

}  // namespace

TEST(HertzImpact, ContactTimeConstant) {
  // The issue quotes two constants. Integrating the dimensionless oscillator gives tau_c = 3.2181, so
  // t_c = tau_c (9/16)^(1/5) (m*^2/(E*^2 R* v))^(1/5) = 2.8683 (...)^(1/5): 2.868 is right for
  // docs/physics.md's E*. The other number, 2.9432 = 2 (2/5) B(2/5, 1/2), is the constant of t_c = 2.9432
  // dn_max / v.
  const double tau_c = dimensionless_contact_time();
  const double closed_form = 2.0 * std::pow(1.25, 0.4) * 0.4 * std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9);
  EXPECT_NEAR(tau_c, closed_form, 1e-6);  // RK4 with h = 1e-5: far below that
  const double constant = tau_c * std::pow(9.0 / 16.0, 0.2);
  EXPECT_NEAR(constant, 2.868, 1e-3);  // 2.868 is the constant rounded to 4 digits
  EXPECT_NEAR(constant / std::pow(15.0 / 16.0, 0.4), 2.9432, 1e-4);  // = 2.9432 x (15/16)^(2/5)
  std::printf("  tau_c = %.6f, t_c constant = %.6f\n", tau_c, constant);
}

TEST(HertzImpact, SphereOnWallDefaultTimeStep) {
  for (double v : {0.1, 1.0, 3.0}) expect_hertz(run_hertz(Scene::SphereOnWall, v, 0.0), false);
}

TEST(HertzImpact, SphereOnWallFineTimeStep) {
  for (double v : {0.1, 1.0, 3.0}) expect_hertz(run_hertz(Scene::SphereOnWall, v, 1.0 / 500), true);
}

TEST(HertzImpact, TwoSpheresDefaultTimeStep) {
  for (double v : {0.1, 1.0, 3.0}) expect_hertz(run_hertz(Scene::TwoSpheres, v, 0.0), false);
}

TEST(HertzImpact, TwoSpheresFineTimeStep) {
  for (double v : {0.1, 1.0, 3.0}) expect_hertz(run_hertz(Scene::TwoSpheres, v, 1.0 / 500), true);
}
