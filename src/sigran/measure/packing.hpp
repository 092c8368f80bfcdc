// Packing measurements: solid fraction in a box-shaped probe region (lattice sampling), coordination
// number, and the height of a bed. Post-processing, not for the step loop.
#pragma once

#include <cstddef>

#include "sigran/core/particles.hpp"
#include "sigran/neighbor/verlet_list.hpp"

namespace sigran {

// Fraction of the region [lo, hi] covered by spheres, sampled on a regular lattice of `per_axis`^3
// points (the sampling error of a lattice is about (spacing / d)^2, well below 1e-3 at 100 points across a
// region a few tens of diameters wide).
double solid_fraction(const Particles& p, const Vec3& lo, const Vec3& hi, int per_axis = 100);

// Mean number of particle-particle contacts per particle (2 C / N), counting pairs with positive overlap;
// `rattler_free` excludes particles with fewer than two contacts from the average, as is usual.
double coordination_number(const Particles& p, const PairList& pairs, const Domain& domain,
                           bool rattler_free = false);

}  // namespace sigran
