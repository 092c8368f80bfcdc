// Simulation step pipeline, integrator, contact loops and energy books (see simulation.hpp).
#include "sigran/solver/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "sigran/contact/contact_law.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace sigran {

namespace {
int max_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}
int thread_id() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
int threads_here() {  // in the enclosing parallel region (OpenMP may give fewer than asked)
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}
// Stored elastic energy of one contact: normal 2/5 K_n dn^(5/2), tangential |F_ct|^2 / (2 k_t).
void add_contact_energy(EnergyState& e, const PairParams& pp, double r_eff, double overlap,
                        const TangentialHistory& h) {
  e.elastic_normal +=
      hertz::elastic_energy(hertz::stiffness_coefficient(pp.effective_youngs, r_eff), overlap);
  if (h.stiffness > 0.0) e.elastic_tangential += norm2(h.spring_force) / (2.0 * h.stiffness);
}
}  // namespace

double rayleigh_time_step(double radius, const Material& m) {
  return std::numbers::pi * radius * std::sqrt(m.density / m.shear_modulus) /
         (0.1631 * m.poisson_ratio + 0.8766);
}

void Simulation::initialise() {
  const std::size_t n = particles.size();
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
  if (!initialised_) team_ = max_threads();
  allocate_buffers();
  for (auto& w : walls) {
    if (w.motion == WallMotion::Controlled && !w.controller)
      throw std::invalid_argument("wall '" + w.name + "' is controlled but has no controller");
    w.n = cross(w.u, w.v);
  }
  rebuild_lists();
  if (!initialised_) {
    compute_forces();
    initial_energy_ = energy_state();
  } else {
    // Again, after particles or walls were added: the forces are evaluated at an instant already
    // integrated, so the contact histories, the books and the energy baseline must not move (appended
    // particles and walls start at rest and out of contact, so the books stay consistent).
    std::vector<TangentialHistory> pair_history = lists_.pairs.history;
    std::vector<std::vector<TangentialHistory>> wall_history;
    for (const WallList& wl : lists_.walls) wall_history.push_back(wl.history);
    const EnergyBooks books = books_;
    const std::vector<double> sliding = particles.dissipated_sliding, rolling = particles.dissipated_rolling;
    compute_forces();
    lists_.pairs.history = std::move(pair_history);
    for (std::size_t w = 0; w < lists_.walls.size(); ++w)
      lists_.walls[w].history = std::move(wall_history[w]);
    books_ = books;
    particles.dissipated_sliding = sliding;
    particles.dissipated_rolling = rolling;
  }
  wall_force_previous_.resize(walls.size());
  for (std::size_t w = 0; w < walls.size(); ++w) wall_force_previous_[w] = -walls[w].force_from_particles;
  initialised_ = true;
}

void Simulation::update_time_step() {
  rayleigh_dt_ = 0.0;
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const double dt_r = rayleigh_time_step(particles.radius[i], pairs.material(particles.material[i]));
    if (rayleigh_dt_ == 0.0 || dt_r < rayleigh_dt_) rayleigh_dt_ = dt_r;
  }
  if (automatic_time_step_) {
    if (rayleigh_dt_ == 0.0)
      throw std::invalid_argument("no particles: the time step cannot be derived; set it");
    time_step = time_step_fraction * rayleigh_dt_;
  } else if (rayleigh_dt_ > 0.0 && time_step > rayleigh_dt_) {
    throw std::invalid_argument("time step " + std::to_string(time_step) + " s exceeds the Rayleigh limit " +
                                std::to_string(rayleigh_dt_) + " s of the smallest particle");
  }
}

void Simulation::set_youngs_modulus(int material, double youngs_modulus, double shear_modulus) {
  pairs.set_elastic(material, youngs_modulus, shear_modulus);
  if (initialised_) update_time_step();
}

