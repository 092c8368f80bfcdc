// Hertz normal contact (seed eqs. 3-4): F_cn = K_n dn^(3/2), K_n = 4/3 E* sqrt(R*).
// Also the stored elastic energy 2/5 K_n dn^(5/2), and the secant stiffness k_s = F_cn / dn that the
// damping and the time-step rule use, and the Rayleigh time step, the model's critical time step.
#pragma once

#include <cmath>
#include <numbers>

#include "sigran/core/material.hpp"

namespace sigran::hertz {

inline double stiffness_coefficient(double effective_youngs, double r_eff) {  // K_n, N/m^1.5
  return 4.0 / 3.0 * effective_youngs * std::sqrt(r_eff);
}
inline double elastic_force(double kn, double overlap) { return kn * overlap * std::sqrt(overlap); }
inline double elastic_energy(double kn, double overlap) {
  return 0.4 * kn * overlap * overlap * std::sqrt(overlap);
}

}  // namespace sigran::hertz

namespace sigran {
// Rayleigh time step of a sphere: pi R sqrt(rho / G) / (0.1631 nu + 0.8766).
inline double rayleigh_time_step(double radius, const Material& m) {
  return std::numbers::pi * radius * std::sqrt(m.density / m.shear_modulus) /
         (0.1631 * m.poisson_ratio + 0.8766);
}
}  // namespace sigran
