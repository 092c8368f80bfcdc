// Neighbour search: a cell grid sized by the largest pair cut-off feeds a half Verlet list (each pair
// once, i < j) with a skin; rows are sorted by j, so that a scan of the list meets the touching pairs in
// the order of their contact history (PairContacts: kept by pair, not by list entry, so a rebuild leaves
// it alone). Walls: per wall, the sorted particles within the skin, each with its contact history.
//
// Rebuild rule (checked by the caller): the list stays valid while every pair's approach since the build
// is below the skin, i.e. 2 max|dx_i| < skin for particle pairs and max|dx_i| + max|dx_wall| < skin for
// walls. Cost: O(N) per build for any size ratio (a 4:1 ratio only puts more small spheres in a cell).
#pragma once

#include <cstdint>
#include <vector>

#include "sigran/contact/mindlin_tangential.hpp"
#include "sigran/core/domain.hpp"
#include "sigran/core/particles.hpp"
#include "sigran/geometry/wall.hpp"

namespace sigran {

struct PairList {
  std::vector<int32_t> offsets;    // size N + 1: row i is [offsets[i], offsets[i+1])
  std::vector<int32_t> neighbors;  // j > i, ascending within a row
};

// A pair that touched at the last force evaluation, with its contact history (forces act on i).
// 88 bytes, not padded to two cache lines: the force loop streams the segments in order, so bytes, not
// line boundaries, are what it pays for.
struct PairContact {
  int32_t i = 0, j = 0;  // i < j
  TangentialHistory history;
};

// The history as checkpoints held it before 2026-12-22 (no rolling torque), read and converted: the
// first step after such a resume books its rolling work from a zero last torque, as a new contact does.
struct TangentialHistoryV2 {
  Vec3 spring_force;
  double stiffness = 0.0;
  Vec3 damping_force;
  TangentialHistory upgraded() const { return {spring_force, stiffness, damping_force, {}}; }
};
struct alignas(64) PairContactV2 {
  int32_t i = 0, j = 0;
  TangentialHistoryV2 history;
};

// Storage that starts on a page boundary (4096 bytes), for the contact segments below. Where the heap
// put them (one of each force block's two segments in the worker thread's arena, at another offset in
// its page than the first block's), the second block's gather took 1.5x the first's on either core (perf,
// 2 threads, 20 000-bead bed); page-aligned, 2 threads ran that bed 1.14x faster (the same bytes). Like
// the page-aligned contact batches (Simulation), found by measurement: the mechanism is not pinned down.
void* allocate_pages(std::size_t bytes);  // throws std::bad_alloc
void free_pages(void* p) noexcept;
template <class T>
struct PageAlignedAllocator {
  using value_type = T;
  PageAlignedAllocator() = default;
  template <class U>
  PageAlignedAllocator(const PageAlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(allocate_pages(n * sizeof(T))); }
  void deallocate(T* p, std::size_t) noexcept { free_pages(p); }
  friend bool operator==(const PageAlignedAllocator&, const PageAlignedAllocator&) { return true; }
};

// One force block's contacts (see PairContacts).
using ContactSegment = std::vector<PairContact, PageAlignedAllocator<PairContact>>;

// The contact history of the touching pairs, sorted by (i, j): memory scales with the contacts, not with
// the listed pairs (about three per contact at the paper's skin), and a rebuild of the lists leaves it
// alone. Kept in segments of consecutive i, one per force block, so that each thread rewrites its own
// segment at every step (Simulation::pair_forces merges it with the pairs found touching).
struct PairContacts {
  std::vector<ContactSegment> segments;  // segment s: i in [starts[s], starts[s + 1])
  std::vector<int32_t> starts;           // segments.size() + 1 values

  std::size_t size() const;
  std::vector<PairContact> gathered() const;  // all, in order
  // All contacts (sorted by (i, j)), split at the given segment starts (the last one: the end).
  void assign(const std::vector<PairContact>& all, const std::vector<int32_t>& segment_starts);
  // The history of pair (i, j), i < j; nullptr when it is not in contact.
  const TangentialHistory* find(int32_t i, int32_t j) const;
};

struct WallList {
  std::vector<int32_t> particles;  // ascending
  std::vector<TangentialHistory> history;
};

class NeighborList {
 public:
  // Rebuilds the pair and wall lists for cut-off R_i + R_j + skin (R_i + skin for walls), carrying
  // the contact history of every wall contact that stays listed (the pairs' is in `contacts`).
  void build(const Particles& p, const Domain& domain, const std::vector<Wall>& walls, double skin);

