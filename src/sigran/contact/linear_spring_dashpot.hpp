// The linear spring-dashpot contact of PFC's linear model: F_cn = k_n dn, F_ct with a constant k_t, the
// dashpots c = 2 beta sqrt(m* k), and the same Coulomb and rolling sub-models as Hertz-Mindlin.
// Here: its closed forms (force, energy, critical time step) and the exact restitution of its no-tension
// dashpot, which the kernel (contact_law.hpp) uses since the total normal force is clamped at zero.
#pragma once

namespace sigran::linear {

inline double elastic_force(double normal_stiffness, double overlap) { return normal_stiffness * overlap; }
inline double elastic_energy(double normal_stiffness, double overlap) {
  return 0.5 * normal_stiffness * overlap * overlap;
}

// sqrt(m / max(k_n, 3.5 k_t)), s: the inverse angular frequency of a particle of mass m on one contact,
// of its normal mode (k_n / m) or its tangential one (k_t (1/m + R^2/I) = 3.5 k_t / m for a solid sphere;
// equal at the default k_t = 2/7 k_n). 0.2 of it (the default fraction) keeps omega dt below 2, the bound
// of kick-drift-kick, for up to about 25 contacts of equal particles (omega^2 <= 4 z k / m for z contacts).
double critical_time_step(double mass, double normal_stiffness, double tangential_stiffness);

// Restitution of a linear spring-dashpot contact whose total normal force may not pull (a no-tension
// dashpot: the contact ends when k_n dn + c_n d(dn)/dt first returns to zero, before dn does). With
// omega^2 = k_n / m*, beta < 1, s = sqrt(1 - beta^2): the force vanishes at the phase
// theta = atan2(2 beta s, 2 beta^2 - 1) of omega s t, and e = -exp(-beta theta / s) (cos theta -
// beta / s sin theta). e(0) = 1, e(1 / sqrt 2) = exp(-pi / 2), and e falls to exp(-2) = 0.135 as beta -> 1
// (Schwager & Poeschel 2007, Granul. Matter 9, 465, whose tension-free case this is).
double restitution_from_damping_ratio(double beta);
// The inverse on (exp(-2), 1] (bisection on beta in [0, 1)); below exp(-2) the contact is overdamped.
double damping_ratio_from_restitution(double e);
constexpr double kSmallestRestitution = 0.1353352832366127;  // exp(-2): beta -> 1

}  // namespace sigran::linear
