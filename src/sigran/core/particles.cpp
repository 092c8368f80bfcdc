// Particle store: construction of one sphere and its derived constants.
#include "sigran/core/particles.hpp"

#include <numbers>

namespace sigran {

std::size_t Particles::add(const Vec3& x, const Vec3& v, const Vec3& w, double r, double density,
                           int32_t mat) {
  const double m = 4.0 / 3.0 * std::numbers::pi * r * r * r * density;
  position.push_back(x);
  velocity.push_back(v);
  angular_velocity.push_back(w);
  force.push_back({});
  torque.push_back({});
  rotation.push_back({});
  dissipated_sliding.push_back(0.0);
  dissipated_rolling.push_back(0.0);
  radius.push_back(r);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / (0.4 * m * r * r));
  material.push_back(mat);
  return radius.size() - 1;
}

}  // namespace sigran
