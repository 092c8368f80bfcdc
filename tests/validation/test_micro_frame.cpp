// Frame capture against the solver: a frame's contact forces are rebuilt from the contact history, so
// they must add up, particle by particle, to the force the solver integrated (minus gravity), and, wall
// by wall, to the force the walls measured; sliding contacts sit on the Coulomb limit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sigran/contact/hertz_normal.hpp"
#include "sigran/micro/frame.hpp"
#include "support/box_scene.hpp"

using namespace sigran;

TEST(MicroFrame, ContactForcesAddUpToTheSolversForces) {
  Simulation sim;
  sim.pairs = PairTable({test::glass(1e7), test::steel(1e7)});
  PairInput pp;
  pp.sliding_friction = 0.1;  // low, so that a settling heap has sliding contacts
  pp.rolling_friction = 1e-5;
  pp.damping_ratio = 0.3;
  sim.set_pair(0, 0, pp);
  sim.set_pair(0, 1, pp);
  const double length = 0.012;
  test::add_box(sim, length, 1);
  test::add_gas(sim, {0, 0, 0}, {length, length, length}, 800, 0.4e-3, 0.7e-3, 0.05, 5);
  sim.gravity = {0, 0, -9.81};
  sim.initialise();
  sim.run(20000);  // a heap forming on the floor: many lasting contacts, some sliding
  const FrameBaseline base = frame_baseline(sim);
  sim.run(200);
  const MicroFrame f = capture_frame(sim, base, nullptr, 0.0);
  const Particles& p = sim.particles;
  ASSERT_EQ(f.size(), p.size());
  ASSERT_GT(f.contacts.size(), 500u);

  std::vector<Vec3> sum(p.size());
  std::vector<Vec3> wall_sum(sim.walls.size());
  std::vector<int> count(p.size(), 0);
  std::size_t sliding = 0, wall_contacts = 0;
  double largest = 0.0;
  for (const ContactRecord& c : f.contacts) {
    const Vec3 fc = c.normal_force + c.tangential_force;
    largest = std::max(largest, norm(fc));
    EXPECT_NEAR(dot(c.tangential_force, c.normal), 0.0, 1e-9 * norm(fc) + 1e-300);
    EXPECT_GE(dot(c.normal_force, c.normal), 0.0);  // never attractive
    sum[c.i] += fc;
    ++count[c.i];
    if (c.j >= 0) {
      sum[c.j] -= fc;
      ++count[c.j];
      EXPECT_NEAR(norm(c.point_i - c.point_j), p.radius[c.i] + p.radius[c.j], p.radius[c.i]);
    } else {
      ++wall_contacts;
      wall_sum[-1 - c.j] -= fc;
    }
    if (c.sliding && c.j >= 0) {
      ++sliding;
      // Sliding: the law puts the spring on mu F_el and adds no tangential damping, so |F_t| = mu F_el.
      const double r_eff = p.radius[c.i] * p.radius[c.j] / (p.radius[c.i] + p.radius[c.j]);
      const double overlap = p.radius[c.i] + p.radius[c.j] - norm(c.point_i - c.point_j);
      const double f_el = hertz::elastic_force(hertz::stiffness_coefficient(sim.pairs(0, 0).effective_youngs, r_eff),
                                               overlap);
      EXPECT_NEAR(c.tangential_magnitude(), pp.sliding_friction * f_el, 1e-9 * f_el);
    }
  }
  EXPECT_GT(sliding, 0u);
  EXPECT_GT(wall_contacts, 10u);
  double worst = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 expected = p.force[i] - p.mass[i] * sim.gravity;
    worst = std::max(worst, norm(sum[i] - expected));
    EXPECT_EQ(count[i], f.coordination[i]);
  }
  // Round-off of sums of a few forces of size `largest`.
  EXPECT_LT(worst, 1e-9 * largest) << "largest contact force " << largest << " N";
  for (std::size_t w = 0; w < sim.walls.size(); ++w)
    EXPECT_LT(norm(wall_sum[w] - sim.walls[w].force_from_particles), 1e-9 * largest + 1e-300) << sim.walls[w].name;
  // The walls are copied as they are.
  ASSERT_EQ(f.walls.size(), sim.walls.size());
  EXPECT_EQ(f.walls[5].center.z, sim.walls[5].center.z);
  // Rotational energy exact; dissipation since the baseline never negative.
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(f.rotational_energy[i], 0.5 / p.inv_inertia[i] * norm2(p.angular_velocity[i]), 1e-18);
    EXPECT_GE(f.dissipated_sliding[i], -1e-18);
  }
}
