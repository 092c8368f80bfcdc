// Damped normal impacts (no friction, no gravity): the restitution the engine really gives for the
// seed's damping (beta = 1), for a restitution-based setting (exact Hertz mapping, e = 0.5) and for the
// LIGGGHTS mapping, at impact speeds over 1.5 decades, against contact/restitution.hpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "sigran/contact/restitution.hpp"
#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

namespace {

constexpr double kRadius = 1e-3, kDensity = 2450.0;
const std::vector<double> kSpeeds = {0.1, 0.316, 1.0, 3.0};  // m/s

// Rebound / impact normal speed of a glass sphere on the steel floor (wall = true) or of two glass
// spheres head-on. dt_fraction = 0: the default step; otherwise dt = dt_fraction x the undamped Hertz
// contact time at that speed.
double restitution(const PairTable& pairs, double v, bool wall, double dt_fraction) {
  const SingleThread one_thread;
  Simulation sim;
  set_up(sim, pairs);
  const double m = sphere_mass(kRadius, kDensity);
  double t_c;
  if (wall) {
    sim.particles.add({0, 0, kRadius + 1e-7}, {0, 0, -v}, {}, kRadius, kDensity, 0);
    sim.walls.push_back(floor_wall(1));
    t_c = hertz_prediction(effective_youngs(glass(), steel()), kRadius, m, v).contact_time;
  } else {
    sim.particles.add({-kRadius - 5e-8, 0, 0}, {0.5 * v, 0, 0}, {}, kRadius, kDensity, 0);
    sim.particles.add({kRadius + 5e-8, 0, 0}, {-0.5 * v, 0, 0}, {}, kRadius, kDensity, 0);
    t_c = hertz_prediction(effective_youngs(glass(), glass()), kRadius / 2, m / 2, v).contact_time;
  }
  if (dt_fraction > 0.0) sim.time_step = dt_fraction * t_c;
  sim.initialise();
  const Impact im = run_impact(sim, wall ? wall_overlap : pair_overlap);
  EXPECT_TRUE(im.completed);
  return wall ? sim.particles.velocity[0].z / v : (sim.particles.velocity[1].x - sim.particles.velocity[0].x) / v;
}

// Time step for the pinned values: 1/1000 of the undamped contact time (~1500 steps per damped
// contact). The damping force is evaluated with the half-step velocity of kick-drift-kick, so the
// restitution converges at first order in dt (see DefaultTimeStepError): for beta = 1 measured
// -0.7..-0.8 % at t_c/200 and -0.10..-0.16 % at t_c/1000, so at t_c/1000 the 1 % tolerances below test
// the contact law, not the integrator.
constexpr double kFine = 1.0 / 1000;

struct Sweep {
  std::vector<double> e;
  double min() const { return *std::min_element(e.begin(), e.end()); }
  double max() const { return *std::max_element(e.begin(), e.end()); }
  double spread() const { return (max() - min()) / (0.5 * (max() + min())); }
};

Sweep sweep(const PairTable& pairs, const char* label, double dt_fraction = kFine) {
  Sweep s;
  for (double v : kSpeeds) {
    s.e.push_back(restitution(pairs, v, true, dt_fraction));
    std::printf("  %s, v = %.3f m/s: e = %.6f\n", label, v, s.e.back());
  }
  std::printf("  %s: spread over speeds %.2e\n", label, s.spread());
  return s;
}

PairInput ratio(double beta) {
  PairInput in;
  in.damping = DampingModel::DampingRatio;
  in.damping_ratio = beta;
  return in;
}
PairInput by_restitution(DampingModel model, double e) {
  PairInput in;
  in.damping = model;
  in.restitution = e;
  return in;
}

}  // namespace

TEST(DampedImpact, SeedDampingRatioOne) {
  // docs/physics.md: beta = 1 (the seed's C_n = 2 sqrt(m* K_n) dn^(1/4)) rebounds at about 0.16, whatever
  // the speed. The dimensionless oscillator of restitution.cpp gives 0.15652.
  const double predicted = restitution_from_damping_ratio(1.0);
  EXPECT_NEAR(predicted, 0.1565, 5e-4);
  const Sweep s = sweep(make_pairs(ratio(1.0), 1), "beta = 1");
  for (double e : s.e) EXPECT_NEAR(e / predicted, 1.0, 0.01);  // 1 %: the bound
  EXPECT_LT(s.spread(), 0.01);                                   // speed independence, 1 %
  // The mapping holds for any m*, R*: two spheres head-on give the same restitution.
  EXPECT_NEAR(restitution(make_pairs(ratio(1.0), 1), 1.0, false, kFine) / predicted, 1.0, 0.01);
}

TEST(DampedImpact, RestitutionHertzMapping) {
  // DampingModel::RestitutionHertz inverts the exact damped-Hertz mapping: e = 0.5 must come back.
  const PairTable pairs = make_pairs(by_restitution(DampingModel::RestitutionHertz, 0.5), 1);
  const Sweep s = sweep(pairs, "RestitutionHertz e = 0.5");
  for (double e : s.e) EXPECT_NEAR(e / 0.5, 1.0, 0.01);
  EXPECT_LT(s.spread(), 0.01);
  EXPECT_NEAR(restitution(pairs, 1.0, false, kFine) / 0.5, 1.0, 0.01);
}

TEST(DampedImpact, RestitutionLiggghtsMapping) {
  // LIGGGHTS's hertz model maps e with the linear-spring formula, beta_n = sqrt(5/4) beta_L: for a
  // Hertz contact that is not exact. Its real restitution is the exact mapping evaluated at that
  // beta_n: 0.5503 for a requested 0.5 (10 % too elastic). Pinned here, within 1 %.
  const double beta_n = liggghts_damping_ratios(0.5).normal;
  const double expected = restitution_from_damping_ratio(beta_n);
  EXPECT_NEAR(expected, 0.5503, 1e-3);
  const Sweep s = sweep(make_pairs(by_restitution(DampingModel::RestitutionLiggghts, 0.5), 1),
                        "RestitutionLiggghts e = 0.5");
  for (double e : s.e) EXPECT_NEAR(e / expected, 1.0, 0.01);
  EXPECT_LT(s.spread(), 0.01);
}

TEST(DampedImpact, DefaultTimeStepError) {
  // What the default step (0.2 x Rayleigh, 34-69 steps per contact here) really gives with beta = 1:
  // the damping uses the half-step velocity, an O(dt) error, and the contact opens between steps, so
  // the restitution is 0.148-0.155 (up to -6 % of 0.1565) and varies by ~5 % with the speed. Recorded,
  // not a tolerance on the contact law; the bound 7 % fails if the default resolution degrades.
  const double predicted = restitution_from_damping_ratio(1.0);
  const PairTable pairs = make_pairs(ratio(1.0), 1);
  const Sweep s = sweep(pairs, "beta = 1, default dt", 0.0);
  for (double e : s.e) EXPECT_NEAR(e / predicted, 1.0, 0.07);
  // First-order convergence: refining t_c/200 -> t_c/1000 shrinks the error by about 5.
  const double coarse = restitution(pairs, 1.0, true, 1.0 / 200) / predicted - 1.0;
  const double fine = restitution(pairs, 1.0, true, 1.0 / 1000) / predicted - 1.0;
  std::printf("  beta = 1, v = 1 m/s: error %.2e at t_c/200, %.2e at t_c/1000\n", coarse, fine);
  EXPECT_LT(fine, 0.0);
  EXPECT_GT(coarse / fine, 3.0);
}
