// The complete contact law of docs/physics.md, composed from its sub-models (one header each):
//   hertz_normal.hpp (or linear_spring_dashpot.hpp), viscous_damping.hpp, mindlin_tangential.hpp,
//   rolling_resistance.hpp; the pair's model (contact_model.hpp) sets the stiffnesses' shape.
// A stateless kernel: (pair parameters, contact geometry, history&) -> forces, torques and the energy
// dissipated this step. It knows nothing of neighbour lists, walls, files or threads.
//
// Conventions: n points from j (or the wall) to i; v_rel is the velocity of i's contact point relative
// to j's; the force returned acts on i and its opposite on j. Torques: T_i = -R_i (n x F_t) and
// T_j = -R_j (n x F_t) (both contact points sit on the segment between the centres, so the lever arms
// -R_i n and +R_j n carry F_t and -F_t into the same sense; the opposite sign for T_j, which some
// statements of the law print, would not conserve angular momentum). Sliding: when the trial spring force
// exceeds mu_s F_cn it is scaled onto that limit and the contact transmits exactly Coulomb friction (no
// tangential damping on top); the work of that force on the slip is booked as sliding dissipation.
#pragma once

#include <algorithm>
#include <cmath>

#include "sigran/contact/contact_model.hpp"
#include "sigran/contact/hertz_normal.hpp"
#include "sigran/contact/mindlin_tangential.hpp"
#include "sigran/contact/pair_table.hpp"
#include "sigran/contact/rolling_resistance.hpp"
#include "sigran/contact/viscous_damping.hpp"

