// Table-driven checks of one contact_force() call (contact/contact_law.hpp): Hertz normal force,
// normal damping and its clamp, Coulomb cap, tangential spring increment and damping, unloading
// rescale, projection of the stored force onto a rotated tangent plane, and the rolling-torque cap.
#include <gtest/gtest.h>

#include <cmath>
#include <ostream>
#include <string>
#include <vector>

#include "sigran/contact/contact_law.hpp"

using namespace sigran;

namespace {

// A glass-like pair: E* = 3.6e10 Pa, G* = 8.3e9 Pa; R* = 0.5 mm, m* = 5e-6 kg; dn = 1 um; dt = 1e-7 s.
// Then K_n = 4/3 E* sqrt(R*) = 1.0733126e9 N/m^1.5, F_cn = K_n dn^1.5 = 1.0733126 N and
// k_t = 8 G* sqrt(R* dn) = 1.4847491e6 N/m (the literals are checked in ClosedFormsOfTheTable).
constexpr double kE = 3.6e10, kG = 8.3e9, kR = 5e-4, kM = 5e-6, kDn = 1e-6, kDt = 1e-7;
const double kKn = 4.0 / 3.0 * kE * std::sqrt(kR);
const double kFn = kKn * kDn * std::sqrt(kDn);
const double kKt = 8.0 * kG * std::sqrt(kR * kDn);

struct Case {
  std::string name;
  PairParams params;
  ContactGeometry geometry;
  TangentialHistory history;  // before the call
  // Expected:
  Vec3 force, n_cross_ft, rolling_torque;
  Vec3 spring_after;  // stored F_ct after the call
  bool sliding = false;
};

// gtest prints a parameter in test names and failures: the case name, not its bytes.
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

PairParams pair(double mu = 0.5, double beta = 0.0, double mu_r = 0.0) {
  PairParams p;
  p.effective_youngs = kE;
  p.effective_shear = kG;
  p.sliding_friction = mu;
  p.rolling_friction = mu_r;
  p.damping_ratio_normal = beta;
  p.damping_ratio_tangential = beta;
  return p;
}

ContactGeometry geometry(const Vec3& n = {0, 0, 1}, const Vec3& v_rel = {}, const Vec3& w_rel = {}) {
  ContactGeometry g;
  g.normal = n;
  g.overlap = kDn;
  g.v_rel = v_rel;
  g.w_rel = w_rel;
  g.r_eff = kR;
  g.m_eff = kM;
  g.inertia_eff = 1e-12;  // kg m^2
  return g;
}

TangentialHistory stored(const Vec3& f, double k) {
  TangentialHistory h;
  h.spring_force = f;
  h.stiffness = k;
  return h;
}

std::vector<Case> cases() {
  std::vector<Case> c;
  const Vec3 z{0, 0, 1}, x{1, 0, 0};
  const Vec3 tilted{0.6, 0.0, 0.8};  // a unit normal off the axes

  {  // Hertz: F = K_n dn^1.5 along n, nothing else.
    Case k{"hertz_normal", pair(), geometry(z), {}, kFn * z, {}, {}, {}, false};
    c.push_back(k);
    Case t{"hertz_normal_tilted", pair(), geometry(tilted), {}, kFn * tilted, {}, {}, {}, false};
    c.push_back(t);
  }
  {  // Normal damping while approaching (v_n = -0.1 m/s): F = F_cn + c_n 0.1, c_n = 2 beta sqrt(m* k_s).
    const double cn = 2.0 * 0.5 * std::sqrt(kM * kKn * std::sqrt(kDn));
    Case k{"normal_damping", pair(0.5, 0.5), geometry(z, -0.1 * z), {}, (kFn + 0.1 * cn) * z, {}, {}, {}, false};
    c.push_back(k);
    // Separating at 10 m/s with beta = 1: F_cn - c_n v_n < 0, clamped at zero (never attractive).
    Case s{"normal_damping_clamped", pair(0.5, 1.0), geometry(z, 10.0 * z), {}, {}, {}, {}, {}, false};
    c.push_back(s);
  }
  {  // Fresh contact, small slip 1 mm/s along x: dF = -k_t v_t dt, below mu F_cn, sticks.
    const Vec3 vt = 1e-3 * x;
    const Vec3 ft = -(kKt * kDt) * vt;
    Case k{"tangential_spring_increment", pair(), geometry(z, vt), {}, kFn * z + ft, cross(z, ft), {}, ft, false};
    c.push_back(k);
    // With damping (beta = 0.3): F_t = spring - c_t v_t, c_t = 2 beta sqrt(m* k_t); the history keeps
    // the spring part only. The normal part has no normal velocity, hence no normal damping.
    const double ct = 2.0 * 0.3 * std::sqrt(kM * kKt);
    const Vec3 ftd = ft - ct * vt;
    Case d{"tangential_damping", pair(0.5, 0.3), geometry(z, vt), {}, kFn * z + ftd, cross(z, ftd), {}, ft, false};
    c.push_back(d);
    // Slip 1 mm/s plus an approach of 0.1 m/s: the normal velocity leaves the tangential part alone.
    const double cn = 2.0 * 0.3 * std::sqrt(kM * kKn * std::sqrt(kDn));
    Case m{"tangential_with_normal_motion", pair(0.5, 0.3), geometry(z, vt - 0.1 * z), {},
           (kFn + 0.1 * cn) * z + ftd, cross(z, ftd), {}, ft, false};
    c.push_back(m);
  }
  {  // Coulomb cap: slip 10 m/s gives a trial 1.48 N > mu F_cn = 0.32 N: exactly mu F_cn against the
     // slip, no tangential damping on top (beta = 0.5 here), and the history holds the capped force.
    const Vec3 ft = -(0.3 * kFn) * x;
    Case k{"coulomb_cap", pair(0.3, 0.5), geometry(z, 10.0 * x), {}, kFn * z + ft, cross(z, ft), {}, ft, true};
    c.push_back(k);
    // The cap follows the direction of the trial force, here a stored force plus a transverse slip.
    const Vec3 f0{0.4, 0.0, 0.0};
    const Vec3 trial = f0 - (kKt * kDt) * Vec3{0.0, 2.0, 0.0};
    const Vec3 capped = (0.3 * kFn / norm(trial)) * trial;
    Case d{"coulomb_cap_direction", pair(0.3), geometry(z, {0.0, 2.0, 0.0}), stored(f0, kKt), kFn * z + capped,
           cross(z, capped), {}, capped, true};
    c.push_back(d);
  }
  {  // Loading (k_t grew since the last step): the stored force is carried unchanged.
    const Vec3 f0{0.1, -0.05, 0.0};
    Case k{"history_loading_kept", pair(), geometry(z), stored(f0, 0.5 * kKt), kFn * z + f0, cross(z, f0), {}, f0, false};
    c.push_back(k);
    // Unloading (k_t(old) = 2 k_t): rescaled by k_t / k_t(old) = 1/2.
    const Vec3 half = 0.5 * f0;
    Case u{"history_unloading_rescaled", pair(), geometry(z), stored(f0, 2.0 * kKt), kFn * z + half, cross(z, half), {},
           half, false};
    c.push_back(u);
  }
  {  // Rotated tangent plane: the stored force (tangent to the old normal z) is projected onto the plane
     // normal to the new n = (0.6, 0, 0.8) and stretched back to its magnitude:
     // f - (f.n) n = (0.05,0,0) - 0.03 (0.6,0,0.8) = (0.032, 0, -0.024), |.| = 0.04 -> (0.04, 0, -0.03).
    const Vec3 f0{0.05, 0.0, 0.0};
    const Vec3 carried{0.04, 0.0, -0.03};
    Case k{"history_projected_onto_rotated_plane", pair(), geometry(tilted), stored(f0, kKt), kFn * tilted + carried,
           cross(tilted, carried), {}, carried, false};
    c.push_back(k);
    // A stored force with a normal component against the same normal: (0.03, 0, 0.04) has magnitude
    // 0.05; its tangential part (0.03, 0, 0) is stretched to 0.05.
    Case z2{"history_normal_component_removed", pair(), geometry(z), stored({0.03, 0.0, 0.04}, kKt),
            kFn * z + Vec3{0.05, 0.0, 0.0}, cross(z, Vec3{0.05, 0.0, 0.0}), {}, {0.05, 0.0, 0.0}, false};
    c.push_back(z2);
  }
  {  // Rolling resistance: M = -mu_r F_cn w/|w| while below the cap I* |w| / dt.
    const double mu_r = 1e-5;  // mu_r F_cn = 1.07e-5 N m
    Case k{"rolling_torque", pair(0.5, 0.0, mu_r), geometry(z, {}, {0.0, 100.0, 0.0}), {}, kFn * z, {},
           {0.0, -mu_r * kFn, 0.0}, {}, false};
    c.push_back(k);
    // |w| = 0.1 rad/s: cap I* |w| / dt = 1e-12 x 0.1 / 1e-7 = 1e-6 N m < 1.07e-5 N m: the torque
    // stops the relative rotation and no more. Along w = (0.06, 0, 0.08).
    Case p{"rolling_torque_capped", pair(0.5, 0.0, mu_r), geometry(z, {}, {0.06, 0.0, 0.08}), {}, kFn * z, {},
           -1e-6 * Vec3{0.6, 0.0, 0.8}, {}, false};
    c.push_back(p);
  }
  return c;
}

class ContactLawCase : public ::testing::TestWithParam<Case> {};

void expect_vec_near(const Vec3& got, const Vec3& want, double scale, const char* what) {
  // 1e-12 of the case's force scale: each expected value is the same closed form evaluated in another
  // order, so only round-off (a few ulp) separates them.
  const double tol = 1e-12 * scale;
  EXPECT_NEAR(got.x, want.x, tol) << what;
  EXPECT_NEAR(got.y, want.y, tol) << what;
  EXPECT_NEAR(got.z, want.z, tol) << what;
}

}  // namespace

