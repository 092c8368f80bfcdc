// Damping ratio <-> coefficient of restitution for the damped Hertz contact of docs/physics.md.
//
// With F = K dn^(3/2) + 2 beta sqrt(m* K) dn^(1/4) d(dn)/dt, scaling dn by the maximum elastic
// overlap and t by the matching contact time gives X'' = -X^(3/2) - 2 beta X^(1/4) X', which holds no
// impact speed: the restitution depends on beta alone (Tsuji, Tanaka & Ishida 1992, Powder Technol. 71;
// Antypov & Elliott 2011, EPL 94, 50004). `restitution_from_damping_ratio` integrates that dimensionless
// equation (RK4, clamped force: the contact ends when the total normal force first returns to zero) and
// the inverse bisects it: the "exact Hertz" mapping.
//
// LIGGGHTS's model `hertz` instead uses the linear-spring formula beta_L = -ln e / sqrt(ln^2 e + pi^2)
// with gamma_n = 2 sqrt(5/6) beta_L sqrt(S_n m*), S_n = 2 E* sqrt(R* dn), and the same prefactor on the
// tangential stiffness S_t = 8 G* sqrt(R* dn). In our parameterisation that is beta_n = sqrt(5/4) beta_L
// and beta_t = sqrt(5/6) beta_L (see liggghts_damping_ratios).
#pragma once

namespace sigran {

double restitution_from_damping_ratio(double beta);
double damping_ratio_from_restitution(double e);

struct DampingRatios {
  double normal = 0.0;
  double tangential = 0.0;
};
DampingRatios liggghts_damping_ratios(double e);

}  // namespace sigran
