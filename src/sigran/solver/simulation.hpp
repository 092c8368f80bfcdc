// The simulation: a model (materials, walls' geometry, options) and its mutable state, advanced by
// step(). One step is a short pipeline:
//   half kick + drift ▸ move walls ▸ rebuild neighbour lists if the skin is used up ▸
//   forces (pairs, walls, gravity; dissipation booked; the rotation output advanced) ▸ half kick ▸
//   wall books and controllers
// (run_while() leaves that last half kick to the next step's opening pass where nothing reads the
// particles in between: the same bytes, one pass less; no caller ever sees a particle half a kick behind).
// Velocity Verlet (kick-drift-kick) for translation and rotation: second order, symplectic without
// damping. Parallel loops use OpenMP with per-thread force buffers reduced in a fixed order, so two runs
// with the same thread count are bit-identical.
#pragma once

#include <cstdint>
#include <memory>
#include <type_traits>
#include <vector>

#include "sigran/contact/hertz_normal.hpp"
#include "sigran/contact/pair_table.hpp"
#include "sigran/core/domain.hpp"
#include "sigran/core/particles.hpp"
#include "sigran/energy/energy.hpp"
#include "sigran/geometry/wall.hpp"
#include "sigran/io/binary_io.hpp"
#include "sigran/neighbor/verlet_list.hpp"

namespace sigran {

// s: the smallest critical step over the particles and the pairs they can form with each other's and
// the walls' materials (the contact models' own bounds).
double critical_time_step(const Particles& particles, const std::vector<Wall>& walls, const PairTable& pairs);

class Simulation {
 public:
  // ---- model and state, set up before initialise() ----
  Particles particles;
  std::vector<Wall> walls;
  PairTable pairs;
  Domain domain;
  Vec3 gravity;           // m/s^2
  double time_step = 0;   // s; 0 = time_step_fraction * the critical step (critical_time_step())
  double time_step_fraction = 0.2;
  double skin = 0;  // m, the largest Verlet skin; 0 = 0.4 x smallest diameter (set in initialise())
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
  // The viscous contact damping (docs/physics.md, "Damping and the time step"). Explicit: the dashpot
  // force from the relative velocity at the evaluation, as LIGGGHTS and the seed paper have it; it is
  // stable only while every particle's damping rate x_i = dt sum_j (c_n + 3.5 c_t) / m_i stays below
  // about 1 (with beta = 1 in a dense sheared packing, past 0.05-0.1 of the Rayleigh step). Implicit:
  // each contact's damping coefficients scaled by 1 / (1 + 2 max(x_i, x_j)) (x from the last
  // evaluation), the backward-Euler relaxation of the more damped particle against its partners with the
  // rate counted twice for partners that move the other way: the damping of any mode then takes at most
  // its whole relative velocity in one step, at any time step, and the elastic bound alone sets the step.
  // The forces applied are booked as they are, so the energy books close alike in both.
  enum class DampingIntegration { Explicit, Implicit };
  DampingIntegration damping_integration = DampingIntegration::Explicit;

  // Checks the set-up, fixes the time step, builds the lists and computes the forces at t = 0.
  // Throws std::invalid_argument with a readable reason. May be called again after appending particles
  // (at rest, not overlapping) or walls (out of contact): contact history, energy books and the energy
  // baseline carry on.
  void initialise();
  // The OpenMP team of the force and integration regions, fixed at the first initialise() (or read
  // from a checkpoint) so that no per-thread buffer goes stale; changed here between steps (a benchmark
  // of a checkpoint on another thread count). The sums then run in another order: the last bits differ.
  void set_threads(int threads);
  void step();
  // What a step has finished when the next may still owe its particles half a kick: the walls (their
  // forces from the particles, positions, velocities, work), the time and the step count.
  struct StepView {
    const std::vector<Wall>& walls;
    double time;         // s
    std::uint64_t step;  // steps since the start
  };
  // Runs up to max_steps steps, calling between(const StepView&) after each, until it returns false;
  // returns the steps run. Every state the caller can read before or after the call is complete; within
  // it only the StepView is: between must not read the particles, whose closing half kick waits for
  // the next step's opening pass (the same bytes as step(), one pass over the particles less: 1.10x at
  // 100 000 beads on 1 thread). This is how protocols run between the points where they read the
  // particles (records, frames, guards, checkpoints).
  template <class Between>
  std::uint64_t run_while(std::uint64_t max_steps, Between&& between) {
    std::uint64_t done = 0;
    while (done < max_steps) {
      advance();
      ++done;
      if (!between(StepView{walls, time_, step_count_})) break;
    }
    complete_step();
    return done;
  }
  void run(std::uint64_t steps) {  // steps steps, complete at the end
    run_while(steps, [](const StepView&) { return true; });
  }

