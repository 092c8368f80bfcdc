// Spatial renumbering of the particles: orders in which neighbours in space are neighbours in memory
// (the force loop then finds most of a contact's data in cache), and the permutation of every
// per-particle array that applies one.
#pragma once

#include <cstdint>
#include <vector>

#include "sigran/core/domain.hpp"
#include "sigran/core/particles.hpp"

namespace sigran {

enum class SpatialOrder {
  // The neighbour grid's cells (one largest cut-off wide), z slowest: horizontal layers, which a
  // direct shear keeps while its halves slide past each other.
  Grid,
  // Cells one mean diameter plus the skin wide, walked with the longest extent slowest and the
  // shortest fastest: a contact's partner is fewer particles away (a layer across the shortest and
  // the middle extents, not the two longest), so more of them are still in cache (settled bed, 51 x 51
  // x 23 mm: 1.06x at 100 000 beads, 1.03x at 20 000; cells of 0.7 or 1.3 mm were 0.94x and 0.99x).
  Fine,
};

// SpatialOrder::Fine, new index -> old index: cells of mean diameter + skin (m), the axes ordered by the
// particles' extent (longest slowest; ties in axis order), cells in that lexicographic order, particles
// within a cell in their present order. From the positions alone (and the present order for ties).
std::vector<std::int32_t> fine_order(const Particles& p, const Domain& domain, double skin);

// values[k] = old values[old_of_new[k]].
template <class T>
void permute(std::vector<T>& values, const std::vector<std::int32_t>& old_of_new) {
  std::vector<T> out(values.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = values[old_of_new[k]];
  values.swap(out);
}

// Every per-particle array of p, renumbered (new index k was old_of_new[k]).
void permute_particles(Particles& p, const std::vector<std::int32_t>& old_of_new);

}  // namespace sigran
