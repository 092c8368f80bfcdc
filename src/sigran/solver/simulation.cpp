// Simulation step pipeline: the integrator, the walls' books and controllers, and the energy state; the
// force evaluation is the engine's (engine/force_engine.hpp).
#include "sigran/solver/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "sigran/contact/contact_law.hpp"
#include "sigran/engine/spatial_order.hpp"
#include "sigran/engine/threads.hpp"

namespace sigran {

namespace {
// Stored elastic energy of one contact: normal by the pair's model (Hertz 2/5 K_n dn^(5/2), linear
// k_n dn^2 / 2), tangential |F_ct|^2 / (2 k_t).
void add_contact_energy(EnergyState& e, const PairParams& pp, double r_eff, double overlap,
                        const TangentialHistory& h) {
  // A branch, not a select: the sum then contracts with each model's product as before the registry.
  if (pp.contact_model() == ContactModel::LinearSpringDashpot)
    e.elastic_normal += linear::elastic_energy(pp.normal_stiffness, overlap);
  else
    e.elastic_normal +=
        hertz::elastic_energy(hertz::stiffness_coefficient(pp.effective_youngs, r_eff), overlap);
  if (h.stiffness > 0.0) e.elastic_tangential += norm2(h.spring_force) / (2.0 * h.stiffness);
}
}  // namespace

void Simulation::initialise() {
  complete_step();
  const std::size_t n = particles.size();
  const std::size_t built = initialised_ ? std::min(engine_.built_particles(), n) : n;  // before any appended
  if (pairs.count() == 0) throw std::invalid_argument("no materials defined");
  double d_min = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(particles.radius[i] > 0.0))
      throw std::invalid_argument("particle " + std::to_string(i) + " has a non-positive radius");
    if (d_min == 0.0 || 2 * particles.radius[i] < d_min) d_min = 2 * particles.radius[i];
  }
  // Initialising again (particles or walls added during a preparation) keeps the first choice.
  if (!initialised_) automatic_time_step_ = time_step <= 0.0;
  update_time_step();
  if (skin <= 0.0) skin = n > 0 ? 0.4 * d_min : 1e-4;
  if (!(engine_options.inner_skin_fraction >= 0.0))
    throw std::invalid_argument("inner_skin_fraction must be at least 0 (it is a fraction of the skin)");
  for (int k = 0; k < 3; ++k) {
    if (!(domain.hi[k] > domain.lo[k]))
      throw std::invalid_argument("domain: max must exceed min on every axis");
    if (domain.periodic[k]) {
      double r_max = 0.0;
      for (double r : particles.radius) r_max = std::max(r_max, r);
      if (domain.length(k) < 2.0 * (2.0 * r_max + skin))
        throw std::invalid_argument("domain: periodic length along axis " + std::to_string(k) +
                                    " must be at least two largest diameters plus skin");
    }
  }
  for (std::size_t i = 0; i < n; ++i) particles.position[i] = domain.wrap(particles.position[i]);

  // The team is fixed here: every region that writes per-thread buffers runs with exactly this many
  // threads, so a later omp_set_num_threads() cannot leave a buffer stale or index past the end.
  if (!initialised_) engine_.set_team(max_threads(), walls.size());
  engine_.prepare(particles, walls.size());
  gravity_power_.resize(static_cast<std::size_t>(engine_.team()));
  for (auto& w : walls) {
    if (w.motion == WallMotion::Controlled && !w.controller)
      throw std::invalid_argument("wall '" + w.name + "' is controlled but has no controller");
    w.n = cross(w.u, w.v);
  }
  const ForceModel model = force_model();
  engine_.rebuild_lists(model);
  engine_.reset_forces(model);
  if (!initialised_) {
    engine_.compute_forces(model);
    initial_energy_ = energy_state();
  } else {
    // Again, after particles or walls were added: the forces are evaluated at an instant already
    // integrated, so the contact histories and the books must not move (appended particles and walls
    // start out of contact). Particles appended with a velocity (grains poured at a speed) bring their
    // kinetic energy in: the baseline takes it, as it took that of the particles at the start.
    engine_.compute_forces_keeping_history(model);
    for (std::size_t i = built; i < n; ++i) {
      initial_energy_.kinetic_translational += 0.5 * particles.mass[i] * norm2(particles.velocity[i]);
      initial_energy_.kinetic_rotational +=
          0.5 / particles.inv_inertia[i] * norm2(particles.angular_velocity[i]);
    }
  }
  engine_.balance_blocks(n);  // again, now that the contacts are known (the build had only the lists)
  wall_force_previous_.resize(walls.size());
  for (std::size_t w = 0; w < walls.size(); ++w) wall_force_previous_[w] = -walls[w].force_from_particles;
  initialised_ = true;
}

