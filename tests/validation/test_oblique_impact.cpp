// Oblique elastic impacts of a glass sphere on a glass floor with Coulomb friction (no damping, no
// gravity, no rolling resistance): gross sliding against the rigid-body impulse formulas, and the
// incidence angle at which the contact stops sliding throughout, against what this contact law predicts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "validation/harness.hpp"

using namespace sigran;
using namespace sigran::validation;

namespace {

constexpr double kRadius = 1e-3, kDensity = 2450.0, kMu = 0.3, kSpeed = 1.0;

struct Rebound {
  double vt0, vn0;      // incident centre velocity: tangential (+x), normal approach speed (> 0)
  double vt, vn, spin;  // rebound: tangential centre velocity, normal speed (> 0), w_y
  double impulse_ratio;  // tangential impulse / (mu x normal impulse)
};

// theta: incidence angle from the normal. dt = t_c / 1000 of the normal Hertz impact: the sliding
// checks are exact at any step, but the stick-slip transition is located to O(dt / t_c).
Rebound impact(double theta) {
  const SingleThread one_thread;
  PairInput in;
  in.sliding_friction = kMu;
  Simulation sim;
  set_up(sim, in, 0);  // glass floor: similar materials, as in Maw, Barber & Fawcett
  const double vt = kSpeed * std::sin(theta), vn = kSpeed * std::cos(theta);
  sim.particles.add({0, 0, kRadius + 1e-7}, {vt, 0, -vn}, {}, kRadius, kDensity, 0);
  sim.walls.push_back(floor_wall(0));
  const double m = sphere_mass(kRadius, kDensity);
  sim.time_step = hertz_prediction(effective_youngs(glass(), glass()), kRadius, m, vn).contact_time / 1000;
  sim.initialise();
  const Impact im = run_impact(sim, wall_overlap);
  EXPECT_TRUE(im.completed);
  Rebound r{vt, vn, sim.particles.velocity[0].x, sim.particles.velocity[0].z, sim.particles.angular_velocity[0].y, 0};
  // Impulses from the momentum change: tangential m (vt0 - vt), normal m (vn0 + vn).
  r.impulse_ratio = (r.vt0 - r.vt) / (kMu * (r.vn0 + r.vn));
  return r;
}

// kappa = k_t / (dF_n/d dn) = 8 G* sqrt(R dn) / (2 E* sqrt(R dn)) = 4 G* / E*, the tangential to normal
// stiffness ratio of this contact law (0.918 for the seed's glass; 2(1-nu)/(2-nu) = 0.883 if G were
// E / (2(1+nu))).
double kappa() { return 4.0 * effective_shear(glass(), glass()) / effective_youngs(glass(), glass()); }

// tan(theta) above which the contact slides throughout the impact, e = 1:
//  - rigid-body theory: tan(theta) >= (7/2) mu (1 + e) (the contact point stops slipping before
//    separation otherwise);
//  - this contact law (incremental Mindlin spring, Coulomb cap, force rescaled by k_t on unloading).
//    While sliding, F_t = mu F_n and the contact-point slip velocity is u_t = v_t0 - (7/2) mu (v_n0 - v_n)
//    (v_n the normal approach velocity, negative on rebound). Loading (dn growing) stays at the cap iff
//    k_t u_t > mu dF_n/dt / v_n, i.e. u_t / v_n > mu / kappa: satisfied all along iff u_t >= 0 at
//    maximum compression, tan(theta) >= (7/2) mu. Unloading: the stored force is rescaled by
//    k_t(new)/k_t(old) = (dn'/dn)^(1/2) while the cap mu F_n falls as (dn'/dn)^(3/2), so the trial force
//    stays above the cap iff k_t u_t dt > -mu F_n |d dn| / dn, i.e. u_t > -(2 / (3 kappa)) mu |v_n|
//    (the elastic recovery may run the contact point backwards while still sliding). Linear in |v_n|,
//    so it binds at separation, |v_n| = v_n0: tan(theta) >= mu (7 - 2 / (3 kappa)).
//  - Maw, Barber & Fawcett (1976), full Mindlin-Deresiewicz partial slip, gross slip throughout for
//    psi_1 >= 4 chi - 1 with psi_1 = kappa tan(theta) / mu, 4 chi = 7 kappa for a solid sphere
//    (Thornton's normalisation): tan(theta) >= mu (7 - 1 / kappa). Quoted for comparison only: this
//    engine's spring is not their partial-slip model, so its threshold lies between theirs and the
//    rigid-body value.
double tan_rigid() { return 3.5 * kMu * 2.0; }
double tan_engine() { return kMu * (7.0 - 2.0 / (3.0 * kappa())); }
double tan_maw() { return kMu * (7.0 - 1.0 / kappa()); }

}  // namespace

