// Sample preparation steps that every test needs: run until a bed is at rest, and raise a softened
// material's stiffness to its real value in small stages (a bed poured soft, then stiffened, is the
// practical route to a settled packing at real glass stiffness: see shared/notes).
#pragma once

#include <cstdint>
#include <functional>

#include "sigran/solver/simulation.hpp"

namespace sigran {

// At rest: kinetic energy below `kinetic_ratio` x the potential energy released (gravity work since
// settle() was called, or since the start of the run), checked every `check_interval` steps after `min_time`.
struct RestCriterion {
  double kinetic_ratio = 1e-6;
  double min_time = 0.0;                // s
  double max_time = 10.0;               // s; not at rest by then: reported, not thrown
  std::uint64_t check_interval = 1000;  // steps
  // true: the potential energy released since the start of the run (a bed that has already fallen and
  // is relaxed again, e.g. after a stiffness ramp); false: since settle() was called (a new layer).
  bool released_since_run_start = false;
};

struct SettleResult {
  bool at_rest = false;
  double time = 0.0;         // s, simulation time on return
  double kinetic = 0.0;      // J
  double released = 0.0;     // J, the reference of the criterion
  std::uint64_t steps = 0;   // taken by this call
};

// Steps `sim` (initialised) until the criterion holds or max_time; `progress` (optional) is called after
// every check with the result so far.
SettleResult settle(Simulation& sim, const RestCriterion& rest,
                    const std::function<void(const SettleResult&)>& progress = {});

// Raises material `material`'s Young's modulus from its present value to `target` by factors of at most
// `factor`, running `steps_per_stage` steps after each (the automatic time step follows the stiffness).
// Returns the number of stages.
int ramp_stiffness(Simulation& sim, int material, double target, double factor, std::uint64_t steps_per_stage,
                   const std::function<void(int stage, double youngs)>& progress = {});

}  // namespace sigran
