// The force engine: neighbour lists with their contact history, the blocked and batched contact loops
// (pairs and walls), their per-thread buffers, and the energy they dissipate. It owns the machinery of a
// force evaluation; the simulation owns the model and the state (simulation.hpp) and hands them over.
#pragma once

#include <cstdint>
#include <memory>
#include <type_traits>
#include <vector>

#include "sigran/contact/pair_table.hpp"
#include "sigran/core/domain.hpp"
#include "sigran/core/particles.hpp"
#include "sigran/energy/energy.hpp"
#include "sigran/engine/spatial_order.hpp"
#include "sigran/geometry/wall.hpp"
#include "sigran/neighbor/verlet_list.hpp"

namespace sigran {

// How the engine builds and walks its lists. Only the cost changes with any of these: every setting
// gives the same touching pairs in the same order, so the same bytes (bar the adaptive skin's notes).
struct ForceEngineOptions {
  // Adaptive skin: each rebuild sizes the skin in use (list_skin()) so that the particles, moving as fast
  // as since the last build, use it up in about skin_rebuild_steps steps; at most `skin`, at least
  // skin / 100: a slowly moving bed rebuilds a tight list often instead of a wide one seldom (the cost
  // of a step grows with the pairs within the skin, a rebuild costs a few steps).
  // Only the cost changes: every pair within the skin in use is listed, and the force loop meets the same
  // touching pairs in the same order. The same bytes on one thread in a closed box; the last bits may
  // differ with several threads (the force blocks are balanced on the lists at each rebuild) and in a
  // periodic box (positions are wrapped at each rebuild).
  bool adaptive_skin = true;
  std::uint64_t skin_rebuild_steps = 1000;
  // The force loop scans an inner list: the skin list's pairs within a smaller gap (inner_skin_fraction x
  // skin at least), filtered again from it whenever the particles may have used that up (cheap: no grid;
  // a dense bed at rest lists 4.8 pairs per bead in the skin, 2.9 within 10 um). The result is the same
  // to the bit either way (the same touching pairs in the same order); false scans the skin list itself.
  bool inner_list = true;
  double inner_skin_fraction = 0.05;  // at least; more once the particles have moved (update_inner_list)
  // How the scan walks the scanned list: by rows (particle i, then its partners) or by entries (with a
  // row index per entry); Automatic picks per block from its last step (pair_forces). The same pairs in
  // the same order either way, so the same bytes; the other two settings are there to show that.
  enum class ScanWalk { Automatic, Rows, Entries };
  ScanWalk scan_walk = ScanWalk::Automatic;
  // Software prefetch in the force loop, a few contacts ahead: the partners' velocity, spin, inverse mass
  // and inertia, force, torque and dissipation books, the last step's contact list (read) and this step's
  // (written), and a few entries ahead in the wall lists the particle's data; with it, batches of 256
  // contacts instead of 128. A help where the step's data are far beyond the last-level cache, a cost
  // where they fit. Automatic: on from an estimated 32 MB per step (240 B per bead and two contact
  // lists). It changes no result (the same bytes either way).
  enum class Prefetch { Automatic, On, Off };
  Prefetch prefetch_partners = Prefetch::Automatic;
};

// The simulation's model and state as one call of the engine reads and writes them: a view made per
// call (a copied simulation hands over its own).
struct ForceModel {
  Particles& particles;
  std::vector<Wall>& walls;  // their forces and torques from the particles are written
  const PairTable& pairs;
  const Domain& domain;
  Vec3 gravity;                    // m/s^2
  double time_step;                // s
  double skin;                     // m, the largest Verlet skin
  double implicit_damping_factor;  // 2 with the implicit damping, 0 with the explicit one
  std::uint64_t step_count;        // steps so far (the adaptive skin's rate)
  EnergyBooks& books;              // sliding, rolling and damping dissipation are added
  const ForceEngineOptions& options;
};

// One per force block (OpenMP thread), each on its own cache lines: a thread writes only its own
// block's particles and its own buffer in the contact loops (no atomics), and the fixed-order merge of
// the buffers keeps runs bit-identical.
// A batch of touching pairs in structure-of-arrays form. The neighbour scan fills it; the contact law
// then runs over it as one loop that the compiler vectorises, so that the long square-root and division
// chains of many contacts overlap (one contact at a time, the law was bound by their latency: about
// 50 ns per contact); the results are added to the buffers in the scan's order afterwards.
// Capacity: 128 contacts (~50 KB) where the step's data mostly fit the cache; 256 (~100 KB) where the
// partners are prefetched (half as many batch starts, whose first contacts wait for memory): settled
// 100 000-bead bed 1.06x with 256; 20 000 beads 0.90-0.99x with 256 (the arrays' 2 KB stride puts twice
// as many of them on each level-1 set); 512 is 0.5x (4 KB apart, all on the same sets).
// On pages of its own: with the batches of two threads allocated side by side on the heap, the block
// whose batch came second took 1.25-1.3x the other's time (its scan twice as long), on either core,
// and the slowness followed the batch when the two were swapped; alone, the batch's place in its page
// made no difference. Page-aligned, 2 threads on the 20k bed ran 1.175x faster (the same bytes).
template <int Capacity>
struct alignas(4096) ContactBatchOf {
  static constexpr int kCapacity = Capacity;
  int count = 0;
  alignas(64) std::int32_t first[kCapacity], second[kCapacity];  // i < j
  // Inputs: centre offset x_i - x_j (m), radii (m), v_i - v_j (m/s), R_i w_i + R_j w_j (m/s), w_i - w_j,
  // 1/m_i + 1/m_j, 1/I_i + 1/I_j; the history (overwritten by the updated one).
  alignas(64) double dx[kCapacity], dy[kCapacity], dz[kCapacity], ri[kCapacity], rj[kCapacity];
  alignas(64) double vx[kCapacity], vy[kCapacity], vz[kCapacity];
  alignas(64) double sx[kCapacity], sy[kCapacity], sz[kCapacity];
  alignas(64) double wx[kCapacity], wy[kCapacity], wz[kCapacity];
  alignas(64) double inv_mass[kCapacity], inv_inertia[kCapacity];
  alignas(64) double hfx[kCapacity], hfy[kCapacity], hfz[kCapacity], hk[kCapacity];
  alignas(64) double hdx[kCapacity], hdy[kCapacity], hdz[kCapacity];
  alignas(64) double hrx[kCapacity], hry[kCapacity], hrz[kCapacity];
  // 2 dt max(x_i, x_j) / dt of the implicit damping (0: explicit), and each contact's damping load out.
  alignas(64) double xd[kCapacity], e_load[kCapacity];
  // Pair constants, filled only when the particles are of more than one material.
  alignas(64) double kn[kCapacity], kt[kCapacity], cn[kCapacity], ct[kCapacity], mu_s[kCapacity],
      mu_r[kCapacity], hz[kCapacity];
  // Outputs: force on i (N); torques (N m): pairs, on i in t and minus that on j in n; walls, n x F_t
  // (N) in n and the rolling torque on i in t; dissipation this step (J).
  alignas(64) double fx[kCapacity], fy[kCapacity], fz[kCapacity];
  alignas(64) double nx[kCapacity], ny[kCapacity], nz[kCapacity];
  alignas(64) double tx[kCapacity], ty[kCapacity], tz[kCapacity];
  alignas(64) double e_sliding[kCapacity], e_rolling[kCapacity], e_damping[kCapacity];

