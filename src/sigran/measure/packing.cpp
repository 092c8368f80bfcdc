// Packing measurements (see packing.hpp).
#include "sigran/measure/packing.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace sigran {

double solid_fraction(const Particles& p, const Vec3& lo, const Vec3& hi, int per_axis) {
  const std::size_t n3 = static_cast<std::size_t>(per_axis) * per_axis * per_axis;
  std::vector<char> covered(n3, 0);
  double h[3];
  for (int k = 0; k < 3; ++k) h[k] = (hi[k] - lo[k]) / per_axis;
  // Lattice point (a, b, c) sits at lo + (index + 1/2) h.
  auto index_range = [&](double centre, double r, int k, int& first, int& last) {
    first = std::max(0, static_cast<int>(std::ceil((centre - r - lo[k]) / h[k] - 0.5)));
    last = std::min(per_axis - 1, static_cast<int>(std::floor((centre + r - lo[k]) / h[k] - 0.5)));
  };
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3& x = p.position[i];
    const double r = p.radius[i];
    int a0, a1, b0, b1, c0, c1;
    index_range(x.x, r, 0, a0, a1);
    index_range(x.y, r, 1, b0, b1);
    index_range(x.z, r, 2, c0, c1);
    for (int c = c0; c <= c1; ++c)
      for (int b = b0; b <= b1; ++b)
        for (int a = a0; a <= a1; ++a) {
          const Vec3 q{lo.x + (a + 0.5) * h[0], lo.y + (b + 0.5) * h[1], lo.z + (c + 0.5) * h[2]};
          if (norm2(q - x) <= r * r) covered[(static_cast<std::size_t>(c) * per_axis + b) * per_axis + a] = 1;
        }
  }
  std::size_t count = 0;
  for (char v : covered) count += static_cast<std::size_t>(v);
  return static_cast<double>(count) / static_cast<double>(n3);
}

double coordination_number(const Particles& p, const PairList& pairs, const Domain& domain, bool rattler_free) {
  std::vector<int> contacts(p.size(), 0);
  for (std::size_t i = 0; i + 1 < pairs.offsets.size(); ++i)
    for (int32_t k = pairs.offsets[i]; k < pairs.offsets[i + 1]; ++k) {
      const int32_t j = pairs.neighbors[k];
      const double gap = norm(domain.minimum_image(p.position[i] - p.position[j])) - p.radius[i] - p.radius[j];
      if (gap < 0.0) {
        ++contacts[i];
        ++contacts[j];
      }
    }
  std::size_t total = 0, counted = 0;
  for (int c : contacts) {
    if (rattler_free && c < 2) continue;
    total += static_cast<std::size_t>(c);
    ++counted;
  }
  return counted > 0 ? static_cast<double>(total) / static_cast<double>(counted) : 0.0;
}

}  // namespace sigran
