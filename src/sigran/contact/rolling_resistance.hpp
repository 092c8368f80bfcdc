// Constant-torque rolling resistance (seed eq. 2): M_i = -mu_r |F_cn| w_r / |w_r|, w_r = w_i - w_j,
// mu_r a length (m). The magnitude is capped at I* |w_r| / dt (I* = I_i I_j / (I_i + I_j)): that torque
// alone brings the relative rotation exactly to rest over one step of the kick-drift-kick integrator,
// so the torque can never reverse w_r and chatter around zero. Its work is booked by the caller
// (contact_law.hpp), trapezoidally over the step: the torque alone removes only half of what
// |M| |w_r| dt would count once the cap is reached (the relative spin falls from w_r to 0 in the step).
#pragma once

#include <algorithm>
#include <cmath>

#include "sigran/core/vec3.hpp"

namespace sigran::rolling {

struct Result {
  Vec3 torque_on_i;  // N m; -torque_on_i acts on j
};

// Without branches (see carried_spring_force): no torque without mu_r or without relative spin.
[[gnu::always_inline]] inline Result resistance(double mu_r, double elastic_normal_force, const Vec3& w_rel,
                                               double inertia_eff, double dt) {
  Result r;
  const double w2 = norm2(w_rel);
  const bool active = mu_r > 0.0 && w2 != 0.0;
  const double w = std::sqrt(w2);
  const double magnitude = std::min(mu_r * elastic_normal_force, inertia_eff * w / dt);  // not fmin: a libm call
  const Vec3 torque = (-magnitude / (active ? w : 1.0)) * w_rel;
  r.torque_on_i = select(active, torque, Vec3{});
  return r;
}

}  // namespace sigran::rolling