  // Bins the particles into the build's grid (cells one largest cut-off wide) at their current
  // positions and returns them cell by cell (z, then y, then x): new index -> old index of a spatial
  // renumbering, in which neighbours in space are mostly neighbours in memory. From the positions alone,
  // so a simulation read from a checkpoint gets the order the uninterrupted one got.
  const std::vector<int32_t>& bin_cells(const Particles& p, const Domain& domain, double skin);

  // Renumbers the particles: particle i becomes new_of_old[i] (a permutation of 0..n-1; the lists must
  // be of the current particles, i.e. built since the last one was added). Rows are re-sorted; every
  // contact keeps its history, and one whose pair's order flips has the signs of its stored forces
  // flipped (they act on the lower-numbered particle). The contacts come back as one segment.
  void renumber(const std::vector<int32_t>& new_of_old);

  PairList pairs;
  PairContacts contacts;
  std::vector<WallList> walls;
  std::size_t builds = 0;

  // Checkpoints (binary_io.hpp): the lists and their contact history; the cell grid is scratch.
  template <class Writer>
  void save(Writer& out) const {
    out.put(pairs.offsets);
    out.put(pairs.neighbors);
    out.put(contacts.gathered());
    out.template put<std::uint64_t>(walls.size());
    for (const WallList& w : walls) {
      out.put(w.particles);
      out.put(w.history);
    }
    out.template put<std::uint64_t>(builds);
  }
  // layout: 1, before 2026-12-15 (a history for every listed pair; the touching ones have a non-zero
  // stiffness); 2, before 2026-12-22 (TangentialHistoryV2); 3, now. Older ones are converted on reading.
  template <class Reader>
  void load(Reader& in, int layout = 3) {
    in.get(pairs.offsets);
    in.get(pairs.neighbors);
    std::vector<PairContact> all;
    if (layout == 1) {
      std::vector<TangentialHistoryV2> history;
      in.get(history);
      if (history.size() != pairs.neighbors.size()) in.fail("contact history does not match the pair list");
      for (std::size_t i = 0; i + 1 < pairs.offsets.size(); ++i)
        for (int32_t k = pairs.offsets[i]; k < pairs.offsets[i + 1]; ++k)
          if (k >= 0 && static_cast<std::size_t>(k) < history.size() && history[k].stiffness != 0.0)
            all.push_back({static_cast<int32_t>(i), pairs.neighbors[k], history[k].upgraded()});
    } else if (layout == 2) {
      std::vector<PairContactV2> old;
      in.get(old);
      all.reserve(old.size());
      for (const PairContactV2& c : old) all.push_back({c.i, c.j, c.history.upgraded()});
    } else {
      in.get(all);
    }
    contacts.assign(all, {0, pairs.offsets.empty() ? 0 : static_cast<int32_t>(pairs.offsets.size() - 1)});
    walls.resize(in.template get<std::uint64_t>());
    for (WallList& w : walls) {
      in.get(w.particles);
      if (layout < 3) {
        std::vector<TangentialHistoryV2> old;
        in.get(old);
        w.history.clear();
        for (const TangentialHistoryV2& h : old) w.history.push_back(h.upgraded());
      } else {
        in.get(w.history);
      }
    }
    builds = in.template get<std::uint64_t>();
  }

 private:
  // Cell grid scratch, kept between builds so that a rebuild allocates nothing once warm.
  std::vector<int32_t> cell_start_, cell_particles_, cell_of_;
  Vec3 grid_lo_;  // m, the grid of the last binning
  int grid_dims_[3] = {1, 1, 1};
  double grid_cell_[3] = {0, 0, 0};  // m
  std::vector<std::vector<int32_t>> thread_rows_;
  std::vector<int32_t> row_counts_;
  PairList next_;
  WallList next_wall_;
};

// The pairs of `outer` whose gap (centre distance - R_i - R_j, minimum image) is below `gap` now, rows in
// the same order: an inner list for the force loop that stays complete while every pair's approach since
// this filtering is below `gap` (Simulation: while the particles move little, most listed pairs are far
// from touching). Parallel over rows; `out` keeps its capacity.
void filter_pairs(const PairList& outer, const Particles& p, const Domain& domain, double gap, PairList& out);

// Reference O(N^2) search, for tests: every pair (i < j) with gap below `skin` (minimum image).
std::vector<std::pair<int32_t, int32_t>> brute_force_pairs(const Particles& p, const Domain& domain,
                                                           double skin);

}  // namespace sigran
