// Hertz normal contact (seed eqs. 3-4): F_cn = K_n dn^(3/2), K_n = 4/3 E* sqrt(R*).
// Also the stored elastic energy 2/5 K_n dn^(5/2), and the secant stiffness k_s = F_cn / dn that the
// damping and the time-step rule use.
#pragma once

#include <cmath>

namespace sigran::hertz {

inline double stiffness_coefficient(double effective_youngs, double r_eff) {  // K_n, N/m^1.5
  return 4.0 / 3.0 * effective_youngs * std::sqrt(r_eff);
}
inline double elastic_force(double kn, double overlap) { return kn * overlap * std::sqrt(overlap); }
inline double elastic_energy(double kn, double overlap) {
  return 0.4 * kn * overlap * overlap * std::sqrt(overlap);
}

}  // namespace sigran::hertz
