// The simulation domain: an axis-aligned box, periodic or open along each axis.
// Periodic axes use the minimum-image convention; open axes only bound the neighbour grid (a particle
// beyond an open bound is counted as lost).
#pragma once

#include <array>
#include <cmath>

#include "sigran/core/vec3.hpp"

namespace sigran {

struct Domain {
  Vec3 lo, hi;  // m
  std::array<bool, 3> periodic{false, false, false};

  bool any_periodic() const { return periodic[0] || periodic[1] || periodic[2]; }
  double length(int k) const { return hi[k] - lo[k]; }

  // Minimum-image separation along periodic axes.
  Vec3 minimum_image(Vec3 d) const {
    for (int k = 0; k < 3; ++k)
      if (periodic[k]) {
        const double len = length(k);
        d[k] -= len * std::nearbyint(d[k] / len);
      }
    return d;
  }
  // Maps a position into [lo, hi) along periodic axes.
  Vec3 wrap(Vec3 x) const {
    for (int k = 0; k < 3; ++k)
      if (periodic[k]) {
        const double len = length(k);
        x[k] -= len * std::floor((x[k] - lo[k]) / len);
        if (x[k] >= hi[k]) x[k] -= len;
      }
    return x;
  }
  bool contains(const Vec3& x) const {
    for (int k = 0; k < 3; ++k)
      if (!periodic[k] && (x[k] < lo[k] || x[k] > hi[k])) return false;
    return true;
  }
};

}  // namespace sigran
