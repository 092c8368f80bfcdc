// Mindlin tangential spring with history (seed eq. 5), incremental form of docs/physics.md:
//   k_t = 8 G* sqrt(R* dn); dF = -k_t v_t dt; the stored force is carried onto the current tangent plane
//   every step (projected, magnitude kept) and rescaled by k_t(new)/k_t(old) when the overlap decreases,
//   so that loading-unloading cycles of an elastic contact neither create nor destroy energy.
// History layout: the stored spring force and the k_t of the previous step (0 = fresh contact), and the
// last step's damping force and rolling torque (for the books).
#pragma once

#include <cmath>

#include "sigran/core/vec3.hpp"

namespace sigran {

struct TangentialHistory {
  Vec3 spring_force;       // N, F_ct of the last step
  double stiffness = 0.0;  // N/m, k_t of the last step; 0 means the contact is new
  // N, damping force applied last step: its work is booked half then and half this step (see
  // contact_law.hpp), which is exact for the kick-drift-kick integrator.
  Vec3 damping_force;
  // N m, rolling torque on i applied last step: its work is booked the same way (half then, half now).
  Vec3 rolling_torque;
};

namespace mindlin {

inline double stiffness(double effective_shear, double r_eff, double overlap) {
  return 8.0 * effective_shear * std::sqrt(r_eff * overlap);
}

// Carries the stored force onto the plane normal to n and applies the unloading rescale.
// `stiffness_loss` receives the stored energy |F|^2/(2k) that the change of k_t removes (J, >= 0):
// at fixed force when loading, by the rescale when unloading. It stands for Mindlin's micro-slip under
// a varying normal load and is booked with the sliding dissipation, so that the books close.
// Without branches (selects only), so that a loop over contacts vectorises; every value taken is computed
// exactly as the branching form computed it.
[[gnu::always_inline]] inline Vec3 carried_spring_force(const TangentialHistory& h, const Vec3& n, double kt,
                                                       double& stiffness_loss) {
  Vec3 f = h.spring_force;
  const double before2 = norm2(f);
  const bool carries = h.stiffness != 0.0 && before2 != 0.0;  // a new contact, or one with no spring yet
  f -= dot(f, n) * n;
  const double after2 = norm2(f);
  const double rotate = after2 > 0.0 ? std::sqrt(before2 / (after2 > 0.0 ? after2 : 1.0)) : 1.0;
  f *= rotate;
  const double inv_old = 1.0 / (carries ? h.stiffness : 1.0);  // one division for the ratio and the loss
  const bool softer = kt < h.stiffness;
  const double ratio = kt * inv_old;
  f *= softer ? ratio : 1.0;
  const double loss = softer ? 0.5 * before2 * (1.0 - ratio) * inv_old : 0.5 * before2 * (inv_old - 1.0 / kt);
  stiffness_loss = carries ? loss : 0.0;
  return select(carries, f, Vec3{});
}

}  // namespace mindlin
}  // namespace sigran