void Simulation::step() {
  if (!initialised_) initialise();
  kick_and_drift();
  for (auto& w : walls) {
    const Vec3 dx = time_step * w.velocity;
    w.center += dx;
    w.displacement += dx;
  }
  if (lists_need_rebuild()) rebuild_lists();
  compute_forces();
  kick();
  update_walls();
  time_ += time_step;
  ++step_count_;
}

void Simulation::kick_and_drift() {
  const auto n = static_cast<std::int64_t>(particles.size());
  const double dt = time_step, half = 0.5 * time_step;
  Particles& p = particles;
  const Vec3 g = gravity;
  for (auto& b : buffers_) b.gravity_power = 0.0;  // a region given fewer threads leaves some unwritten
#pragma omp parallel num_threads(team_)
  {
    double power = 0.0;
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) {
      p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];
      p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];
      p.position[i] += dt * p.velocity[i];
      p.rotation[i] += dt * p.angular_velocity[i];
      power += p.mass[i] * dot(g, p.velocity[i]);
    }
    buffers_[thread_id()].gravity_power = power;
  }
  double power = 0.0;
  for (const auto& b : buffers_) power += b.gravity_power;
  books_.gravity_work += power * dt;
}

void Simulation::kick() {
  const auto n = static_cast<std::int64_t>(particles.size());
  const double half = 0.5 * time_step;
  Particles& p = particles;
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < n; ++i) {
    p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];
    p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];
  }
}

bool Simulation::lists_need_rebuild() const {
  const auto n = static_cast<std::int64_t>(particles.size());
  double max2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : max2)
  for (std::int64_t i = 0; i < n; ++i)
    max2 = std::max(max2, norm2(particles.position[i] - position_at_build_[i]));
  double wall_max = 0.0;
  for (std::size_t w = 0; w < walls.size(); ++w)
    wall_max = std::max(wall_max, norm(walls[w].center - wall_position_at_build_[w]));
  const double particle_max = std::sqrt(max2);
  return 2.0 * particle_max >= skin || particle_max + wall_max >= skin;
}

void Simulation::rebuild_lists() {
  for (auto& x : particles.position) x = domain.wrap(x);
  lists_.build(particles, domain, walls, skin);
  ++list_builds_;
  position_at_build_ = particles.position;
  wall_position_at_build_.resize(walls.size());
  for (std::size_t w = 0; w < walls.size(); ++w) wall_position_at_build_[w] = walls[w].center;
}