TEST(ObliqueImpact, GrossSlidingMatchesRigidBodyImpulses) {
  // Above every threshold (tan 70 deg = 2.75 > 2.1) the contact slides throughout: the tangential
  // impulse is mu times the normal one, so with e = 1 the rigid-body results hold exactly whatever the
  // compliance: v_t' = v_t - mu (1+e) v_n, w' = 5 mu (1+e) v_n / (2R), tan(rebound) = v_t' / (e v_n).
  // 1 %: the bound; the residuals are the undamped rebound error (~1e-7) and round-off.
  for (double deg : {70.0, 75.0, 80.0, 85.0}) {
    const Rebound r = impact(deg * kPi / 180.0);
    const double e = 1.0;
    const double vt_pred = r.vt0 - kMu * (1 + e) * r.vn0;
    const double spin_pred = 5.0 * kMu * (1 + e) * r.vn0 / (2.0 * kRadius);
    const double angle_pred = std::atan(vt_pred / (e * r.vn0));
    const double angle = std::atan(r.vt / r.vn);
    std::printf("  %4.1f deg: v_t' %.6f (pred %.6f), w' %.4f (pred %.4f) rad/s, rebound %.4f deg (pred %.4f), "
                "e_n %.7f, impulse ratio %.12f\n",
                deg, r.vt, vt_pred, r.spin, spin_pred, angle * 180 / kPi, angle_pred * 180 / kPi, r.vn / r.vn0,
                r.impulse_ratio);
    EXPECT_NEAR(r.vn / r.vn0, 1.0, 1e-4);  // normal rebound elastic (see HertzImpact)
    EXPECT_NEAR(r.vt / vt_pred, 1.0, 0.01);
    EXPECT_NEAR(r.vt / r.vt0, vt_pred / r.vt0, 0.01);  // tangential restitution of the centre velocity
    EXPECT_NEAR(r.spin / spin_pred, 1.0, 0.01);
    EXPECT_NEAR(angle / angle_pred, 1.0, 0.01);
    EXPECT_NEAR(r.impulse_ratio, 1.0, 1e-3);
  }
}

TEST(ObliqueImpact, StickSlipTransition) {
  std::printf("  kappa = 4 G*/E* = %.4f; threshold tan(theta): rigid %.4f (%.2f deg), this law %.4f (%.2f deg), "
              "Maw et al. %.4f (%.2f deg)\n",
              kappa(), tan_rigid(), std::atan(tan_rigid()) * 180 / kPi, tan_engine(),
              std::atan(tan_engine()) * 180 / kPi, tan_maw(), std::atan(tan_maw()) * 180 / kPi);
  for (double t : {0.2, 0.5, 1.0, 1.5, 1.7, 1.8, 1.85, 1.9, 2.0, 2.1, 2.5}) {
    const Rebound r = impact(std::atan(t));
    std::printf("  tan %.3f: impulse ratio %.9f, v_t'/v_t %.6f, contact-point u_t' %.6f m/s\n", t, r.impulse_ratio,
                r.vt / r.vt0, r.vt - kRadius * r.spin);
  }
  // Bisection for the measured threshold: the largest tan(theta) at which the impulse ratio falls below
  // 1 (sliding throughout gives 1 to round-off, ~1e-13).
  double lo = 1.0, hi = 2.5;
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    (impact(std::atan(mid)).impulse_ratio < 1.0 - 1e-9 ? lo : hi) = mid;
  }
  const double measured = hi;
  std::printf("  measured threshold tan(theta) = %.5f (%.3f deg): %+.1e of this law's prediction, %+.1e of the "
              "rigid-body one, %+.1e of Maw et al.'s\n",
              measured, std::atan(measured) * 180 / kPi, measured / tan_engine() - 1, measured / tan_rigid() - 1,
              measured / tan_maw() - 1);
  // The measured change from sticking to sliding lies within 1 % of this law's own prediction (the
  // continuum analysis above; the discrete steps shift it by O(dt / t_c) = 1e-3 at most, measured 2e-5).
  EXPECT_NEAR(measured / tan_engine(), 1.0, 0.01);
  // It is not the rigid-body threshold (10 % lower) and lies above the partial-slip one of Maw et al.:
  // the tangential compliance lets the contact slide throughout for 1.88 < tan(theta) < 2.1 although
  // the rigid-body theory predicts that it ends rolling there.
  EXPECT_LT(measured, 0.95 * tan_rigid());
  EXPECT_GT(measured, tan_maw());

  // Above the threshold: impulse ratio 1 (within 1e-3; it is 1 to round-off) and the gross-sliding
  // rebound v_t' = v_t - mu (1+e) v_n (1 %), including 1.9 and 2.0 where the rigid-body theory would give
  // v_t' = 5/7 v_t instead.
  for (double t : {1.01 * tan_engine(), 1.9, 2.0, 2.1, 2.5, 3.0}) {
    const Rebound r = impact(std::atan(t));
    EXPECT_NEAR(r.impulse_ratio, 1.0, 1e-3) << "tan(theta) = " << t;
    EXPECT_NEAR((r.vt / r.vt0) / (1.0 - 2.0 * kMu / t), 1.0, 0.01) << "tan(theta) = " << t;
  }
  // Well below it (at most ~half the threshold angle's tangent) the contact sticks for much of the impact:
  // the tangential impulse falls clearly short of mu times the normal one (measured 0.03-0.62).
  for (double t : {0.2, 0.5, 1.0}) EXPECT_LT(impact(std::atan(t)).impulse_ratio, 0.7) << "tan(theta) = " << t;
}
