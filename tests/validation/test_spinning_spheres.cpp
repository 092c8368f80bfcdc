// Two identical glass spheres with equal and opposite spins colliding head-on, friction on, rolling
// friction 0: the contact points then move together, so no tangential force may arise. Spins, the
// transverse velocities and the total momenta must come out of the collision unchanged to round-off.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

namespace {

constexpr double kRadius = 1e-3, kDensity = 2450.0, kSpeed = 0.5;  // each sphere approaches at 0.5 m/s

// Sphere 0 at -x moving +x with spin w, sphere 1 at +x moving -x with spin -w. With n along x and
// R_0 = R_1, v_rel = (v_0 - v_1) - R (w_0 + w_1) x n = (v_0 - v_1): no tangential slip whatever w is.
// Rolling resistance stays off: it acts on w_0 - w_1 = 2w by design (docs/physics.md) and would
// legitimately brake these spins.
void collide(const Vec3& w) {
  const SingleThread one_thread;
  PairInput in;
  in.sliding_friction = 0.3;
  in.rolling_friction = 0.0;
  in.damping_ratio = 0.5;  // normal and tangential damping on: the tangential part must stay silent too
  Simulation sim;
  set_up(sim, in);
  sim.particles.add({-kRadius - 1e-7, 0, 0}, {kSpeed, 0, 0}, w, kRadius, kDensity, 0);
  sim.particles.add({kRadius + 1e-7, 0, 0}, {-kSpeed, 0, 0}, -w, kRadius, kDensity, 0);
  sim.initialise();  // default step
  const Particles& p = sim.particles;
  const double m = p.mass[0], inertia = 1.0 / p.inv_inertia[0];
  const Vec3 momentum0 = m * p.velocity[0] + m * p.velocity[1];
  const Vec3 spin_momentum0 = inertia * p.angular_velocity[0] + inertia * p.angular_velocity[1];

  double max_transverse_force = 0.0, max_torque = 0.0, max_normal_force = 0.0;
  for (int s = 0; s < 100000 && (s < 10 || pair_overlap(sim) > 0.0 || sim.contact_count() > 0); ++s) {
    sim.step();
    for (int i = 0; i < 2; ++i) {
      max_normal_force = std::fmax(max_normal_force, std::fabs(p.force[i].x));
      max_transverse_force = std::fmax(max_transverse_force, std::hypot(p.force[i].y, p.force[i].z));
      max_torque = std::fmax(max_torque, norm(p.torque[i]));
    }
  }
  ASSERT_LT(pair_overlap(sim), 0.0);  // the collision is over
  ASSERT_LT(p.velocity[0].x, 0.0);    // and rebounded
  std::printf("  w = (%g, %g, %g) rad/s: max transverse force %.3e N, max torque %.3e N m, rebound %.5f m/s\n",
              w.x, w.y, w.z, max_transverse_force, max_torque, p.velocity[1].x);

  // 1e-12 relative: the round-off bound. In exact arithmetic v_t = 0; with -march=native the
  // compiler contracts R_0 w_0 + R_1 w_1 into an FMA, which leaves the rounding error of R_0 w_0
  // (~1e-20 m/s) as slip: a tangential force ~1e-17 of the normal one (measured), i.e. round-off.
  const double w_scale = norm(w), v_scale = kSpeed;
  for (int i = 0; i < 2; ++i) {
    const Vec3 w_expected = i == 0 ? w : -w;
    EXPECT_LE(norm(p.angular_velocity[i] - w_expected), 1e-12 * w_scale) << "sphere " << i;
    EXPECT_LE(std::hypot(p.velocity[i].y, p.velocity[i].z), 1e-12 * v_scale) << "sphere " << i;
  }
  EXPECT_LE(max_transverse_force, 1e-12 * max_normal_force);
  EXPECT_LE(max_torque, 1e-12 * kRadius * max_normal_force);
  const Vec3 momentum1 = m * p.velocity[0] + m * p.velocity[1];
  const Vec3 spin_momentum1 = inertia * p.angular_velocity[0] + inertia * p.angular_velocity[1];
  EXPECT_LE(norm(momentum1 - momentum0), 1e-12 * m * v_scale);
  // Angular momentum about the origin: the orbital parts r x m v vanish (motion along the x axis), so
  // the spin parts carry it all; each spin is unchanged, hence their sum too.
  EXPECT_LE(norm(spin_momentum1 - spin_momentum0), 1e-12 * inertia * w_scale);
  for (int i = 0; i < 2; ++i) EXPECT_LE(norm(cross(p.position[i], m * p.velocity[i])), 1e-12 * m * v_scale * kRadius);
}

}  // namespace

TEST(SpinningSpheres, SpinsPerpendicularToTheLineOfCentres) {
  collide({0.0, 0.0, 500.0});    // w R = 0.5 m/s, the approach speed
  collide({0.0, 300.0, -400.0});  // any axis in the plane normal to the line of centres
}

TEST(SpinningSpheres, SpinsAboutTheLineOfCentres) {
  // A relative twist of 2w about n: the engine has no twisting torque and no slip arises.
  collide({500.0, 0.0, 0.0});
}

TEST(SpinningSpheres, SpinsAboutAnOrdinaryAxis) { collide({200.0, -300.0, 400.0}); }