  void set_constants(int c, const PairConstants& pc) {
    kn[c] = pc.normal_stiffness_coefficient;
    kt[c] = pc.tangential_stiffness_coefficient;
    hz[c] = pc.hertzian;
    cn[c] = pc.normal_damping_per_sqrt_mk;
    ct[c] = pc.tangential_damping_per_sqrt_mk;
    mu_s[c] = pc.params.sliding_friction;
    mu_r[c] = pc.params.rolling_friction;
  }
};

using ContactBatch = ContactBatchOf<128>;
using LargeContactBatch = ContactBatchOf<256>;
template <bool Prefetch>
using PairBatch = std::conditional_t<Prefetch, LargeContactBatch, ContactBatch>;

// Owns a thread's batches; scratch only, so a copied simulation gets fresh ones of its own.
struct ScratchBatch {
  std::unique_ptr<ContactBatch> batch = std::make_unique<ContactBatch>();
  std::unique_ptr<LargeContactBatch> large = std::make_unique<LargeContactBatch>();
  ScratchBatch() = default;
  ScratchBatch(const ScratchBatch&) : ScratchBatch() {}
  ScratchBatch& operator=(const ScratchBatch&) { return *this; }
  ScratchBatch(ScratchBatch&&) noexcept = default;
  ScratchBatch& operator=(ScratchBatch&&) noexcept = default;
  ContactBatch& operator*() const { return *batch; }
  template <bool Prefetch>
  PairBatch<Prefetch>& pairs() const {
    if constexpr (Prefetch)
      return *large;
    else
      return *batch;
  }
};

struct alignas(64) ThreadBuffers {
  // Spill: what the block's contacts put on partners above the block, particle last + k at index k
  // (the block's own particles are written directly); merged in block order after the force loop or
  // at the next kick (merge_spill).
  std::vector<Vec3> force, torque;
  std::vector<double> sliding, rolling, damping_load;
  std::vector<Vec3> wall_force, wall_torque;
  double d_sliding = 0, d_rolling = 0, d_damping = 0;
  std::size_t contacts = 0;
  // This step: the thread's own particles [first, last) and the end of the range it writes.
  std::int64_t first = 0, last = 0, touched = 0;
  // The first row of the block with a partner at or above `last`: a batch whose rows all lie below it
  // puts nothing on the spill buffers and is summed without the per-contact select.
  std::int64_t spill_from = 0;
  // The scanned list (scanned_version_) and block that `touched` and `spill_from` were found for.
  std::uint64_t bounds_version = 0;
  std::int64_t bounds_first = -1, bounds_last = -1;
  ScratchBatch batch;
  ContactSegment contacts_now;  // the block's contacts found this step (swapped into the lists)
  bool scan_entries = false;    // the scan walks entries, not rows (pair_forces; scratch: changes no result)
};

class ForceEngine {
 public:
  // The OpenMP team of every region that writes the per-thread buffers; changing it drops the blocks.
  int team() const { return team_; }
  void set_team(int threads, std::size_t walls);
  // Sizes the per-particle and per-wall scratch and finds the particles' one material (initialise()).
  void prepare(const Particles& particles, std::size_t walls);
  // True once the lists and loads are those of these many particles (particles appended since: false).
  bool ready_for(std::size_t particles) const;
  std::size_t built_particles() const { return position_at_build_.size(); }  // at the last list build