  double time() const { return time_; }
  std::uint64_t step_count() const { return step_count_; }
  // s: the smallest critical step of the particles' pairs (contact_model.hpp: the Rayleigh step for
  // Hertz-Mindlin, sqrt(m / max(k_n, 3.5 k_t)) for the linear model); the automatic step is
  // time_step_fraction of it.
  double critical_time_step() const { return rayleigh_dt_; }
  // The largest damping rate x_i = dt sum_j (c_n + 3.5 c_t) / m_i at the last force evaluation that a
  // kick has passed over (explicit damping is unstable from about 1; see DampingIntegration).
  double damping_rate_max() const { return damping_rate_max_; }
  const NeighborList& neighbors() const { return lists_; }
  std::uint64_t list_builds() const { return list_builds_; }  // neighbour-list builds so far
  double list_skin() const { return list_skin_; }  // m, the skin of the lists in use (adaptive_skin)
  std::uint64_t inner_list_filters() const { return inner_filters_; }  // inner lists filtered (this process)
  std::size_t scanned_pairs() const { return scanned_list().neighbors.size(); }  // pairs the force loop scans now

  // ---- measurements (not for the hot loop) ----
  std::size_t contact_count() const { return contacts_; }  // touching pairs + wall contacts, last step
  EnergyState energy_state() const;
  EnergyReport energy_report() const { return {books_, energy_state(), initial_energy_}; }
  std::size_t lost_particles() const;  // outside the open bounds of the domain

  // Changes the contact parameters during a run (e.g. deposition friction); keeps history.
  // Sets a pair's contact parameters; after initialise() the time step follows (a linear pair's
  // stiffness sets the critical step).
  void set_pair(int a, int b, const PairInput& in) {
    pairs.set(a, b, in);
    if (initialised_) update_time_step();
  }
  // Changes a material's Young's modulus during a run (a stiffness ramp), keeping contact history (the
  // Mindlin springs are rescaled by the contact law). An automatic time step follows the new Rayleigh
  // step; a fixed one above it is refused.
  // shear_modulus 0: from E and nu.
  void set_youngs_modulus(int material, double youngs_modulus, double shear_modulus = 0.0);

  // Checkpoints: the whole model and state, bit for bit (materials, particles, walls with their
  // controllers, neighbour lists with contact history, books, clocks, the OpenMP team size). After
  // load() the next step() does exactly what the saved simulation's next step would have done, when the
  // process runs the same build; the team size is restored, so any --threads gives the same bytes.
  void save(BinaryWriter& out) const;
  void load(BinaryReader& in);
  int team() const { return team_; }

  // Renumbers the particles so that neighbours in space are neighbours in memory (the force loop then
  // finds most of a contact's data in cache: measured 20-25 % less time on a 20 000-bead bed). Every
  // per-particle array and the contact histories follow; the physics is unchanged (forces are summed in
  // another order: differences at rounding level). Particle indices held outside the simulation are
  // invalid afterwards: call it where none are held (after a sample's preparation, on loading a bed).
  // Returns new_of_old (particle i is now new_of_old[i]). The order comes from the positions (and, for
  // ties, the present order) alone, so a simulation read from a checkpoint sorts as the saved one did.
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
  std::vector<std::int32_t> sort_spatially(SpatialOrder order = SpatialOrder::Grid);

 private:
  friend struct SimulationTestAccess;  // tests of the deferred kick (tests/validation/test_deferred_kick.cpp)
  // A step whose closing half kick (v += dt/2 F/m, the same for the spins) is left pending: the next
  // step() or advance() applies it in its opening pass, which adds the same half kick twice, so the
  // bytes are those of step(). With several threads the merge of what each force block left on the
  // particles of the blocks above waits with it (the same sums, one barrier less). Until then the
  // velocities and spins are half a kick behind and some forces and dissipated energies lack those
  // shares; energy_state(), energy_report() and save() refuse a pending kick (std::logic_error).
  void advance();
  void complete_step();  // applies a pending merge and closing half kick; nothing otherwise
  bool kick_pending() const { return kick_pending_; }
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
    double d_sliding = 0, d_rolling = 0, d_damping = 0, gravity_power = 0;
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
    bool scan_entries = false;  // the scan walks entries, not rows (pair_forces; scratch: changes no result)
  };

