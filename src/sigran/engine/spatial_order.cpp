// Spatial orders of the particles and their permutation (see spatial_order.hpp).
#include "sigran/engine/spatial_order.hpp"

#include <algorithm>
#include <cmath>

namespace sigran {

std::vector<std::int32_t> fine_order(const Particles& p, const Domain& domain, double skin) {
  const std::size_t n = p.size();
  std::vector<std::int32_t> old_of_new(n);
  for (std::size_t k = 0; k < n; ++k) old_of_new[k] = static_cast<std::int32_t>(k);
  if (n == 0) return old_of_new;
  double diameters = 0.0;
  for (double r : p.radius) diameters += 2.0 * r;
  const double cell = diameters / static_cast<double>(n) + skin;
  Vec3 lo = p.position[0], hi = p.position[0];
  for (const Vec3& x : p.position)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], x[k]), hi[k] = std::max(hi[k], x[k]);
  for (int k = 0; k < 3; ++k)
    if (domain.periodic[k]) lo[k] = domain.lo[k], hi[k] = domain.hi[k];
  int axes[3] = {0, 1, 2};  // slowest first
  std::stable_sort(axes, axes + 3, [&](int a, int b) { return hi[a] - lo[a] > hi[b] - lo[b]; });
  std::uint64_t cells[3];
  for (int k = 0; k < 3; ++k) {
    const double span = (hi[k] - lo[k]) / cell;
    cells[k] = span > 0.0 ? static_cast<std::uint64_t>(std::min(span, 1e6)) + 1 : 1;  // key below 2^60
  }
  std::vector<std::uint64_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t c = 0;
    for (int a : axes) {
      // Clamped, and a non-finite position (a blown-up run) to cell 0: the cast would be undefined.
      const double x = std::floor((p.position[i][a] - lo[a]) / cell);
      c = c * cells[a] +
          (x > 0.0 ? static_cast<std::uint64_t>(std::min(x, static_cast<double>(cells[a] - 1))) : 0);
    }
    key[i] = c;
  }
  std::stable_sort(old_of_new.begin(), old_of_new.end(),
                   [&](std::int32_t a, std::int32_t b) { return key[a] < key[b]; });
  return old_of_new;
}

void permute_particles(Particles& p, const std::vector<std::int32_t>& old_of_new) {
  // Every array of Particles, each once: one added there must be added here (the size check says so).
  static_assert(sizeof(Particles) == 13 * sizeof(std::vector<double>),
                "permute_particles: permute every array");
  for (auto* v : {&p.position, &p.velocity, &p.angular_velocity, &p.force, &p.torque, &p.rotation})
    permute(*v, old_of_new);
  for (auto* v :
       {&p.dissipated_sliding, &p.dissipated_rolling, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia})
    permute(*v, old_of_new);
  permute(p.material, old_of_new);
}

}  // namespace sigran