  // How much of the skin the motion since the last build has used, by the rebuild test's bound: twice the
  // largest particle displacement, or the largest particle plus the largest wall displacement.
  double skin_used(const std::vector<Wall>& walls) const;
  bool lists_need_rebuild(const std::vector<Wall>& walls) const { return skin_used(walls) >= list_skin_; }
  void rebuild_lists(const ForceModel& m);
  void update_inner_list(const ForceModel& m);
  void reset_forces(const ForceModel& m);  // F = m g, T = 0: what a force evaluation adds the contacts onto
  // integrate_rotation: also rot += dt w for every particle (advance(); not at initialise()). The
  // rotation is an output that no force reads, so it is advanced where the force loop visits each
  // particle's row and has its spin at hand rather than in the kick's stream, which is bound by memory
  // bandwidth at 20 000 beads (1.016x there, 1.010x at 100 000; the same bytes).
  // defer_merge (advance()): the spill buffers' shares are left for the next kick (merge_pending()).
  void compute_forces(const ForceModel& m, bool integrate_rotation = false, bool defer_merge = false);
  // The forces again at an instant already integrated (particles or walls added during a preparation):
  // the contact histories, the dissipation books and the particles' dissipation stay as they were.
  void compute_forces_keeping_history(const ForceModel& m);
  // Adds to particles [lo, hi) the spill of the blocks below theirs, in block order, and zeroes every
  // entry it reads: a force evaluation's spill is read once by the passes over [0, n) together, so the
  // buffers are all zero again before the next evaluation, which needs no pass to clear them.
  void merge_spill(Particles& particles, std::int64_t lo, std::int64_t hi);
  bool merge_pending() const { return merge_pending_; }
  void clear_merge_pending() { merge_pending_ = false; }
  // Block bounds of the force evaluation (one block per thread), balanced by the work of the particles'
  // listed pairs and contacts; recomputed at every list build (checkpointed: they fix the order of sums).
  void balance_blocks(std::size_t particles);
  // new index -> old index of a renumbering in this order (the Grid order bins into the lists' grid).
  std::vector<std::int32_t> spatial_order(SpatialOrder order, const Particles& particles,
                                          const Domain& domain, double skin);
  // After the particles were renumbered (new index k was old_of_new[k]): every per-particle array and
  // the contact histories follow.
  void renumber(const std::vector<std::int32_t>& old_of_new, const std::vector<std::int32_t>& new_of_old);