template <bool Periodic>
void Simulation::pair_forces(ThreadBuffers& buf) {
  const Particles& p = particles;
  PairList& list = lists_.pairs;
  const double dt = time_step;
  // Scalar sums kept in registers, written once: the buffers' scalars share cache lines with pointers.
  double d_sliding = 0.0, d_rolling = 0.0, d_damping = 0.0;
  std::size_t contacts = 0;
  // Raw, non-aliasing pointers: through the std::vectors the compiler must assume that every store to a
  // force may have changed a vector's own data pointer, and reloads about ten of them per contact.
  Vec3* __restrict__ force = buf.force.data();
  Vec3* __restrict__ torque = buf.torque.data();
  double* __restrict__ sliding = buf.sliding.data();
  double* __restrict__ rolling = buf.rolling.data();
  const Vec3* __restrict__ position = p.position.data();
  const Vec3* __restrict__ velocity = p.velocity.data();
  const Vec3* __restrict__ spin = p.angular_velocity.data();
  const double* __restrict__ radius = p.radius.data();
  const double* __restrict__ inv_mass = p.inv_mass.data();
  const double* __restrict__ inv_inertia = p.inv_inertia.data();
  const std::int32_t* __restrict__ material = p.material.data();
  const std::int32_t* __restrict__ offsets = list.offsets.data();
  const std::int32_t* __restrict__ neighbors = list.neighbors.data();
  TangentialHistory* __restrict__ history = list.history.data();
  const Domain box = domain;
  for (std::int32_t i = static_cast<std::int32_t>(buf.first); i < static_cast<std::int32_t>(buf.last); ++i) {
    const Vec3 xi = position[i];
    const double ri = radius[i];
    const int mi = material[i];
    const std::int32_t row_end = offsets[i + 1];
    for (std::int32_t k = offsets[i]; k < row_end; ++k) {
      const std::int32_t j = neighbors[k];
      Vec3 d = xi - position[j];
      if constexpr (Periodic) d = box.minimum_image(d);
      const double rj = radius[j];
      const double rsum = ri + rj;
      const double dist2 = norm2(d);
      TangentialHistory& h = history[k];
      if (dist2 >= rsum * rsum) {
        if (h.stiffness != 0.0) {  // opened this step
          const Vec3 nn = (1.0 / std::sqrt(dist2)) * d;
          const Vec3 v_rel = velocity[i] - velocity[j] - cross(ri * spin[i] + rj * spin[j], nn);
          d_damping += close_contact(h, v_rel, dt);
        }
        continue;
      }
      const double dist = std::sqrt(dist2);
      ContactGeometry g;
      g.normal = (1.0 / dist) * d;
      g.overlap = rsum - dist;
      g.v_rel = velocity[i] - velocity[j] - cross(ri * spin[i] + rj * spin[j], g.normal);
      g.w_rel = spin[i] - spin[j];
      g.r_eff = ri * rj / rsum;
      g.m_eff = 1.0 / (inv_mass[i] + inv_mass[j]);
      g.inertia_eff = 1.0 / (inv_inertia[i] + inv_inertia[j]);
      const ContactForces c = contact_force(pairs.constants(mi, material[j]), g, h, dt);
      force[i] += c.force;
      force[j] -= c.force;
      torque[i] += c.rolling_torque - ri * c.n_cross_ft;
      torque[j] -= c.rolling_torque + rj * c.n_cross_ft;
      sliding[i] += 0.5 * c.dissipated_sliding;
      sliding[j] += 0.5 * c.dissipated_sliding;
      rolling[i] += 0.5 * c.dissipated_rolling;
      rolling[j] += 0.5 * c.dissipated_rolling;
      d_sliding += c.dissipated_sliding;
      d_rolling += c.dissipated_rolling;
      d_damping += c.dissipated_damping;
      ++contacts;
    }
  }
  buf.d_sliding += d_sliding;
  buf.d_rolling += d_rolling;
  buf.d_damping += d_damping;
  buf.contacts += contacts;
}

void Simulation::wall_forces(ThreadBuffers& buf) {
  const Particles& p = particles;
  const double dt = time_step;
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const Wall& wall = walls[w];
    WallList& list = lists_.walls[w];
    // This thread's own particles only (the list is sorted by particle): its buffer stays within the
    // range that its pair rows write, and the reduction reads no more than that.
    const auto begin =
        std::lower_bound(list.particles.begin(), list.particles.end(), static_cast<std::int32_t>(buf.first));
    const auto end = std::lower_bound(begin, list.particles.end(), static_cast<std::int32_t>(buf.last));
    const std::int64_t k0 = begin - list.particles.begin(), k1 = end - list.particles.begin();
    Vec3 wf, wt;
    for (std::int64_t k = k0; k < k1; ++k) {
      const std::int32_t i = list.particles[k];
      TangentialHistory& h = list.history[k];
      ContactGeometry g;
      const double ri = p.radius[i];
      const bool near = wall_contact(wall, p.position[i], ri, 0.0, g.normal, g.overlap);
      if (!near || g.overlap <= 0.0) {
        if (h.stiffness != 0.0) {  // opened this step
          if (!near)
            wall_contact(wall, p.position[i], ri, std::numeric_limits<double>::max(), g.normal, g.overlap);
          buf.d_damping += close_contact(
              h, p.velocity[i] - wall.velocity - cross(ri * p.angular_velocity[i], g.normal), dt);
        }
        continue;
      }
      g.v_rel = p.velocity[i] - wall.velocity - cross(ri * p.angular_velocity[i], g.normal);
      g.w_rel = p.angular_velocity[i];
      g.r_eff = ri;
      g.m_eff = p.mass[i];
      g.inertia_eff = 1.0 / p.inv_inertia[i];
      const ContactForces c = contact_force(pairs.constants(p.material[i], wall.material), g, h, dt);
      buf.force[i] += c.force;
      buf.torque[i] += c.rolling_torque - ri * c.n_cross_ft;
      buf.sliding[i] += c.dissipated_sliding;
      buf.rolling[i] += c.dissipated_rolling;
      buf.d_sliding += c.dissipated_sliding;
      buf.d_rolling += c.dissipated_rolling;
      buf.d_damping += c.dissipated_damping;
      ++buf.contacts;
      // Reaction on the wall at the contact point.
      const Vec3 point = p.position[i] - ri * g.normal;
      wf -= c.force;
      wt -= cross(point - wall.center, c.force) + c.rolling_torque;
    }
    buf.wall_force[w] += wf;
    buf.wall_torque[w] += wt;
  }
}

