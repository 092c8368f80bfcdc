// Settling and stiffness ramps (see settle.hpp).
#include "sigran/prepare/settle.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sigran {

SettleResult settle(Simulation& sim, const RestCriterion& rest,
                    const std::function<void(const SettleResult&)>& progress) {
  if (rest.check_interval == 0) throw std::invalid_argument("settle: check_interval must be positive");
  SettleResult r;
  const std::uint64_t start = sim.step_count();
  const double released_before = rest.released_since_run_start ? 0.0 : sim.energy_report().books.gravity_work;
  while (true) {
    sim.run(rest.check_interval);
    const EnergyReport e = sim.energy_report();
    r.time = sim.time();
    r.kinetic = e.now.kinetic();
    r.released = e.books.gravity_work - released_before;
    r.steps = sim.step_count() - start;
    r.at_rest = r.time >= rest.min_time && r.kinetic < rest.kinetic_ratio * r.released;
    if (progress) progress(r);
    if (r.at_rest || r.time >= rest.max_time) return r;
  }
}

int ramp_stiffness(Simulation& sim, int material, double target, double factor, std::uint64_t steps_per_stage,
                   const std::function<void(int, double)>& progress) {
  if (!(factor > 1.0)) throw std::invalid_argument("ramp_stiffness: factor must exceed 1");
  double youngs = sim.pairs.material(material).youngs_modulus;
  if (!(target > 0.0)) throw std::invalid_argument("ramp_stiffness: target must be positive");
  // Equal factors from the present value to the target, none above `factor`.
  const int stages = static_cast<int>(std::ceil(std::log(target / youngs) / std::log(factor) - 1e-12));
  if (stages <= 0) return 0;
  const double step_factor = std::pow(target / youngs, 1.0 / stages);
  for (int s = 1; s <= stages; ++s) {
    youngs = s == stages ? target : youngs * step_factor;
    sim.set_youngs_modulus(material, youngs);
    sim.run(steps_per_stage);
    if (progress) progress(s, youngs);
  }
  return stages;
}

}  // namespace sigran