namespace sigran {

struct ContactGeometry {
  Vec3 normal;               // unit vector from j to i
  double overlap = 0.0;      // m, > 0
  Vec3 v_rel;                // m/s, contact-point velocity of i relative to j
  Vec3 w_rel;                // rad/s, w_i - w_j (wall: w_i)
  double r_eff = 0.0;        // R*, m
  double m_eff = 0.0;        // m*, kg
  double inertia_eff = 0.0;  // I*, kg m^2
  // Multiplies both damping coefficients: 1 for the explicit dashpot; below 1 where the integration
  // treats the damping of a stiffly damped particle implicitly (Simulation::DampingIntegration).
  double damping_scale = 1.0;
};

struct ContactForces {
  Vec3 force;                     // N, on i
  Vec3 n_cross_ft;                // N, n x F_t; torque on i is -R_i times it, on j -R_j times it
  Vec3 rolling_torque;            // N m, on i (opposite on j)
  double elastic_normal = 0.0;    // N, |F_cn|
  double normal = 0.0;            // N, F_cn + F_dn clamped at zero
  double dissipated_sliding = 0.0;  // J this step
  double dissipated_damping = 0.0;  // J this step (normal + tangential)
  double dissipated_rolling = 0.0;  // J this step
  // N s/m, c_n + (1 + m R^2 / I) c_t = c_n + 3.5 c_t unscaled: what this contact adds to the damping
  // rate of each of its particles (the rate of a solid sphere's contact-point velocity under c_t is
  // c_t (1/m + R^2/I) = 3.5 c_t / m), summed per particle for the implicit damping integration.
  double damping_load = 0.0;
  bool sliding = false;
};

// Always inlined: called once per contact from the force loops, where a call (and the returned struct on
// the stack) cost about a third of the pair loop (perf, dense_bed 20k).
[[gnu::always_inline]] inline ContactForces contact_force(const PairConstants& c, const ContactGeometry& g,
                                                         TangentialHistory& h, double dt) {
  const PairParams& p = c.params;
  ContactForces out;
  const Vec3& n = g.normal;
  const double dn = g.overlap;
  // sqrt(R*) and sqrt(dn) serve K_n, k_s and k_t; c_t follows from sqrt(m* k_s) (PairConstants).
  const double sqrt_r = std::sqrt(g.r_eff), sqrt_dn = std::sqrt(dn);
  // The model's stiffness shape (a select: the batch loop stays vectorised): Hertz-Mindlin's grow as
  // sqrt(R* dn), the linear model's are constant.
  const bool hertzian = c.hertzian != 0.0;

  // Normal: Hertz (or linear) spring + viscous damping, never attractive.
  const double ks_hertz = c.normal_stiffness_coefficient * sqrt_r * sqrt_dn;  // F_cn / dn = K_n sqrt(dn)
  const double ks = hertzian ? ks_hertz : c.normal_stiffness_coefficient;
  const double fn_el = ks * dn;                                        // K_n dn^(3/2)
  const double vn = dot(g.v_rel, n);
  const double sqrt_mks = std::sqrt(g.m_eff * ks);
  const double cn = c.normal_damping_per_sqrt_mk * sqrt_mks * g.damping_scale;  // 2 beta_n sqrt(m* k_s)
  const double fn = std::max(fn_el - cn * vn, 0.0);
  const double fn_damp = fn - fn_el;  // the damping force actually applied
  out.elastic_normal = fn_el;
  out.normal = fn;

  // Tangential: Mindlin spring with history, viscous damping, Coulomb limit.
  const Vec3 vt = g.v_rel - vn * n;
  const double kt_mindlin = c.tangential_stiffness_coefficient * sqrt_r * sqrt_dn;  // 8 G* sqrt(R* dn)
  const double kt = hertzian ? kt_mindlin : c.tangential_stiffness_coefficient;
  double stiffness_loss = 0.0;
  const Vec3 carried = mindlin::carried_spring_force(h, n, kt, stiffness_loss);
  const Vec3 spring = carried - (kt * dt) * vt;
  const double limit = p.sliding_friction * fn_el;
  const double spring2 = norm2(spring);
  // Selects, not branches, so that the loop over a batch of contacts vectorises (pair_forces).
  const bool sliding = spring2 > limit * limit;
  const double spring_mag = std::sqrt(spring2);
  const Vec3 limited = (limit / (sliding ? spring_mag : 1.0)) * spring;
  h.spring_force = select(sliding, limited, spring);
  out.sliding = sliding;
  // Work on this step's slip (F* - F_lim) / k_t by the force, trapezoidal between the carried and
  // the limited spring force: that is exactly the work the kick-drift-kick integrator does.
  // (1 / k_t: the division carried_spring_force makes too; the divider bounds a batch of contacts.)
  out.dissipated_sliding = sliding ? 0.5 * dot(carried + limited, spring - limited) * (1.0 / kt) : 0.0;
  const double ct = c.tangential_damping_per_sqrt_mk * sqrt_mks * g.damping_scale;  // 2 beta_t sqrt(m* k_t)
  out.damping_load = (c.normal_damping_per_sqrt_mk + 3.5 * c.tangential_damping_per_sqrt_mk) * sqrt_mks;
  const Vec3 ft_damp = select(sliding, Vec3{}, -ct * vt);  // no damping on top of Coulomb
  const Vec3 ft = h.spring_force + ft_damp;
  out.dissipated_sliding += stiffness_loss;
  h.stiffness = kt;

  out.force = fn * n + ft;
  out.n_cross_ft = cross(n, ft);
  // A force applied at step k does F_k . v_k dt of work in kick-drift-kick, v_k being the mean of the
  // half-step velocities before and after it: book half of each damping force now (with v_{k-1/2}) and
  // half at the next step (with v_{k+1/2}), or when the contact opens (close_contact).
  const Vec3 damping_force = fn_damp * n + ft_damp;
  out.dissipated_damping = -0.5 * dt * dot(damping_force + h.damping_force, g.v_rel);
  h.damping_force = damping_force;

  // The rolling torque's work, booked as the damping's: half with w_{k-1/2} now, half with w_{k+1/2} at
  // the next step. Booked as |M| |w_r| dt (the spin before the kick), a capped torque, which stops the
  // relative spin within the step, counted twice the energy it removed (a sheared sample's books then
  // failed to close by up to half of the rolling term).
  const rolling::Result roll = rolling::resistance(p.rolling_friction, fn_el, g.w_rel, g.inertia_eff, dt);
  out.rolling_torque = roll.torque_on_i;
  out.dissipated_rolling = -0.5 * dt * dot(roll.torque_on_i + h.rolling_torque, g.w_rel);
  h.rolling_torque = roll.torque_on_i;
  return out;
}

// The same from the pair's parameters (tests, one-off evaluations): derives the constants first.
inline ContactForces contact_force(const PairParams& p, const ContactGeometry& g, TangentialHistory& h, double dt) {
  return contact_force(pair_constants(p), g, h, dt);
}

// A contact that opens this step: the second half of its last damping and rolling work (J), with the
// current v_rel and w_rel.
struct ClosedContact {
  double damping = 0.0, rolling = 0.0;
};
inline ClosedContact close_contact(TangentialHistory& h, const Vec3& v_rel, const Vec3& w_rel, double dt) {
  const ClosedContact c{-0.5 * dt * dot(h.damping_force, v_rel), -0.5 * dt * dot(h.rolling_torque, w_rel)};
  h = {};
  return c;
}

}  // namespace sigran