void Simulation::compute_forces() {
  const auto n = static_cast<std::int64_t>(particles.size());
  const bool periodic = domain.any_periodic();
#pragma omp parallel num_threads(team_)
  {
    // Each thread owns a contiguous block of particles, [first, last): it evaluates their pair rows
    // (partners j > i, mostly just above the block once the particles are sorted spatially) and their
    // wall contacts, so it writes its buffer only in [first, touched). Only that range is cleared and
    // reduced: with T threads each clears and the reduction reads about n / T entries per buffer, not n.
    // Blocks are per buffer (team_ of them); a thread takes every threads_here()-th, so that a region
    // given fewer threads than the team (nested, OMP_DYNAMIC) still evaluates every particle.
    for (int block = thread_id(); block < team_; block += threads_here()) {
      ThreadBuffers& buf = buffers_[block];
      buf.first = n * block / team_;
      buf.last = n * (block + 1) / team_;
      buf.touched = buf.last;
      const std::int32_t* offsets = lists_.pairs.offsets.data();
      const std::int32_t* neighbors = lists_.pairs.neighbors.data();
      for (std::int64_t i = buf.first; i < buf.last; ++i)
        if (offsets[i + 1] > offsets[i])
          buf.touched = std::max<std::int64_t>(buf.touched, neighbors[offsets[i + 1] - 1] + 1);
      std::fill(buf.force.begin() + buf.first, buf.force.begin() + buf.touched, Vec3{});
      std::fill(buf.torque.begin() + buf.first, buf.torque.begin() + buf.touched, Vec3{});
      std::fill(buf.sliding.begin() + buf.first, buf.sliding.begin() + buf.touched, 0.0);
      std::fill(buf.rolling.begin() + buf.first, buf.rolling.begin() + buf.touched, 0.0);
      std::fill(buf.wall_force.begin(), buf.wall_force.end(), Vec3{});
      std::fill(buf.wall_torque.begin(), buf.wall_torque.end(), Vec3{});
      buf.d_sliding = buf.d_rolling = buf.d_damping = 0.0;
      buf.contacts = 0;
      if (periodic)
        pair_forces<true>(buf);
      else
        pair_forces<false>(buf);
      wall_forces(buf);
    }
#pragma omp barrier
    Particles& p = particles;
    const Vec3 g = gravity;
#pragma omp for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) {
      Vec3 f = p.mass[i] * g, t;
      double ds = 0.0, dr = 0.0;
      for (const auto& b : buffers_) {
        if (i < b.first || i >= b.touched) continue;
        f += b.force[i];
        t += b.torque[i];
        ds += b.sliding[i];
        dr += b.rolling[i];
      }
      p.force[i] = f;
      p.torque[i] = t;
      p.dissipated_sliding[i] += ds;
      p.dissipated_rolling[i] += dr;
    }
  }
  contacts_ = 0;
  for (std::size_t w = 0; w < walls.size(); ++w) {
    walls[w].force_from_particles = {};
    walls[w].torque_from_particles = {};
  }
  for (const auto& b : buffers_) {
    books_.sliding += b.d_sliding;
    books_.rolling += b.d_rolling;
    books_.damping += b.d_damping;
    contacts_ += b.contacts;
    for (std::size_t w = 0; w < walls.size(); ++w) {
      walls[w].force_from_particles += b.wall_force[w];
      walls[w].torque_from_particles += b.wall_torque[w];
    }
  }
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
  EnergyState e;
  const Particles& p = particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    e.kinetic_translational += 0.5 * p.mass[i] * norm2(p.velocity[i]);
    e.kinetic_rotational += 0.5 / p.inv_inertia[i] * norm2(p.angular_velocity[i]);
  }
  const PairList& list = lists_.pairs;
  for (std::size_t i = 0; i + 1 < list.offsets.size(); ++i)
    for (std::int32_t k = list.offsets[i]; k < list.offsets[i + 1]; ++k) {
      const std::int32_t j = list.neighbors[k];
      const double dist = norm(domain.minimum_image(p.position[i] - p.position[j]));
      const double overlap = p.radius[i] + p.radius[j] - dist;
      if (overlap <= 0.0) continue;
      const PairParams& pp = pairs(p.material[i], p.material[j]);
      add_contact_energy(e, pp, p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]), overlap,
                         list.history[k]);
    }
  for (std::size_t w = 0; w < walls.size() && w < lists_.walls.size(); ++w) {
    const WallList& wl = lists_.walls[w];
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

namespace {
constexpr std::uint64_t kSimulationTag = 0x53494752414e5331ull;  // "SIGRANS1": the layout below, version 1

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

void Simulation::save(BinaryWriter& out) const {
  out.put(kSimulationTag);
  pairs.save(out);
  const Particles& p = particles;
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
  out.put<std::uint64_t>(walls.size());
  for (const Wall& w : walls) put_wall(out, w);
  out.put(domain);
  out.put(gravity);
  for (double x : {time_step, time_step_fraction, skin, time_, rayleigh_dt_}) out.put(x);
  lists_.save(out);
  out.put(position_at_build_);
  out.put(wall_position_at_build_);
  out.put(wall_force_previous_);
  out.put(books_);
  out.put(initial_energy_);
  out.put<std::uint64_t>(step_count_);
  out.put<std::uint64_t>(list_builds_);
  out.put<std::uint64_t>(contacts_);
  out.put<std::uint8_t>(initialised_ ? 1 : 0);
  out.put<std::uint8_t>(automatic_time_step_ ? 1 : 0);
  out.put<std::int32_t>(team_);
  out.put(kSimulationTag);
}

void Simulation::load(BinaryReader& in) {
  if (in.get<std::uint64_t>() != kSimulationTag)
    in.fail("not a SiGran simulation state (or another version)");
  pairs.load(in);
  Particles& p = particles;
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
  walls.clear();
  const auto wall_count = in.get<std::uint64_t>();
  for (std::uint64_t w = 0; w < wall_count; ++w) walls.push_back(get_wall(in));
  in.get(domain);
  in.get(gravity);
  for (double* x : {&time_step, &time_step_fraction, &skin, &time_, &rayleigh_dt_}) in.get(*x);
  lists_.load(in);
  in.get(position_at_build_);
  in.get(wall_position_at_build_);
  in.get(wall_force_previous_);
  in.get(books_);
  in.get(initial_energy_);
  step_count_ = in.get<std::uint64_t>();
  list_builds_ = in.get<std::uint64_t>();
  contacts_ = in.get<std::uint64_t>();
  initialised_ = in.get<std::uint8_t>() != 0;
  automatic_time_step_ = in.get<std::uint8_t>() != 0;
  team_ = in.get<std::int32_t>();
  if (team_ < 1 || team_ > 4096) in.fail("bad thread count");
  if (in.get<std::uint64_t>() != kSimulationTag) in.fail("state does not end where it should");
  if (lists_.pairs.offsets.size() != (initialised_ ? n + 1 : lists_.pairs.offsets.size()) ||
      lists_.walls.size() != (initialised_ ? walls.size() : lists_.walls.size()))
    in.fail("neighbour lists do not match the particles and walls");
  // Everything the step indexes by particle, wall or material must fit, or a checkpoint of another build
  // (or a bug) would read out of bounds instead of being refused.
  bool fits = lists_.pairs.history.size() == lists_.pairs.neighbors.size();
  for (const WallList& wl : lists_.walls) fits = fits && wl.history.size() == wl.particles.size();
  if (initialised_)
    fits = fits && position_at_build_.size() == n && wall_position_at_build_.size() == walls.size() &&
           wall_force_previous_.size() == walls.size() &&
           (lists_.pairs.offsets.empty() ||
            static_cast<std::size_t>(lists_.pairs.offsets.back()) == lists_.pairs.neighbors.size());
  for (std::int32_t j : lists_.pairs.neighbors) fits = fits && j >= 0 && static_cast<std::size_t>(j) < n;
  for (std::int32_t m : p.material) fits = fits && m >= 0 && m < pairs.count();
  for (const Wall& w : walls) fits = fits && w.material >= 0 && w.material < pairs.count();
  if (!fits) in.fail("inconsistent state (lists, walls or materials out of range)");
  allocate_buffers();  // scratch of the force evaluation, zeroed at every step
}

namespace {
template <class T>
void permute(std::vector<T>& values, const std::vector<std::int32_t>& old_of_new) {
  std::vector<T> out(values.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = values[old_of_new[k]];
  values.swap(out);
}
}  // namespace

std::vector<std::int32_t> Simulation::sort_spatially() {
  // Lists of every particle are what renumber needs: a simulation with particles added since its last
  // initialise() is initialised again first. The order comes from the positions alone (no extra build,
  // which would change the lists' reference positions and cost a third list's memory at its peak).
  if (!initialised_ || lists_.pairs.offsets.size() != particles.size() + 1 || buffers_.empty() ||
      buffers_.front().force.size() != particles.size())
    initialise();
  const std::vector<std::int32_t> old_of_new = lists_.bin_cells(particles, domain, skin);
  std::vector<std::int32_t> new_of_old(old_of_new.size());
  for (std::size_t k = 0; k < old_of_new.size(); ++k)
    new_of_old[old_of_new[k]] = static_cast<std::int32_t>(k);
  Particles& p = particles;
  // Every array of Particles, each once: one added there must be added here (the size check says so).
  static_assert(sizeof(Particles) == 13 * sizeof(std::vector<double>), "sort_spatially: permute every array");
  for (auto* v : {&p.position, &p.velocity, &p.angular_velocity, &p.force, &p.torque, &p.rotation})
    permute(*v, old_of_new);
  for (auto* v :
       {&p.dissipated_sliding, &p.dissipated_rolling, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia})
    permute(*v, old_of_new);
  permute(p.material, old_of_new);
  permute(position_at_build_, old_of_new);
  lists_.renumber(new_of_old);
  return new_of_old;
}

void Simulation::allocate_buffers() {
  const std::size_t n = particles.size();
  buffers_.resize(static_cast<std::size_t>(team_));
  for (auto& b : buffers_) {
    b.force.assign(n, {});
    b.torque.assign(n, {});
    b.sliding.assign(n, 0.0);
    b.rolling.assign(n, 0.0);
    b.wall_force.assign(walls.size(), {});
    b.wall_torque.assign(walls.size(), {});
  }
}

}  // namespace sigran
