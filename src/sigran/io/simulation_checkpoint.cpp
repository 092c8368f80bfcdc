// Checkpoints of a simulation: the whole model and state, bit for bit (see simulation_checkpoint.hpp).
#include "sigran/io/simulation_checkpoint.hpp"

#include <algorithm>
#include <cmath>

namespace sigran {

namespace {
// "SIGRANS2": the layout below (2026-12-15: contact history per touching pair, block bounds); "SIGRANS1",
// with a history per listed pair and no block bounds, is still read (converted).
constexpr std::uint64_t kSimulationTagV1 = 0x53494752414e5331ull;
constexpr std::uint64_t kSimulationTagV2 = 0x53494752414e5332ull;  // before the rolling torque history
// Layout 3 (fd02d28): the damping loads without the previous ones, which a resume takes equal to them.
constexpr std::uint64_t kSimulationTagV3 = 0x53494752414e5333ull;
// Layout 4 (0204bc1): before the adaptive skin; read with the lists' skin equal to `skin`.
constexpr std::uint64_t kSimulationTagV4 = 0x53494752414e5334ull;
// Layout 5 (fe0aeee and before): pair parameters of the Hertz-Mindlin model only.
constexpr std::uint64_t kSimulationTagV5 = 0x53494752414e5335ull;
constexpr std::uint64_t kSimulationTag = 0x53494752414e5336ull;

void put_wall(BinaryWriter& out, const Wall& w) {
  out.put(w.name);
  for (const Vec3& v :
       {w.center, w.u, w.v, w.n, w.velocity, w.force_from_particles, w.torque_from_particles, w.displacement})
    out.put(v);
  for (double x : {w.half_u, w.half_v, w.thickness, w.work}) out.put(x);
  out.put<std::int32_t>(w.material);
  out.put<std::int32_t>(static_cast<std::int32_t>(w.motion));
  out.put<std::uint8_t>(w.controller ? 1 : 0);
  if (w.controller) w.controller->save(out);
}

Wall get_wall(BinaryReader& in) {
  Wall w;
  in.get(w.name);
  for (Vec3* v : {&w.center, &w.u, &w.v, &w.n, &w.velocity, &w.force_from_particles, &w.torque_from_particles,
                  &w.displacement})
    in.get(*v);
  for (double* x : {&w.half_u, &w.half_v, &w.thickness, &w.work}) in.get(*x);
  w.material = in.get<std::int32_t>();
  const auto motion = in.get<std::int32_t>();
  if (motion < 0 || motion > static_cast<std::int32_t>(WallMotion::Controlled)) in.fail("bad wall motion");
  w.motion = static_cast<WallMotion>(motion);
  if (in.get<std::uint8_t>() != 0) w.controller = load_controller(in);
  return w;
}
}  // namespace

void SimulationCheckpoint::save(const Simulation& sim, BinaryWriter& out) {
  sim.require_complete("save");
  const ForceEngine& engine = sim.engine_;
  out.put(kSimulationTag);
  sim.pairs.save(out);
  const Particles& p = sim.particles;
  out.put(p.position);
  out.put(p.velocity);
  out.put(p.angular_velocity);
  out.put(p.force);
  out.put(p.torque);
  out.put(p.rotation);
  out.put(p.dissipated_sliding);
  out.put(p.dissipated_rolling);
  out.put(p.radius);
  out.put(p.mass);
  out.put(p.inv_mass);
  out.put(p.inv_inertia);
  out.put(p.material);
  out.put<std::uint64_t>(sim.walls.size());
  for (const Wall& w : sim.walls) put_wall(out, w);
  out.put(sim.domain);
  out.put(sim.gravity);
  for (double x : {sim.time_step, sim.time_step_fraction, sim.skin, sim.time_, sim.rayleigh_dt_}) out.put(x);
  engine.lists_.save(out);
  out.put(engine.position_at_build_);
  out.put(engine.block_start_);
  out.put(engine.wall_position_at_build_);
  out.put(sim.wall_force_previous_);
  out.put(sim.books_);
  out.put(sim.initial_energy_);
  out.put<std::uint64_t>(sim.step_count_);
  out.put<std::uint64_t>(engine.list_builds_);
  out.put<std::uint64_t>(engine.contacts_);
  out.put<std::uint8_t>(sim.initialised_ ? 1 : 0);
  out.put<std::uint8_t>(sim.automatic_time_step_ ? 1 : 0);
  out.put<std::int32_t>(engine.team_);
  out.put<std::uint8_t>(sim.damping_integration == Simulation::DampingIntegration::Implicit ? 1 : 0);
  out.put(engine.damping_load_);
  out.put(engine.damping_load_previous_);  // read by an evaluation before the next kick (initialise() again)
  out.put(sim.damping_rate_max_);
  out.put(engine.list_skin_);
  out.put<std::uint64_t>(engine.step_at_build_);
  out.put(kSimulationTag);
}

void SimulationCheckpoint::load(Simulation& sim, BinaryReader& in) {
  ForceEngine& engine = sim.engine_;
  sim.kick_pending_ = false;
  engine.merge_pending_ = false;  // what was held before is replaced whole
  const auto tag = in.get<std::uint64_t>();
  if (tag != kSimulationTag && tag != kSimulationTagV5 && tag != kSimulationTagV4 &&
      tag != kSimulationTagV3 && tag != kSimulationTagV2 && tag != kSimulationTagV1)
    in.fail("not a SiGran simulation state (or another version)");
  const bool v1 = tag == kSimulationTagV1;
  const int layout = v1                        ? 1
                     : tag == kSimulationTagV2 ? 2
                     : tag == kSimulationTagV3 ? 3
                     : tag == kSimulationTagV4 ? 4
                     : tag == kSimulationTagV5 ? 5
                                               : 6;
  sim.pairs.load(in, layout);
  Particles& p = sim.particles;
  in.get(p.position);
  in.get(p.velocity);
  in.get(p.angular_velocity);
  in.get(p.force);
  in.get(p.torque);
  in.get(p.rotation);
  in.get(p.dissipated_sliding);
  in.get(p.dissipated_rolling);
  in.get(p.radius);
  in.get(p.mass);
  in.get(p.inv_mass);
  in.get(p.inv_inertia);
  in.get(p.material);
  const std::size_t n = p.size();
  for (std::size_t size :
       {p.position.size(), p.velocity.size(), p.angular_velocity.size(), p.force.size(), p.torque.size(),
        p.rotation.size(), p.dissipated_sliding.size(), p.dissipated_rolling.size(), p.mass.size(),
        p.inv_mass.size(), p.inv_inertia.size(), p.material.size()})
    if (size != n) in.fail("particle arrays of different lengths");
  sim.walls.clear();
  const auto wall_count = in.get<std::uint64_t>();
  for (std::uint64_t w = 0; w < wall_count; ++w) sim.walls.push_back(get_wall(in));
  in.get(sim.domain);
  in.get(sim.gravity);
  for (double* x : {&sim.time_step, &sim.time_step_fraction, &sim.skin, &sim.time_, &sim.rayleigh_dt_})
    in.get(*x);
  engine.lists_.load(in, std::min(layout, 3));
  in.get(engine.position_at_build_);
  // The displacement since the last build, as the last drift measured it (a skin_used() after the read
  // must equal the original's: the list is rebuilt, and the skin adapted, at the same step).
  double moved2 = 0.0;
  if (engine.position_at_build_.size() == n)
    for (std::size_t i = 0; i < n; ++i)
      moved2 = std::max(moved2, norm2(p.position[i] - engine.position_at_build_[i]));
  engine.max_moved_since_build_ = std::sqrt(moved2);
  engine.block_start_.clear();  // v1: balanced at the first force evaluation
  if (!v1) in.get(engine.block_start_);
  engine.inner_valid_ = false;
  engine.scan_rows_valid_ = false;
  in.get(engine.wall_position_at_build_);
  in.get(sim.wall_force_previous_);
  in.get(sim.books_);
  in.get(sim.initial_energy_);
  sim.step_count_ = in.get<std::uint64_t>();
  engine.list_builds_ = in.get<std::uint64_t>();
  engine.contacts_ = in.get<std::uint64_t>();
  sim.initialised_ = in.get<std::uint8_t>() != 0;
  sim.automatic_time_step_ = in.get<std::uint8_t>() != 0;
  engine.team_ = in.get<std::int32_t>();
  if (engine.team_ < 1 || engine.team_ > 4096) in.fail("bad thread count");
  engine.damping_load_.assign(sim.initialised_ ? n : 0, 0.0);
  engine.damping_load_previous_ = engine.damping_load_;
  sim.damping_rate_max_ = 0.0;
  if (layout >= 3) {
    const auto implicit = in.get<std::uint8_t>();
    if (implicit > 1) in.fail("bad damping integration");
    sim.damping_integration =
        implicit ? Simulation::DampingIntegration::Implicit : Simulation::DampingIntegration::Explicit;
    in.get(engine.damping_load_);
    if (layout >= 4)
      in.get(engine.damping_load_previous_);
    else
      engine.damping_load_previous_ = engine.damping_load_;
    in.get(sim.damping_rate_max_);
    if (engine.damping_load_.size() != engine.damping_load_previous_.size() ||
        engine.damping_load_.size() != (sim.initialised_ ? n : engine.damping_load_.size()))
      in.fail("damping loads do not match the particles");
  }
  engine.list_skin_ = sim.skin;
  engine.step_at_build_ = sim.step_count_;
  if (layout >= 5) {
    in.get(engine.list_skin_);
    engine.step_at_build_ = in.get<std::uint64_t>();
    if (!(engine.list_skin_ > 0.0 && engine.list_skin_ <= sim.skin) ||
        engine.step_at_build_ > sim.step_count_)
      in.fail("bad neighbour-list skin");
  }
  engine.find_particle_material(p);
  if (in.get<std::uint64_t>() != tag) in.fail("state does not end where it should");
  if (engine.lists_.pairs.offsets.size() != (sim.initialised_ ? n + 1 : engine.lists_.pairs.offsets.size()) ||
      engine.lists_.walls.size() != (sim.initialised_ ? sim.walls.size() : engine.lists_.walls.size()))
    in.fail("neighbour lists do not match the particles and walls");
  // Everything the step indexes by particle, wall or material must fit, or a checkpoint of another build
  // (or a bug) would read out of bounds instead of being refused.
  // The force loop relies on more than bounds: rows strictly ascending above their particle (the spill
  // range and the block ownership follow from it), contacts sorted by (i, j) (the merge), blocks covering
  // the particles from 0.
  bool fits = true;
  const PairContact* before = nullptr;
  for (const auto& segment : engine.lists_.contacts.segments)
    for (const PairContact& c : segment) {
      fits = fits && c.i >= 0 && c.i < c.j && static_cast<std::size_t>(c.j) < n &&
             (!before || before->i < c.i || (before->i == c.i && before->j < c.j));
      before = &c;
    }
  const std::vector<std::int32_t>& offsets = engine.lists_.pairs.offsets;
  for (std::size_t i = 0; fits && i + 1 < offsets.size(); ++i) {
    fits = offsets[i] <= offsets[i + 1] &&
           offsets[i + 1] <= static_cast<std::int32_t>(engine.lists_.pairs.neighbors.size());
    for (std::int32_t k = offsets[i]; fits && k < offsets[i + 1]; ++k)
      fits = engine.lists_.pairs.neighbors[k] >
             (k == offsets[i] ? static_cast<std::int32_t>(i) : engine.lists_.pairs.neighbors[k - 1]);
  }
  fits = fits && (engine.block_start_.empty() ||
                  (engine.block_start_.size() == static_cast<std::size_t>(engine.team_) + 1 &&
                   engine.block_start_.front() == 0));
  for (const WallList& wl : engine.lists_.walls) fits = fits && wl.history.size() == wl.particles.size();
  if (sim.initialised_)
    fits = fits && engine.position_at_build_.size() == n &&
           engine.wall_position_at_build_.size() == sim.walls.size() &&
           sim.wall_force_previous_.size() == sim.walls.size() &&
           (engine.lists_.pairs.offsets.empty() ||
            static_cast<std::size_t>(engine.lists_.pairs.offsets.back()) ==
                engine.lists_.pairs.neighbors.size());
  for (std::int32_t j : engine.lists_.pairs.neighbors)
    fits = fits && j >= 0 && static_cast<std::size_t>(j) < n;
  for (std::size_t b = 0; b < engine.block_start_.size(); ++b)
    fits = fits && engine.block_start_[b] >= (b == 0 ? 0 : engine.block_start_[b - 1]) &&
           static_cast<std::size_t>(engine.block_start_[b]) <= n;
  for (std::int32_t m : p.material) fits = fits && m >= 0 && m < sim.pairs.count();
  for (const Wall& w : sim.walls) fits = fits && w.material >= 0 && w.material < sim.pairs.count();
  if (!fits) in.fail("inconsistent state (lists, walls or materials out of range)");
  engine.allocate_buffers(sim.walls.size());  // scratch of the force evaluation, zeroed at every step
  sim.gravity_power_.resize(static_cast<std::size_t>(engine.team_));
}

void save_simulation(const Simulation& sim, BinaryWriter& out) { SimulationCheckpoint::save(sim, out); }
void load_simulation(Simulation& sim, BinaryReader& in) { SimulationCheckpoint::load(sim, in); }

}  // namespace sigran