  // Per particle, N s/m: the sum over its contacts of c_n + 3.5 c_t, accumulated by the force evaluation
  // and read by the next one; the kick moves one to the other (Simulation::kick_and_drift).
  double* damping_load() { return damping_load_.data(); }
  double* damping_load_previous() { return damping_load_previous_.data(); }
  const Vec3* position_at_build() const { return position_at_build_.data(); }
  void set_moved_since_build(double moved) { max_moved_since_build_ = moved; }  // m, measured by the drift

  const NeighborList& neighbors() const { return lists_; }
  std::uint64_t list_builds() const { return list_builds_; }
  double list_skin() const { return list_skin_; }
  std::uint64_t inner_list_filters() const { return inner_filters_; }
  std::size_t scanned_pairs() const { return scanned_list().neighbors.size(); }
  std::size_t contact_count() const { return contacts_; }

 private:
  friend struct SimulationCheckpoint;  // io/simulation_checkpoint.cpp
  void allocate_buffers(std::size_t walls);
  void find_particle_material(const Particles& particles);
  template <bool Periodic, bool OneMaterial, bool Prefetch>
  void pair_forces(const ForceModel& m, ThreadBuffers& buf, const ContactSegment& previous,
                   bool integrate_rotation);
  // Spill: some partner of the block is above it (its share goes to the block's buffer); without, no
  // select per contact (one thread; the top block).
  template <bool Spill, bool Prefetch>
  void add_batch(Particles& particles, ThreadBuffers& buf);
  template <bool OneMaterial, bool Prefetch>
  void wall_forces(const ForceModel& m, ThreadBuffers& buf);
  // A particle whose centre is inside a wall's solid (no nearest point; normal from the nearest face).
  void wall_contact_inside(const ForceModel& m, ThreadBuffers& buf, const Wall& wall, std::size_t w,
                           std::int64_t k, const Vec3& normal, double overlap, Vec3& wall_force,
                           Vec3& wall_torque);
  const PairList& scanned_list() const { return inner_valid_ ? inner_ : lists_.pairs; }

  NeighborList lists_;
  std::vector<ThreadBuffers> buffers_;
  std::vector<Vec3> position_at_build_;
  double max_moved_since_build_ = 0.0;  // m, measured by the kick's drift
  // Inner list (scratch, not checkpointed: it changes no result). Valid while 2 (max_moved_since_build_ +
  // inner_moved_at_filter_) < its gap: a pair's displacement since the filtering is at most its
  // displacement since the skin list's build plus the largest one at the filtering.
  PairList inner_;
  bool inner_valid_ = false;
  double inner_moved_at_filter_ = 0.0;  // m
  double inner_gap_ = 0.0;              // m, the gap it was filtered with
  std::uint64_t inner_filters_ = 0;
  // The row (i) of each entry of the scanned list, for the scan's walk by entries (pair_forces), whose
  // loop has no exit per row (a row holds about three pairs, in no predictable number: one mispredicted
  // branch per particle). Rebuilt when the scanned list changes.
  std::vector<std::int32_t> scan_rows_;
  bool scan_rows_valid_ = false;
  std::uint64_t scanned_version_ = 0;  // counts the scanned lists: one more at each rebuild of scan_rows_
  std::vector<std::int32_t>
      block_start_;  // team_ + 1 values: block b is [block_start_[b], block_start_[b+1])
  std::vector<Vec3> wall_position_at_build_;
  std::vector<double> damping_load_, damping_load_previous_;
  std::uint64_t list_builds_ = 0;
  double list_skin_ = 0.0;           // m, what the lists were built with (adaptive_skin; 0: not yet)
  std::uint64_t step_at_build_ = 0;  // the step count at their build
  std::size_t contacts_ = 0;         // touching pairs + wall contacts, last evaluation
  bool prefetch_now_ = false;   // this evaluation's force loop prefetches (from options.prefetch_partners)
  bool merge_pending_ = false;  // compute_forces(defer_merge) left the spill's merge to the next kick
  int particle_material_ = 0;   // the particles' one material; -1 when they have several
  int team_ = 1;  // OpenMP threads of the force and integration regions, fixed at the first initialise()
};

}  // namespace sigran
