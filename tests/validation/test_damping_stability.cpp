// The stability bound of the contact damping (docs/physics.md, "Damping and the time step"): a glass
// sphere squeezed between two steel walls and set spinning, the spin mode of two Mindlin springs with
// their dashpots. The explicit dashpot is stable just below the bound derived for that mode and unstable
// just above it; the implicit damping integration is stable above it and up to the Rayleigh step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

namespace {

constexpr double kRadius = 1e-3, kDensity = 2450.0, kOverlap = 1e-6;

// The sphere at the centre, overlapping the floor (z = 0, facing up) and a ceiling (facing down) by
// kOverlap each, at rest but for a spin w0 about y: the walls' normal forces balance, and the spin
// loads the two tangential springs in the same sense (a pure rotation mode). Friction 10 keeps the
// springs below the Coulomb limit (sliding would switch the tangential damping off). beta = 1.
Simulation squeezed_spinning_sphere(double dt, Simulation::DampingIntegration scheme, double w0) {
  PairInput in;
  in.sliding_friction = 10.0;
  in.damping_ratio = 1.0;
  Simulation sim;
  set_up(sim, in, 1);
  sim.time_step = dt;
  sim.damping_integration = scheme;
  const double z = kRadius - kOverlap;
  sim.particles.add({0.0, 0.0, z}, {}, {0.0, w0, 0.0}, kRadius, kDensity, 0);
  sim.walls.push_back(floor_wall(1));
  Wall ceiling = floor_wall(1);
  ceiling.name = "ceiling";
  ceiling.center = {0.0, 0.0, z + kRadius - kOverlap};
  ceiling.v = {0.0, -1.0, 0.0};  // n = u x v = -z
  sim.walls.push_back(ceiling);
  sim.initialise();
  return sim;
}

// The explicit bound of the spin mode. Per contact k_t = 8 G* sqrt(R dn) and c_t = 2 beta sqrt(m k_t)
// (sphere-wall: m* = m); the two contacts act on the spin through I = 2/5 m R^2, so the mode is
// I w' = -2 R^2 (k_t theta + c_t w): frequency Omega^2 = 5 k_t / m dt^2 and damping a = 5 c_t / m dt
// per step. Leapfrog with the dashpot from the half-step velocity (what the explicit scheme does) has
// the characteristic polynomial z^2 - (2 - a - Omega^2) z + (1 - a); it is stable while
// Omega^2 + 2 a < 4, i.e. with s = sqrt(k_t / m) dt (beta = 1): 5 s^2 + 20 s < 4, s < 0.1909.
double explicit_bound() {
  const double m = sphere_mass(kRadius, kDensity);
  const double kt = 8.0 * effective_shear(glass(), steel()) * std::sqrt(kRadius * kOverlap);
  const double s_max = (-20.0 + std::sqrt(400.0 + 80.0)) / 10.0;
  return s_max / std::sqrt(kt / m);
}

// |w| / w0 after `steps` steps, or the largest |w| / w0 where it grew past 10 w0.
double spin_left(double dt, Simulation::DampingIntegration scheme, int steps) {
  const double w0 = 1e-2;  // rad/s: the springs reach ~1e-6 of their Coulomb limit
  Simulation sim = squeezed_spinning_sphere(dt, scheme, w0);
  double worst = 0.0;
  for (int s = 0; s < steps; ++s) {
    sim.step();
    worst = std::max(worst, norm(sim.particles.angular_velocity[0]) / w0);
    if (!(worst < 1e6)) break;  // blown up: no need to go on
  }
  return worst > 10.0 ? worst : norm(sim.particles.angular_velocity[0]) / w0;  // grown, or what is left
}

}  // namespace

TEST(DampingStability, ExplicitDashpotStableBelowItsBoundUnstableAbove) {
  const SingleThread one_thread;
  const Simulation probe = squeezed_spinning_sphere(1e-9, Simulation::DampingIntegration::Explicit, 0.0);
  const double bound = explicit_bound();
  std::printf("  spin-mode bound of the explicit dashpot %.4e s = %.3f of the Rayleigh step %.4e s\n", bound,
              bound / probe.critical_time_step(), probe.critical_time_step());
  ASSERT_LT(bound, probe.critical_time_step());  // the damping, not the elasticity, limits the step here
  const double below = spin_left(0.95 * bound, Simulation::DampingIntegration::Explicit, 4000);
  const double above = spin_left(1.05 * bound, Simulation::DampingIntegration::Explicit, 4000);
  std::printf("  explicit: |w| / w0 after 4000 steps %.2e at 0.95 of the bound, %.2e at 1.05\n", below, above);
  // Stable: beta = 1 kills the mode within a few of its periods (~10 steps); unstable: it grows by a
  // factor per step that is |z| > 1 (1.05 of the bound: |z| - 1 ~ 1e-2, so e^40 in 4000 steps).
  EXPECT_LT(below, 1e-6);
  EXPECT_GT(above, 1e3);
}

TEST(DampingStability, ImplicitDampingStableUpToTheRayleighStep) {
  const SingleThread one_thread;
  const Simulation probe = squeezed_spinning_sphere(1e-9, Simulation::DampingIntegration::Implicit, 0.0);
  const double bound = explicit_bound(), rayleigh = probe.critical_time_step();
  for (const double dt : {1.05 * bound, 2.0 * bound, 0.2 * rayleigh, 0.9 * rayleigh}) {
    const double left = spin_left(dt, Simulation::DampingIntegration::Implicit, 4000);
    std::printf("  implicit at %.3f of the Rayleigh step (%.2f of the explicit bound): |w| / w0 %.2e\n",
                dt / rayleigh, dt / bound, left);
    EXPECT_LT(left, 1e-6) << "dt " << dt;
  }
}
