// Random non-overlapping placement of spheres in an axis-aligned region (seeded, reproducible).
// Radii are drawn from a caller-supplied sampler; positions by random sequential addition with a cell
// grid for the overlap test, so placing N spheres costs O(N) expected until the region nears jamming
// (random sequential addition saturates near a solid fraction of 0.38 for monodisperse spheres).
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "sigran/core/vec3.hpp"

namespace sigran {

struct PlacementRequest {
  Vec3 lo, hi;                   // m, the region that must contain every whole sphere
  std::size_t count = 0;         // spheres wanted (0: use solid_fraction)
  double solid_fraction = 0.0;   // fill target when count == 0
  double radius_min = 0.0, radius_max = 0.0;  // m, uniform by number unless a sampler is given
  std::uint64_t seed = 1;
  std::size_t max_attempts_per_sphere = 2000;
  // Existing spheres to avoid (positions, radii), e.g. earlier layers or explicit particles.
  std::vector<Vec3> avoid_position;
  std::vector<double> avoid_radius;
};

struct Placement {
  std::vector<Vec3> position;
  std::vector<double> radius;
  bool complete = true;  // false: the region filled up before the target was reached
};

// Draws radii from `sample_radius(rng)`; if empty, uniform in [radius_min, radius_max].
Placement place_spheres(const PlacementRequest& req,
                        const std::function<double(std::mt19937_64&)>& sample_radius = {});

}  // namespace sigran
