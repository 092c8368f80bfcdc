// Viscous contact damping (seed eqs. 4-5, made dimensionally consistent in docs/physics.md):
// c = 2 beta sqrt(m* k) with k the secant normal stiffness k_s (normal) or the Mindlin k_t (tangential).
// beta = 1 is the seed's printed formula; it gives a binary-impact restitution of about 0.16.
#pragma once

#include <cmath>

namespace sigran::damping {

inline double coefficient(double beta, double m_eff, double stiffness) {  // N s/m
  return 2.0 * beta * std::sqrt(m_eff * stiffness);
}

}  // namespace sigran::damping
