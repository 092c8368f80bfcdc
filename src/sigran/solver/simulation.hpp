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
#include <vector>

#include "sigran/contact/hertz_normal.hpp"
#include "sigran/contact/pair_table.hpp"
#include "sigran/core/domain.hpp"
#include "sigran/core/particles.hpp"
#include "sigran/energy/energy.hpp"
#include "sigran/engine/force_engine.hpp"
#include "sigran/geometry/wall.hpp"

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
  Vec3 gravity;          // m/s^2
  double time_step = 0;  // s; 0 = time_step_fraction * the critical step (critical_time_step())
  double time_step_fraction = 0.2;
  double skin = 0;  // m, the largest Verlet skin; 0 = 0.4 x smallest diameter (set in initialise())
  // How the force engine builds and walks its lists (adaptive skin, inner list, scan walk, prefetch): the
  // cost changes with them, not the result (engine/force_engine.hpp).
  ForceEngineOptions engine_options;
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
  // (not overlapping; at rest or moving, their kinetic energy then joins the energy baseline) or walls
  // (out of contact): contact history and energy books carry on.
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
    try {
      while (done < max_steps) {
        advance();
        ++done;
        if (!between(StepView{walls, time_, step_count_})) break;
      }
    } catch (...) {
      complete_step();  // a callback that throws (a stop, a Python exception) leaves no half step behind
      throw;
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
  const NeighborList& neighbors() const { return engine_.neighbors(); }
  std::uint64_t list_builds() const { return engine_.list_builds(); }  // neighbour-list builds so far
  double list_skin() const { return engine_.list_skin(); }  // m, the skin of the lists in use (adaptive_skin)
  std::uint64_t inner_list_filters() const {
    return engine_.inner_list_filters();
  }  // inner lists filtered (this process)
  std::size_t scanned_pairs() const { return engine_.scanned_pairs(); }  // pairs the force loop scans now

  // ---- measurements (not for the hot loop) ----
  std::size_t contact_count() const {
    return engine_.contact_count();
  }  // touching pairs + wall contacts, last step
  EnergyState energy_state() const;
  EnergyReport energy_report() const { return {books_, energy_state(), initial_energy_}; }
  std::size_t lost_particles() const;  // outside the open bounds of the domain

  // Sets a pair's contact parameters during a run (e.g. deposition friction), keeping contact history;
  // after initialise() the time step follows (a linear pair's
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

  // The OpenMP team size (checkpointed with the rest: io/simulation_checkpoint.hpp).
  int team() const { return engine_.team(); }

  // Renumbers the particles so that neighbours in space are neighbours in memory (the force loop then
  // finds most of a contact's data in cache: measured 20-25 % less time on a 20 000-bead bed). Every
  // per-particle array and the contact histories follow; the physics is unchanged (forces are summed in
  // another order: differences at rounding level). Particle indices held outside the simulation are
  // invalid afterwards: call it where none are held (after a sample's preparation, on loading a bed).
  // Returns new_of_old (particle i is now new_of_old[i]). The order comes from the positions (and, for
  // ties, the present order) alone, so a simulation read from a checkpoint sorts as the saved one did.
  // The orders: engine/spatial_order.hpp.
  using SpatialOrder = sigran::SpatialOrder;
  std::vector<std::int32_t> sort_spatially(SpatialOrder order = SpatialOrder::Grid);

 private:
  friend struct SimulationTestAccess;  // tests of the deferred kick (tests/validation/test_deferred_kick.cpp)
  friend struct SimulationCheckpoint;  // io/simulation_checkpoint.cpp
  // A step whose closing half kick (v += dt/2 F/m, the same for the spins) is left pending: the next
  // step() or advance() applies it in its opening pass, which adds the same half kick twice, so the
  // bytes are those of step(). With several threads the merge of what each force block left on the
  // particles of the blocks above waits with it (the same sums, one barrier less). Until then the
  // velocities and spins are half a kick behind and some forces and dissipated energies lack those
  // shares; energy_state(), energy_report() and save_simulation() refuse a pending kick (std::logic_error).
  void advance();
  void complete_step();  // applies a pending merge and closing half kick; nothing otherwise
  bool kick_pending() const { return kick_pending_; }
  void require_complete(const char* what) const;
  void update_time_step();  // the critical step of the particles; the automatic step follows it
  // The model and state as the force engine reads and writes them, for one call.
  ForceModel force_model() {
    return {particles,     walls,
            pairs,         domain,
            gravity,       time_step,
            skin,          damping_integration == DampingIntegration::Implicit ? 2.0 : 0.0,
            step_count_,   books_,
            engine_options};
  }
  // The opening pass: the pending half kick, a half kick, the drift, the forces reset to m g; also
  // measures the largest displacement since the lists were built (the rebuild test), in the same pass.
  void kick_and_drift();
  void update_walls();  // work of the walls over the step, then their controllers' velocities

  ForceEngine engine_;
  std::vector<Vec3> wall_force_previous_;
  EnergyBooks books_;
  EnergyState initial_energy_;
  double damping_rate_max_ = 0.0;
  // Per thread, the gravity's power in the opening pass, summed in thread order (the same bytes).
  struct alignas(64) ThreadSum {
    double value = 0.0;
  };
  std::vector<ThreadSum> gravity_power_;
  double time_ = 0.0;
  double rayleigh_dt_ = 0.0;  // s, critical_time_step() (the name of the checkpoint's field)
  std::uint64_t step_count_ = 0;
  bool initialised_ = false;
  bool kick_pending_ =
      false;  // advance() left the closing half kick to the next pass (not saved: save refuses it)
  bool automatic_time_step_ = false;
};

}  // namespace sigran