  void allocate_buffers();  // per-thread buffers for team_ threads and the walls
  void update_time_step();
  void find_particle_material();
  // Block bounds of the force evaluation (one block per thread), balanced by the work of the particles'
  // listed pairs and contacts; recomputed at every list build (checkpointed: they fix the order of sums).
  void balance_blocks();  // sets particle_material_ (the batch then takes one set of constants)  // Rayleigh step of the particles; the automatic step follows it
  // Also measures the largest displacement since the lists were built; with a pending kick, applies it
  // before the opening one (the same two additions as two passes).
  void kick_and_drift();
  bool lists_need_rebuild() const;
  // How much of the skin the motion since the last build has used, by the rebuild test's bound: twice the
  // largest particle displacement, or the largest particle plus the largest wall displacement.
  double skin_used() const;
  void rebuild_lists();
  // integrate_rotation: also rot += dt w for every particle (advance(); not at initialise()). The
  // rotation is an output that no force reads, so it is advanced where the force loop visits each
  // particle's row and has its spin at hand rather than in kick_and_drift's stream, which is bound by
  // memory bandwidth at 20 000 beads (1.016x there, 1.010x at 100 000; the same bytes).
  // defer_merge (advance()): the spill buffers' shares are left for the next kick (merge_pending_).
  void compute_forces(bool integrate_rotation = false, bool defer_merge = false);
  // Adds to particles [lo, hi) the spill of the blocks below theirs, in block order, and zeroes every
  // entry it reads: a force evaluation's spill is read once by the passes over [0, n) together, so the
  // buffers are all zero again before the next evaluation, which needs no pass to clear them.
  void merge_spill(std::int64_t lo, std::int64_t hi);
  template <bool Periodic, bool OneMaterial, bool Prefetch>
  void pair_forces(ThreadBuffers& buf, const ContactSegment& previous, bool integrate_rotation);
  // Wall: contacts of particle i (first) with a wall, d from the wall's nearest point to the centre.
  template <bool OneMaterial, bool Wall, class Batch>
  void evaluate_batch(Batch& b, const PairConstants& one_material) const;
  // Spill: some partner of the block is above it (its share goes to the block's buffer); without, no
  // select per contact (one thread; the top block).
  template <bool Spill, bool Prefetch>
  void add_batch(ThreadBuffers& buf);
  template <bool OneMaterial, bool Prefetch>
  void wall_forces(ThreadBuffers& buf);
  // A particle whose centre is inside a wall's solid (no nearest point; normal from the nearest face).
  void wall_contact_inside(ThreadBuffers& buf, const Wall& wall, std::size_t w, std::int64_t k, const Vec3& normal,
                           double overlap, Vec3& wall_force, Vec3& wall_torque);
  void update_walls();

  NeighborList lists_;
  std::vector<ThreadBuffers> buffers_;
  std::vector<Vec3> position_at_build_;
  double max_moved_since_build_ = 0.0;  // m, measured by kick_and_drift
  // Inner list (scratch, not checkpointed: it changes no result). Valid while 2 (max_moved_since_build_ +
  // inner_moved_at_filter_) < its gap: a pair's displacement since the filtering is at most its
  // displacement since the skin list's build plus the largest one at the filtering.
  PairList inner_;
  bool inner_valid_ = false;
  double inner_moved_at_filter_ = 0.0;  // m
  double inner_gap_ = 0.0;              // m, the gap it was filtered with
  std::uint64_t inner_filters_ = 0;
  const PairList& scanned_list() const { return inner_valid_ ? inner_ : lists_.pairs; }
  // The row (i) of each entry of the scanned list, for the scan's walk by entries (pair_forces), whose
  // loop has no exit per row (a row holds about three pairs, in no predictable number: one mispredicted
  // branch per particle). Rebuilt when the scanned list changes.
  std::vector<std::int32_t> scan_rows_;
  bool scan_rows_valid_ = false;
  std::uint64_t scanned_version_ = 0;  // counts the scanned lists: one more at each rebuild of scan_rows_
  void update_inner_list();
  void reset_forces();  // F = m g, T = 0: what a force evaluation adds the contacts onto
  std::vector<std::int32_t> block_start_;  // team_ + 1 values: block b is [block_start_[b], block_start_[b+1])
  std::vector<Vec3> wall_position_at_build_;
  std::vector<Vec3> wall_force_previous_;
  EnergyBooks books_;
  EnergyState initial_energy_;
  // Per particle, N s/m: sum over its contacts of c_n + 3.5 c_t, accumulated by the force evaluation
  // (damping_load_) and read by the next one (damping_load_previous_; the kick moves one to the other).
  std::vector<double> damping_load_, damping_load_previous_;
  double damping_rate_max_ = 0.0;
  double implicit_damping_factor() const { return damping_integration == DampingIntegration::Implicit ? 2.0 : 0.0; }
  double time_ = 0.0;
  double rayleigh_dt_ = 0.0;  // s, critical_time_step() (the name of the checkpoint's field)
  std::uint64_t step_count_ = 0;
  std::uint64_t list_builds_ = 0;
  double list_skin_ = 0.0;           // m, what the lists were built with (adaptive_skin; 0: not yet)
  std::uint64_t step_at_build_ = 0;  // step_count_ at their build
  std::size_t contacts_ = 0;
  bool initialised_ = false;
  bool prefetch_now_ = false;  // this step's force loop prefetches (compute_forces, from prefetch_partners)
  bool kick_pending_ = false;  // advance() left the closing half kick to the next pass (not saved: save() refuses it)
  bool merge_pending_ = false;  // ... and the spill's merge with it (compute_forces; with kick_pending_)
  void require_complete(const char* what) const;
  bool automatic_time_step_ = false;
  int particle_material_ = 0;  // the particles' one material; -1 when they have several
  int team_ = 1;  // OpenMP threads of the force and integration regions, fixed at the first initialise()
};

}  // namespace sigran