double critical_time_step(const Particles& particles, const std::vector<Wall>& walls,
                          const PairTable& pairs) {
  // The pairs that can form: among the particles' materials and with the walls'.
  std::vector<char> present(static_cast<std::size_t>(pairs.count()), 0);
  for (std::int32_t m : particles.material)
    if (m >= 0 && m < pairs.count()) present[m] = 1;
  for (const Wall& w : walls)
    if (w.material >= 0 && w.material < pairs.count()) present[w.material] = 1;
  double dt = 0.0;
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const int a = particles.material[i];
    for (int b = 0; b < pairs.count(); ++b) {
      if (!present[b]) continue;
      const double d =
          critical_time_step(pairs(a, b), pairs.material(a), particles.radius[i], particles.mass[i]);
      if (dt == 0.0 || d < dt) dt = d;
    }
  }
  return dt;
}

void Simulation::update_time_step() {
  rayleigh_dt_ = sigran::critical_time_step(particles, walls, pairs);
  if (automatic_time_step_) {
    if (rayleigh_dt_ == 0.0)
      throw std::invalid_argument("no particles: the time step cannot be derived; set it");
    time_step = time_step_fraction * rayleigh_dt_;
  } else if (rayleigh_dt_ > 0.0 && time_step > rayleigh_dt_) {
    throw std::invalid_argument("time step " + std::to_string(time_step) +
                                " s exceeds the critical time step " + std::to_string(rayleigh_dt_) +
                                " s of the contact model (Rayleigh step for Hertz-Mindlin)");
  }
}

void Simulation::set_youngs_modulus(int material, double youngs_modulus, double shear_modulus) {
  pairs.set_elastic(material, youngs_modulus, shear_modulus);
  if (initialised_) update_time_step();
}

void Simulation::step() {
  advance();
  complete_step();
}

void Simulation::advance() {
  // Particles appended since the last initialise() (which sets up their lists): initialise again.
  if (!initialised_ || !engine_.ready_for(particles.size())) {
    complete_step();
    initialise();
  }
  kick_and_drift();
  for (auto& w : walls) {
    const Vec3 dx = time_step * w.velocity;
    w.center += dx;
    w.displacement += dx;
  }
  const ForceModel model = force_model();
  if (engine_.lists_need_rebuild(walls)) engine_.rebuild_lists(model);
  engine_.update_inner_list(model);
  engine_.compute_forces(model, true, true);
  kick_pending_ = true;
  update_walls();
  time_ += time_step;
  ++step_count_;
}

void Simulation::complete_step() {
  if (!kick_pending_ && !engine_.merge_pending()) return;
  const auto n = static_cast<std::int64_t>(particles.size());
  const double half = 0.5 * time_step;
  Particles& p = particles;
  const bool merge = engine_.merge_pending(), kick = kick_pending_;
#pragma omp parallel num_threads(engine_.team())
  {
    const auto [lo, hi] = thread_range(n);
    if (merge) engine_.merge_spill(p, lo, hi);
    if (kick)
      for (std::int64_t i = lo; i < hi; ++i) {
        p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];
        p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];
      }
  }
  engine_.clear_merge_pending();
  kick_pending_ = false;
}

void Simulation::require_complete(const char* what) const {
  if (kick_pending_ || engine_.merge_pending())
    throw std::logic_error(
        std::string("Simulation::") + what +
        ": the last step's closing half kick is pending (read from within run_while's callback, which "
        "may read only its StepView)");
}

void Simulation::kick_and_drift() {
  const auto n = static_cast<std::int64_t>(particles.size());
  const double dt = time_step, half = 0.5 * time_step;
  Particles& p = particles;
  const Vec3 g = gravity;
  const Vec3* __restrict__ at_build = engine_.position_at_build();
  for (auto& t : gravity_power_) t.value = 0.0;  // a region given fewer threads leaves some unwritten
  double* __restrict__ load = engine_.damping_load();
  double* __restrict__ load_previous = engine_.damping_load_previous();
  double moved2 = 0.0, rate_max = 0.0;
  const bool pending = kick_pending_, merge = engine_.merge_pending();
  kick_pending_ = false;
  engine_.clear_merge_pending();
#pragma omp parallel num_threads(engine_.team()) reduction(max : moved2, rate_max)
  {
    double power = 0.0;
    const auto [lo, hi] = thread_range(n);
    // The last evaluation's shares on partners in higher blocks, added where the thread is about to
    // kick them (advance() defers the merge here: no barrier and no pass of its own).
    if (merge) engine_.merge_spill(p, lo, hi);
    for (std::int64_t i = lo; i < hi; ++i) {
      // The last step's closing half kick first, written as complete_step() writes it (so that the
      // compiler contracts both alike into fused multiply-adds): the same bytes as two passes.
      if (pending) {
        p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];
        p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];
      }
      p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];
      p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];
      p.force[i] = p.mass[i] * g;  // the next evaluation adds the contacts onto gravity
      p.torque[i] = {};
      // The last evaluation's damping load, complete now (merged above), is what the next one reads.
      rate_max = std::max(rate_max, load[i] * p.inv_mass[i]);
      load_previous[i] = load[i];
      load[i] = 0.0;
      p.position[i] += dt * p.velocity[i];
      power += p.mass[i] * dot(g, p.velocity[i]);
      // The list's rebuild test in the same pass: the largest displacement since the last build.
      moved2 = std::max(moved2, norm2(p.position[i] - at_build[i]));
    }
    gravity_power_[thread_id()].value = power;
  }
  double power = 0.0;
  for (const auto& t : gravity_power_) power += t.value;
  books_.gravity_work += power * dt;
  engine_.set_moved_since_build(std::sqrt(moved2));
  damping_rate_max_ = dt * rate_max;
}