TEST(ContactLaw, ClosedFormsOfTheTable) {
  EXPECT_NEAR(kKn, 1.0733126292e9, 1.0);
  EXPECT_NEAR(kFn, 1.0733126292, 1e-9);
  EXPECT_NEAR(kKt, 1.4847491371e6, 1e-3);
}

TEST_P(ContactLawCase, SingleCall) {
  const Case& c = GetParam();
  TangentialHistory h = c.history;
  const ContactForces out = contact_force(c.params, c.geometry, h, kDt);
  expect_vec_near(out.force, c.force, kFn, "force");
  expect_vec_near(out.n_cross_ft, c.n_cross_ft, kFn, "n x F_t");
  expect_vec_near(out.rolling_torque, c.rolling_torque, kFn * kR, "rolling torque");
  expect_vec_near(h.spring_force, c.spring_after, kFn, "stored spring force");
  EXPECT_EQ(out.sliding, c.sliding);
  EXPECT_NEAR(out.elastic_normal, kFn, 1e-12 * kFn);
  EXPECT_NEAR(out.normal, dot(c.force, c.geometry.normal), 1e-12 * kFn);
  EXPECT_NEAR(h.stiffness, kKt, 1e-12 * kKt);  // the history records this step's k_t
  // Invariants: the stored spring force lies in the tangent plane and within the Coulomb limit.
  EXPECT_LE(norm(h.spring_force), c.params.sliding_friction * kFn * (1.0 + 1e-12));
  EXPECT_NEAR(dot(h.spring_force, c.geometry.normal), 0.0, 1e-12 * kFn);
}

