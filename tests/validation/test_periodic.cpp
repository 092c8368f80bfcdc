// Periodic boundaries: an oblique, frictional, spinning two-sphere impact whose contact straddles the
// periodic x boundary while the pair drifts across it (both spheres wrap and the lists are rebuilt many
// times during the contact) gives the same rebound as the same impact in the interior of an open box.
// Galilean invariance makes the two runs the same relative problem, so any loss of contact history at a
// wrap or a rebuild, or a wrong minimum image, shows as a difference far above round-off.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

namespace {

constexpr double kR = 1e-3, kDensity = 2450.0;
constexpr double kDrift = 800.0;  // m/s along x, common to both spheres: ~3 diameters per contact

struct Rebound {
  Vec3 v_rel, spin0, spin1;  // after the contact
  double tangential_peak = 0.0;  // N, largest |F_t| on sphere 0 during the contact
  std::uint64_t builds_in_contact = 0;
  int wraps = 0;  // number of times a sphere's x jumped by a box length
};

Rebound impact(bool periodic, double contact_x) {
  const SingleThread one_thread;
  PairInput in;
  in.sliding_friction = 0.3;
  in.damping_ratio = 0.3;
  in.rolling_friction = 2e-5;
  Simulation sim;
  set_up(sim, in);
  sim.domain.lo = {-0.01, -0.01, -0.01};
  sim.domain.hi = {0.01, 0.01, 0.01};
  if (periodic) {
    sim.domain.periodic = {true, false, false};
  } else {
    sim.domain.lo.x = -10.0;  // open and long enough for the whole drift
    sim.domain.hi.x = 10.0;
  }
  // Line of centres along x (across the boundary), approach 0.5 m/s, tangential slip along y and z,
  // and spins in every direction.
  const double gap = 1e-7;
  sim.particles.add(sim.domain.wrap({contact_x - kR - gap, 0, 0}), {kDrift + 0.25, 0.1, 0.0}, {0, 150, 300}, kR,
                    kDensity, 0);
  sim.particles.add(sim.domain.wrap({contact_x + kR + gap, 0, 0}), {kDrift - 0.25, -0.1, 0.05}, {80, 0, -200},
                    kR, kDensity, 0);
  const double m = sphere_mass(kR, kDensity);
  sim.time_step = hertz_prediction(effective_youngs(glass(), glass()), kR / 2, m / 2, 0.5).contact_time / 100.0;
  sim.initialise();

  Rebound out;
  double x_prev[2] = {sim.particles.position[0].x, sim.particles.position[1].x};
  const auto overlap = [&](const Simulation& s) {
    return 2 * kR - norm(s.domain.minimum_image(s.particles.position[0] - s.particles.position[1]));
  };
  bool touched = false;
  for (int step = 0; step < 100000; ++step) {
    const std::uint64_t builds = sim.list_builds();
    sim.step();
    for (int k = 0; k < 2; ++k) {
      if (sim.particles.position[k].x < x_prev[k]) ++out.wraps;
      x_prev[k] = sim.particles.position[k].x;
    }
    const double dn = overlap(sim);
    if (dn > 0.0) {
      touched = true;
      out.builds_in_contact += sim.list_builds() - builds;
      const Vec3 f = sim.particles.force[0];
      const Vec3 d = sim.domain.minimum_image(sim.particles.position[0] - sim.particles.position[1]);
      const Vec3 n = (1.0 / norm(d)) * d;
      out.tangential_peak = std::max(out.tangential_peak, norm(f - dot(f, n) * n));
    } else if (touched) {
      break;
    }
  }
  EXPECT_TRUE(touched);
  out.v_rel = sim.particles.velocity[1] - sim.particles.velocity[0];
  out.spin0 = sim.particles.angular_velocity[0];
  out.spin1 = sim.particles.angular_velocity[1];
  return out;
}

}  // namespace

TEST(Periodic, ContactAcrossTheBoundaryMatchesTheInterior) {
  // Contact point 1.5 mm before the +x face: the contact forms across nothing, then the spheres wrap one
  // after the other while touching, so the pair is split across the boundary for most of the contact.
  const Rebound across = impact(true, 0.0085);
  const Rebound inside = impact(false, 0.0);
  std::printf("periodic: %d wraps, %llu list builds in contact, peak |F_t| %.4g N; v_rel %.9f %.9f %.9f\n",
              across.wraps, static_cast<unsigned long long>(across.builds_in_contact), across.tangential_peak,
              across.v_rel.x, across.v_rel.y, across.v_rel.z);
  EXPECT_EQ(across.wraps, 2);               // both spheres crossed the boundary
  EXPECT_GT(across.builds_in_contact, 5u);  // history carried through many rebuilds
  EXPECT_EQ(inside.wraps, 0);
  // Friction really acted: the tangential slip (0.2 m/s) changed by more than 10 %, so a history lost or
  // reset at a wrap would move the result by far more than the tolerance.
  EXPECT_GT(std::fabs(across.v_rel.y - (-0.2)), 0.02);
  // Tolerance: positions differ by the box offset (~1e-2 m), so each step's separation carries a
  // round-off of ~1e-18 m against overlaps of ~1e-6 m; over ~100 contact steps that is ~1e-10 of the
  // velocities (0.5 m/s, spins ~300 rad/s). Bounds: 1e-8 m/s and 1e-5 rad/s.
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(across.v_rel[k], inside.v_rel[k], 1e-8) << "axis " << k;
    EXPECT_NEAR(across.spin0[k], inside.spin0[k], 1e-5) << "axis " << k;
    EXPECT_NEAR(across.spin1[k], inside.spin1[k], 1e-5) << "axis " << k;
  }
  EXPECT_NEAR(across.tangential_peak / inside.tangential_peak, 1.0, 1e-8);
}