void Simulation::update_walls() {
  for (std::size_t w = 0; w < walls.size(); ++w) {
    Wall& wall = walls[w];
    // Work of the wall on the particles over the step, trapezoidal in the force.
    const Vec3 on_particles = -wall.force_from_particles;
    const double work = 0.5 * dot(wall_force_previous_[w] + on_particles, wall.velocity) * time_step;
    wall.work += work;
    books_.boundary_work += work;
    wall_force_previous_[w] = on_particles;
    if (wall.motion == WallMotion::Controlled)
      wall.velocity = wall.controller->velocity(wall, time_ + time_step, time_step);
    else if (wall.motion == WallMotion::Fixed)
      wall.velocity = {};
  }
}

EnergyState Simulation::energy_state() const {
  require_complete("energy_state");
  EnergyState e;
  const Particles& p = particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    e.kinetic_translational += 0.5 * p.mass[i] * norm2(p.velocity[i]);
    e.kinetic_rotational += 0.5 / p.inv_inertia[i] * norm2(p.angular_velocity[i]);
  }
  const NeighborList& lists = engine_.neighbors();
  for (const auto& segment : lists.contacts.segments)
    for (const PairContact& c : segment) {
      const double dist = norm(domain.minimum_image(p.position[c.i] - p.position[c.j]));
      const double overlap = p.radius[c.i] + p.radius[c.j] - dist;
      if (overlap <= 0.0) continue;
      const PairParams& pp = pairs(p.material[c.i], p.material[c.j]);
      add_contact_energy(e, pp, p.radius[c.i] * p.radius[c.j] / (p.radius[c.i] + p.radius[c.j]), overlap,
                         c.history);
    }
  for (std::size_t w = 0; w < walls.size() && w < lists.walls.size(); ++w) {
    const WallList& wl = lists.walls[w];
    for (std::size_t k = 0; k < wl.particles.size(); ++k) {
      const std::int32_t i = wl.particles[k];
      Vec3 normal;
      double overlap;
      if (!wall_contact(walls[w], p.position[i], p.radius[i], 0.0, normal, overlap) || overlap <= 0.0)
        continue;
      add_contact_energy(e, pairs(p.material[i], walls[w].material), p.radius[i], overlap, wl.history[k]);
    }
  }
  return e;
}

std::size_t Simulation::lost_particles() const {
  std::size_t lost = 0;
  for (const Vec3& x : particles.position)
    if (!domain.contains(x)) ++lost;
  return lost;
}

std::vector<std::int32_t> Simulation::sort_spatially(SpatialOrder order) {
  complete_step();
  // Lists of every particle are what renumber needs: a simulation with particles added since its last
  // initialise() is initialised again first. The order comes from the positions alone (no extra build,
  // which would change the lists' reference positions and cost a third list's memory at its peak).
  if (!initialised_ || !engine_.ready_for(particles.size())) initialise();
  const std::vector<std::int32_t> old_of_new = engine_.spatial_order(order, particles, domain, skin);
  std::vector<std::int32_t> new_of_old(old_of_new.size());
  for (std::size_t k = 0; k < old_of_new.size(); ++k)
    new_of_old[old_of_new[k]] = static_cast<std::int32_t>(k);
  permute_particles(particles, old_of_new);
  engine_.renumber(old_of_new, new_of_old);
  return new_of_old;
}

void Simulation::set_threads(int threads) {
  if (threads < 1 || threads > 4096) throw std::invalid_argument("threads must lie in [1, 4096]");
  complete_step();
  engine_.set_team(threads, walls.size());
  gravity_power_.resize(static_cast<std::size_t>(threads));
}

}  // namespace sigran