INSTANTIATE_TEST_SUITE_P(Table, ContactLawCase, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& param_info) { return param_info.param.name; });

TEST(ContactLaw, TorquesOnBothSpheresConserveAngularMomentum) {
  // contact_law.hpp's convention: T_i = -R_i (n x F_t), T_j = -R_j (n x F_t) (docs/physics.md; the
  // opposite sign of T_j that some statements print is wrong). About the contact point C = x_i - R_i n = x_j
  // + R_j n the forces +-F act at C, so the total angular momentum change about any point is (x_i - C) x F +
  // (x_j - C) x (-F) + T_i + T_j = 0.
  TangentialHistory h;
  const ContactForces out = contact_force(pair(0.5, 0.2), geometry({0, 0, 1}, {1e-3, 2e-3, 0.0}), h, kDt);
  const double ri = 1e-3, rj = 1e-3;  // R* = 0.5 mm
  const Vec3 n{0, 0, 1};
  const Vec3 ti = -ri * out.n_cross_ft, tj = -rj * out.n_cross_ft;
  const Vec3 ft = out.force - dot(out.force, n) * n;
  const Vec3 total = cross(-ri * n, ft) + cross(rj * n, -ft);  // lever arms from the centres to C
  expect_vec_near(total, ti + tj, kFn * ri, "torque = lever arm x force");
  EXPECT_GT(norm(ti), 0.0);
}
