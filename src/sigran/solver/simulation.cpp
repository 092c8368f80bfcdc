// Simulation step pipeline, integrator, contact loops and energy books (see simulation.hpp).
#include "sigran/solver/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

#include "sigran/contact/contact_law.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace sigran {

namespace {
constexpr int kPrefetchAhead = 16;  // contacts ahead in a batch whose partner's data is requested
// Contacts ahead in the last step's list (settled 100k bed: 1.01-1.06x over none; 16, 32, 128 no better).
constexpr std::size_t kHistoryAhead = 64;
constexpr std::size_t kHistoryWriteAhead = 32;  // contacts ahead in this step's (64: no better)
constexpr std::int64_t kWallAhead = 8;  // entries ahead in a wall list
constexpr double kPrefetchFromBytes = 32e6;  // Prefetch::Automatic: from this estimated step working set
// (i, j) as one number in the same order (i, then j; both >= 0): one comparison in the contact merge.
inline std::uint64_t pair_key(std::int32_t i, std::int32_t j) {
  return static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32 | static_cast<std::uint32_t>(j);
}
// The rotation after a step, rot + dt w, as kick_and_drift wrote it before it moved into the force loop
// (pair_forces): where there are fused multiply-adds, GCC contracted it into them, so the same bytes.
inline Vec3 rotated(const Vec3& rotation, double dt, const Vec3& spin) {
#ifdef __FMA__
  return {std::fma(dt, spin.x, rotation.x), std::fma(dt, spin.y, rotation.y), std::fma(dt, spin.z, rotation.z)};
#else
  return rotation + dt * spin;
#endif
}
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
// This thread's share of [0, n) in the enclosing region: the contiguous ranges of schedule(static) as
// libgomp deals them (the first n % T threads one more), so that the per-thread sums are unchanged.
std::pair<std::int64_t, std::int64_t> thread_range(std::int64_t n) {
  const std::int64_t t = thread_id(), threads = threads_here();
  std::int64_t q = n / threads, extra = n % threads;
  if (t < extra) ++q, extra = 0;
  const std::int64_t lo = q * t + extra;
  return {lo, lo + q};
}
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
  if (!(inner_skin_fraction >= 0.0))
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
  if (!initialised_) team_ = max_threads();
  allocate_buffers();
  damping_load_.resize(n, 0.0);
  damping_load_previous_.resize(n, 0.0);
  find_particle_material();
  for (auto& w : walls) {
    if (w.motion == WallMotion::Controlled && !w.controller)
      throw std::invalid_argument("wall '" + w.name + "' is controlled but has no controller");
    w.n = cross(w.u, w.v);
  }
  rebuild_lists();
  reset_forces();
  if (!initialised_) {
    compute_forces();
    initial_energy_ = energy_state();
  } else {
    // Again, after particles or walls were added: the forces are evaluated at an instant already
    // integrated, so the contact histories, the books and the energy baseline must not move (appended
    // particles and walls start at rest and out of contact, so the books stay consistent).
    const PairContacts pair_contacts = lists_.contacts;
    std::vector<std::vector<TangentialHistory>> wall_history;
    for (const WallList& wl : lists_.walls) wall_history.push_back(wl.history);
    const EnergyBooks books = books_;
    const std::vector<double> sliding = particles.dissipated_sliding, rolling = particles.dissipated_rolling;
    compute_forces();
    lists_.contacts = pair_contacts;
    for (std::size_t w = 0; w < lists_.walls.size(); ++w)
      lists_.walls[w].history = std::move(wall_history[w]);
    books_ = books;
    particles.dissipated_sliding = sliding;
    particles.dissipated_rolling = rolling;
  }
  balance_blocks();  // again, now that the contacts are known (the build had only the lists)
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
  if (!initialised_ || position_at_build_.size() != particles.size()) {
    complete_step();
    initialise();
  }
  kick_and_drift();
  for (auto& w : walls) {
    const Vec3 dx = time_step * w.velocity;
    w.center += dx;
    w.displacement += dx;
  }
  if (lists_need_rebuild()) rebuild_lists();
  update_inner_list();
  compute_forces(true, true);
  kick_pending_ = true;
  update_walls();
  time_ += time_step;
  ++step_count_;
}

void Simulation::complete_step() {
  if (!kick_pending_ && !merge_pending_) return;
  const auto n = static_cast<std::int64_t>(particles.size());
  const double half = 0.5 * time_step;
  Particles& p = particles;
  const bool merge = merge_pending_, kick = kick_pending_;
#pragma omp parallel num_threads(team_)
  {
    const auto [lo, hi] = thread_range(n);
    if (merge) merge_spill(lo, hi);
    if (kick)
      for (std::int64_t i = lo; i < hi; ++i) {
        p.velocity[i] += (half * p.inv_mass[i]) * p.force[i];
        p.angular_velocity[i] += (half * p.inv_inertia[i]) * p.torque[i];
      }
  }
  merge_pending_ = kick_pending_ = false;
}

void Simulation::merge_spill(std::int64_t lo, std::int64_t hi) {
  Particles& p = particles;
  // Block by block from the lowest: a particle receives its lower blocks' shares in block order, so the
  // sums are those of every run with this team. A buffer's bounds (last, touched) are those of the
  // evaluation that wrote it.
  for (ThreadBuffers& spill : buffers_) {
    const std::int64_t end = std::min(hi, spill.touched);
    for (std::int64_t i = std::max(lo, spill.last); i < end; ++i) {
      const std::int64_t k = i - spill.last;
      p.force[i] += spill.force[k];
      p.torque[i] += spill.torque[k];
      p.dissipated_sliding[i] += spill.sliding[k];
      p.dissipated_rolling[i] += spill.rolling[k];
      damping_load_[i] += spill.damping_load[k];
      spill.force[k] = spill.torque[k] = Vec3{};
      spill.sliding[k] = spill.rolling[k] = spill.damping_load[k] = 0.0;
    }
  }
}

void Simulation::require_complete(const char* what) const {
  if (kick_pending_ || merge_pending_)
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
  const Vec3* __restrict__ at_build = position_at_build_.data();
  for (auto& b : buffers_) b.gravity_power = 0.0;  // a region given fewer threads leaves some unwritten
  double* __restrict__ load = damping_load_.data();
  double* __restrict__ load_previous = damping_load_previous_.data();
  double moved2 = 0.0, rate_max = 0.0;
  const bool pending = kick_pending_, merge = merge_pending_;
  kick_pending_ = merge_pending_ = false;
#pragma omp parallel num_threads(team_) reduction(max : moved2, rate_max)
  {
    double power = 0.0;
    const auto [lo, hi] = thread_range(n);
    // The last evaluation's shares on partners in higher blocks, added where the thread is about to
    // kick them (advance() defers the merge here: no barrier and no pass of its own).
    if (merge) merge_spill(lo, hi);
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
    buffers_[thread_id()].gravity_power = power;
  }
  double power = 0.0;
  for (const auto& b : buffers_) power += b.gravity_power;
  books_.gravity_work += power * dt;
  max_moved_since_build_ = std::sqrt(moved2);
  damping_rate_max_ = dt * rate_max;
}

double Simulation::skin_used() const {
  double wall_max = 0.0;
  for (std::size_t w = 0; w < walls.size() && w < wall_position_at_build_.size(); ++w)
    wall_max = std::max(wall_max, norm(walls[w].center - wall_position_at_build_[w]));
  const double particle_max = max_moved_since_build_;
  return std::max(2.0 * particle_max, particle_max + wall_max);
}

bool Simulation::lists_need_rebuild() const { return skin_used() >= list_skin_; }

void Simulation::reset_forces() {
  const auto n = static_cast<std::int64_t>(particles.size());
  Particles& p = particles;
#pragma omp parallel for schedule(static) num_threads(team_)
  for (std::int64_t i = 0; i < n; ++i) {
    p.force[i] = p.mass[i] * gravity;
    p.torque[i] = {};
    damping_load_[i] = 0.0;
  }
}

void Simulation::update_inner_list() {
  if (inner_valid_ && 2.0 * (max_moved_since_build_ + inner_moved_at_filter_) < inner_gap_) return;
  inner_valid_ = false;
  scan_rows_valid_ = false;
  // The gap grows with the displacement already used up, so that a moving bed filters again only each
  // time its largest displacement since the skin list's build has tripled (8 D1: valid up to D = 3 D1);
  // once that reaches the skin, the skin list itself is scanned until its next build.
  // A skin the adaptive rule has shrunk to the motion is as tight as the inner list would be.
  const double gap = std::max(inner_skin_fraction * list_skin_, 8.0 * max_moved_since_build_);
  if (!inner_list || list_skin_ < skin || !(gap < list_skin_)) return;
  filter_pairs(lists_.pairs, particles, domain, gap, inner_);
  inner_gap_ = gap;
  ++inner_filters_;
  inner_moved_at_filter_ = max_moved_since_build_;
  inner_valid_ = true;
  scan_rows_valid_ = false;
}

void Simulation::rebuild_lists() {
  inner_valid_ = false;
  scan_rows_valid_ = false;
  const std::uint64_t steps = step_count_ - step_at_build_;
  if (!adaptive_skin || list_skin_ <= 0.0 || list_skin_ > skin) {
    list_skin_ = skin;
  } else if (steps > 0 && position_at_build_.size() == particles.size()) {
    // The rate of the last interval, as if it went on; a faster start rebuilds sooner and adapts again.
    const double rate = skin_used() / static_cast<double>(steps);  // m per step
    list_skin_ = std::clamp(rate * static_cast<double>(skin_rebuild_steps), 0.01 * skin, skin);
  }
  for (auto& x : particles.position) x = domain.wrap(x);
  lists_.build(particles, domain, walls, list_skin_);
  step_at_build_ = step_count_;
  balance_blocks();
  ++list_builds_;
  position_at_build_ = particles.position;
  // Nothing has moved since this build: the measure is then max |x - x_at_build| at every moment, which
  // load() recomputes from the positions, so a state read back rebuilds when the original would have.
  max_moved_since_build_ = 0.0;
  wall_position_at_build_.resize(walls.size());
  for (std::size_t w = 0; w < walls.size(); ++w) wall_position_at_build_[w] = walls[w].center;
}

template <bool Periodic, bool OneMaterial, bool Prefetch>
void Simulation::pair_forces(ThreadBuffers& buf, const ContactSegment& previous, bool integrate_rotation) {
  const Particles& p = particles;
  const PairList& list = scanned_list();
  const double dt = time_step;
  // Of contacts that open: the second half of their last damping and rolling work.
  double d_damping = 0.0, d_rolling = 0.0;
  // Raw, non-aliasing pointers: through the std::vectors the compiler must assume that every store may
  // have changed a vector's own data pointer.
  const Vec3* __restrict__ position = p.position.data();
  const Vec3* __restrict__ velocity = p.velocity.data();
  const Vec3* __restrict__ spin = p.angular_velocity.data();
  const double* __restrict__ radius = p.radius.data();
  const double* __restrict__ inv_mass = p.inv_mass.data();
  const double* __restrict__ inv_inertia = p.inv_inertia.data();
  const double* __restrict__ load_previous = damping_load_previous_.data();
  const double implicit_dt = implicit_damping_factor() * dt;
  Vec3* __restrict__ rotation = particles.rotation.data();
  double* __restrict__ rolling_of = particles.dissipated_rolling.data();
  const std::int32_t* __restrict__ material = p.material.data();
  const std::int32_t* __restrict__ offsets = list.offsets.data();
  const std::int32_t* __restrict__ neighbors = list.neighbors.data();
  const Domain box = domain;
  const int m0 = std::max(particle_material_, 0);
  const PairConstants& one_material = pairs.constants(m0, m0);
  PairBatch<Prefetch>& b = buf.batch.pairs<Prefetch>();
  // The block's contacts of the last step, sorted by (i, j) as the scan meets the pairs: merged with the
  // pairs found touching now. One that is not met again has opened.
  std::size_t next_previous = 0;
  auto close = [&](const PairContact& c) {
    Vec3 d = position[c.i] - position[c.j];
    if constexpr (Periodic) d = box.minimum_image(d);
    const Vec3 nn = (1.0 / norm(d)) * d;
    const Vec3 v_rel = velocity[c.i] - velocity[c.j] - cross(radius[c.i] * spin[c.i] + radius[c.j] * spin[c.j], nn);
    TangentialHistory h = c.history;
    const ClosedContact closed = close_contact(h, v_rel, spin[c.i] - spin[c.j], dt);
    d_damping += closed.damping;
    d_rolling += closed.rolling;
    // All on i, the block's own particle (j may lie above the block, beyond this step's spill range).
    rolling_of[c.i] += closed.rolling;
  };
  const bool spill = buf.touched > buf.last;  // some partner above the block (not with one thread)
  // The rest of a touching pair's input, gathered once the batch is full: the scan itself stays free of
  // a data-dependent branch (about a third of the listed pairs touch, in no predictable order). Two
  // parts: the partners' data, and the history merged from the last step's contacts.
  auto gather_partners = [&](int c) {
    const std::int32_t i = b.first[c], j = b.second[c];
    // The partner a few contacts on: its velocity and spin are often not in the level-2 cache (at 100 000
    // beads the step touches ~57 MB) and its index is known already.
    if (Prefetch && c + kPrefetchAhead < b.count) {
      __builtin_prefetch(&velocity[b.second[c + kPrefetchAhead]]);
      __builtin_prefetch(&spin[b.second[c + kPrefetchAhead]]);
      __builtin_prefetch(&inv_mass[b.second[c + kPrefetchAhead]]);
      __builtin_prefetch(&inv_inertia[b.second[c + kPrefetchAhead]]);
    }
    const Vec3 dv = velocity[i] - velocity[j];
    const Vec3 s = b.ri[c] * spin[i] + b.rj[c] * spin[j];
    const Vec3 dw = spin[i] - spin[j];
    b.vx[c] = dv.x, b.vy[c] = dv.y, b.vz[c] = dv.z;
    b.sx[c] = s.x, b.sy[c] = s.y, b.sz[c] = s.z;
    b.wx[c] = dw.x, b.wy[c] = dw.y, b.wz[c] = dw.z;
    b.inv_mass[c] = inv_mass[i] + inv_mass[j];
    b.inv_inertia[c] = inv_inertia[i] + inv_inertia[j];
    b.xd[c] = implicit_dt * std::max(load_previous[i] * inv_mass[i], load_previous[j] * inv_mass[j]);
    if constexpr (!OneMaterial) b.set_constants(c, pairs.constants(material[i], material[j]));
  };
  auto gather_history = [&](int c) {
    // The last step's contacts are read in order, but at ~60 ns per contact the hardware's stream
    // prefetch runs too few lines ahead of a read from memory.
    if (Prefetch && next_previous + kHistoryAhead < previous.size()) __builtin_prefetch(&previous[next_previous + kHistoryAhead]);
    const std::uint64_t key = pair_key(b.first[c], b.second[c]);
    while (next_previous < previous.size() && pair_key(previous[next_previous].i, previous[next_previous].j) < key)
      close(previous[next_previous++]);
    TangentialHistory h;
    if (next_previous < previous.size() && pair_key(previous[next_previous].i, previous[next_previous].j) == key)
      h = previous[next_previous++].history;
    b.hfx[c] = h.spring_force.x, b.hfy[c] = h.spring_force.y, b.hfz[c] = h.spring_force.z;
    b.hk[c] = h.stiffness;
    b.hdx[c] = h.damping_force.x, b.hdy[c] = h.damping_force.y, b.hdz[c] = h.damping_force.z;
    b.hrx[c] = h.rolling_torque.x, b.hry[c] = h.rolling_torque.y, b.hrz[c] = h.rolling_torque.z;
  };
  auto flush = [&] {
    // Where the partners come from memory (prefetching), in two loops: each loop's body is shorter, so
    // more contacts' loads are in flight at once (settled 100k bed 1.04x); in cache, in one (20k: 0.99x
    // in two).
    if constexpr (Prefetch) {
      for (int c = 0; c < b.count; ++c) gather_partners(c);
      for (int c = 0; c < b.count; ++c) gather_history(c);
    } else {
      for (int c = 0; c < b.count; ++c) {
        gather_history(c);
        gather_partners(c);
      }
    }
    evaluate_batch<OneMaterial, false>(b, one_material);
    // Rows come in ascending order: the batch's last row is its highest.
    spill && b.first[b.count - 1] >= buf.spill_from ? add_batch<true, Prefetch>(buf) : add_batch<false, Prefetch>(buf);
    b.count = 0;
  };
  int count = 0;
  std::size_t touching_pairs = 0;
  auto scan = [&](std::int32_t i, std::int32_t j) {
    Vec3 d = position[i] - position[j];
    if constexpr (Periodic) d = box.minimum_image(d);
    const double ri = radius[i], rj = radius[j];
    const double rsum = ri + rj;
    const bool touching = norm2(d) < rsum * rsum;
    // Written for every pair, kept (count advanced) only for a touching one.
    b.first[count] = i;
    b.second[count] = j;
    b.dx[count] = d.x, b.dy[count] = d.y, b.dz[count] = d.z;
    b.ri[count] = ri, b.rj[count] = rj;
    count += touching ? 1 : 0;
    if (count == PairBatch<Prefetch>::kCapacity) {
      b.count = count;
      flush();
      touching_pairs += static_cast<std::size_t>(count);
      count = 0;
    }
  };
  // Two walks over the same entries in the same order (the same batches, the same bytes). Where few
  // scanned pairs touch (a loose bed: 12 % at 100 000 beads), the scan is most of the work and the
  // walk over the entries with each one's row index wins (1.1-1.2x on 1 thread: no loop exit per row,
  // whose length varies unpredictably); where most touch (75 % at 20 000), the walk by rows is 3-4 %
  // faster (its particle i is loaded once per row). Chosen by the block's last step.
  const std::int32_t k_begin = offsets[buf.first], k_end = offsets[buf.last];
  const bool by_entries = scan_walk == ScanWalk::Automatic ? buf.scan_entries : scan_walk == ScanWalk::Entries;
  if (by_entries) {
    const std::int32_t* __restrict__ rows = scan_rows_.data();
    if (integrate_rotation)
      for (std::int64_t i = buf.first; i < buf.last; ++i) rotation[i] = rotated(rotation[i], dt, spin[i]);
    for (std::int32_t k = k_begin; k < k_end; ++k) scan(rows[k], neighbors[k]);
  } else {
    for (std::int32_t i = static_cast<std::int32_t>(buf.first); i < static_cast<std::int32_t>(buf.last); ++i) {
      if (integrate_rotation) rotation[i] = rotated(rotation[i], dt, spin[i]);
      for (std::int32_t k = offsets[i]; k < offsets[i + 1]; ++k) scan(i, neighbors[k]);
    }
  }
  touching_pairs += static_cast<std::size_t>(count);
  buf.scan_entries = 2 * touching_pairs < static_cast<std::size_t>(k_end - k_begin);
  b.count = count;
  if (count > 0) flush();
  while (next_previous < previous.size()) close(previous[next_previous++]);
  buf.d_damping += d_damping;
  buf.d_rolling += d_rolling;
}

template <bool OneMaterial, bool Wall, class Batch>
void Simulation::evaluate_batch(Batch& b, const PairConstants& one_material) const {
  const double dt = time_step;
  const int count = b.count;
  // The one material's constants as scalars: a struct copied inside the loop stops the vectoriser.
  const double kn = one_material.normal_stiffness_coefficient,
               kt = one_material.tangential_stiffness_coefficient;
  const double cn = one_material.normal_damping_per_sqrt_mk, ct = one_material.tangential_damping_per_sqrt_mk;
  const double mu_s = one_material.params.sliding_friction, mu_r = one_material.params.rolling_friction;
  const double hz = one_material.hertzian;
  for (int c = 0; c < count; ++c) {
    PairConstants pc;
    pc.normal_stiffness_coefficient = OneMaterial ? kn : b.kn[c];
    pc.tangential_stiffness_coefficient = OneMaterial ? kt : b.kt[c];
    pc.hertzian = OneMaterial ? hz : b.hz[c];
    pc.normal_damping_per_sqrt_mk = OneMaterial ? cn : b.cn[c];
    pc.tangential_damping_per_sqrt_mk = OneMaterial ? ct : b.ct[c];
    pc.params.sliding_friction = OneMaterial ? mu_s : b.mu_s[c];
    pc.params.rolling_friction = OneMaterial ? mu_r : b.mu_r[c];
    const Vec3 d{b.dx[c], b.dy[c], b.dz[c]};
    const double rsum = Wall ? b.ri[c] : b.ri[c] + b.rj[c];  // d: from the wall's nearest point
    const double dist = std::sqrt(norm2(d));
    ContactGeometry g;
    g.normal = (1.0 / dist) * d;
    g.overlap = rsum - dist;
    g.v_rel = Vec3{b.vx[c], b.vy[c], b.vz[c]} - cross(Vec3{b.sx[c], b.sy[c], b.sz[c]}, g.normal);
    g.w_rel = {b.wx[c], b.wy[c], b.wz[c]};
    g.r_eff = Wall ? b.ri[c] : b.ri[c] * b.rj[c] / rsum;
    // m* = 1 / A, I* = 1 / B and the implicit damping's scale 1 / D from one division (the divider
    // bounds this loop): q = 1 / (A B D). Explicit, D = 1 and the scale is exactly 1.
    const double d_implicit = 1.0 + b.xd[c];
    const double q = 1.0 / (b.inv_mass[c] * b.inv_inertia[c] * d_implicit);
    g.m_eff = b.inv_inertia[c] * d_implicit * q;
    g.inertia_eff = b.inv_mass[c] * d_implicit * q;
    g.damping_scale = b.xd[c] == 0.0 ? 1.0 : b.inv_mass[c] * b.inv_inertia[c] * q;
    TangentialHistory h;
    h.spring_force = {b.hfx[c], b.hfy[c], b.hfz[c]};
    h.stiffness = b.hk[c];
    h.damping_force = {b.hdx[c], b.hdy[c], b.hdz[c]};
    h.rolling_torque = {b.hrx[c], b.hry[c], b.hrz[c]};
    const ContactForces out = contact_force(pc, g, h, dt);
    b.hfx[c] = h.spring_force.x, b.hfy[c] = h.spring_force.y, b.hfz[c] = h.spring_force.z;
    b.hk[c] = h.stiffness;
    b.hdx[c] = h.damping_force.x, b.hdy[c] = h.damping_force.y, b.hdz[c] = h.damping_force.z;
    b.hrx[c] = h.rolling_torque.x, b.hry[c] = h.rolling_torque.y, b.hrz[c] = h.rolling_torque.z;
    b.fx[c] = out.force.x, b.fy[c] = out.force.y, b.fz[c] = out.force.z;
    if constexpr (Wall) {
      b.nx[c] = out.n_cross_ft.x, b.ny[c] = out.n_cross_ft.y, b.nz[c] = out.n_cross_ft.z;
      b.tx[c] = out.rolling_torque.x, b.ty[c] = out.rolling_torque.y, b.tz[c] = out.rolling_torque.z;
    } else {
      // The torques on i and (with the opposite sign) on j, here where the loop is vectorised rather
      // than in add_batch's scalar loop.
      const Vec3 on_i = out.rolling_torque - b.ri[c] * out.n_cross_ft;
      const Vec3 on_j = out.rolling_torque + b.rj[c] * out.n_cross_ft;
      b.tx[c] = on_i.x, b.ty[c] = on_i.y, b.tz[c] = on_i.z;
      b.nx[c] = on_j.x, b.ny[c] = on_j.y, b.nz[c] = on_j.z;
    }
    b.e_sliding[c] = out.dissipated_sliding;
    b.e_rolling[c] = out.dissipated_rolling;
    b.e_damping[c] = out.dissipated_damping;
    b.e_load[c] = out.damping_load;
  }
}

template <bool Spill, bool Prefetch>
void Simulation::add_batch(ThreadBuffers& buf) {
  const PairBatch<Prefetch>& b = buf.batch.pairs<Prefetch>();
  // The block's own particles directly, a partner above the block in the buffer (compute_forces).
  Particles& p = particles;
  Vec3* __restrict__ force = p.force.data();
  Vec3* __restrict__ torque = p.torque.data();
  double* __restrict__ sliding = p.dissipated_sliding.data();
  double* __restrict__ rolling = p.dissipated_rolling.data();
  Vec3* __restrict__ spill_force = buf.force.data();
  Vec3* __restrict__ spill_torque = buf.torque.data();
  double* __restrict__ spill_sliding = buf.sliding.data();
  double* __restrict__ spill_rolling = buf.rolling.data();
  double* __restrict__ load = damping_load_.data();
  double* __restrict__ spill_load = buf.damping_load.data();
  const auto last = static_cast<std::int32_t>(buf.last);
  ContactSegment& next = buf.contacts_now;
  // Scalar sums kept in registers, written once: the buffers' scalars share cache lines with pointers.
  double d_sliding = 0.0, d_rolling = 0.0, d_damping = 0.0;
  for (int c = 0; c < b.count; ++c) {
    const std::int32_t i = b.first[c], j = b.second[c];
    if (Prefetch && c + kPrefetchAhead < b.count) {  // as in the gather (pair_forces)
      const std::int32_t ahead = b.second[c + kPrefetchAhead];
      __builtin_prefetch(Spill && ahead >= last ? &spill_force[ahead - last] : &force[ahead], 1);
      __builtin_prefetch(Spill && ahead >= last ? &spill_torque[ahead - last] : &torque[ahead], 1);
      __builtin_prefetch(Spill && ahead >= last ? &spill_sliding[ahead - last] : &sliding[ahead], 1);
      __builtin_prefetch(Spill && ahead >= last ? &spill_rolling[ahead - last] : &rolling[ahead], 1);
    }
    // This step's list is written in order to memory far beyond the cache: its lines requested ahead
    // for writing (1.02-1.04x at 100k), not left to the read a plain store makes first.
    if (Prefetch && next.size() + kHistoryWriteAhead < next.capacity())
      __builtin_prefetch(next.data() + next.size() + kHistoryWriteAhead, 1);
    next.push_back({i, j,
                    {{b.hfx[c], b.hfy[c], b.hfz[c]},
                     b.hk[c],
                     {b.hdx[c], b.hdy[c], b.hdz[c]},
                     {b.hrx[c], b.hry[c], b.hrz[c]}}});
    const Vec3 f{b.fx[c], b.fy[c], b.fz[c]};
    const Vec3 torque_i{b.tx[c], b.ty[c], b.tz[c]}, torque_j{b.nx[c], b.ny[c], b.nz[c]};  // evaluate_batch
    const bool own = !Spill || j < last;  // a select, not a branch
    force[i] += f;
    const std::int32_t js = own ? j : j - last;  // the spill buffers start at the block's end
    (own ? force : spill_force)[js] -= f;
    torque[i] += torque_i;
    (own ? torque : spill_torque)[js] -= torque_j;
    sliding[i] += 0.5 * b.e_sliding[c];
    (own ? sliding : spill_sliding)[js] += 0.5 * b.e_sliding[c];
    rolling[i] += 0.5 * b.e_rolling[c];
    (own ? rolling : spill_rolling)[js] += 0.5 * b.e_rolling[c];
    load[i] += b.e_load[c];
    (own ? load : spill_load)[js] += b.e_load[c];
    d_sliding += b.e_sliding[c];
    d_rolling += b.e_rolling[c];
    d_damping += b.e_damping[c];
  }
  buf.d_sliding += d_sliding;
  buf.d_rolling += d_rolling;
  buf.d_damping += d_damping;
  buf.contacts += static_cast<std::size_t>(b.count);
}

template <bool OneMaterial, bool Prefetch>
void Simulation::wall_forces(ThreadBuffers& buf) {
  const Particles& p = particles;
  const double dt = time_step;
  const double implicit_dt = implicit_damping_factor() * dt;
  ContactBatch& b = *buf.batch;
  const int m0 = std::max(particle_material_, 0);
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
    // The batch's results on the particles and, at the contact points, on the wall. `second` holds the
    // wall list's entry, `rj` the distance from the wall to the centre.
    auto flush = [&] {
      evaluate_batch<OneMaterial, true>(b, pairs.constants(m0, wall.material));
      for (int c = 0; c < b.count; ++c) {
        const std::int32_t i = b.first[c];
        TangentialHistory& h = list.history[b.second[c]];
        h.spring_force = {b.hfx[c], b.hfy[c], b.hfz[c]};
        h.stiffness = b.hk[c];
        h.damping_force = {b.hdx[c], b.hdy[c], b.hdz[c]};
        h.rolling_torque = {b.hrx[c], b.hry[c], b.hrz[c]};
        const Vec3 f{b.fx[c], b.fy[c], b.fz[c]};
        const Vec3 roll{b.tx[c], b.ty[c], b.tz[c]};
        const double ri = b.ri[c];
        particles.force[i] += f;  // i is the block's own (compute_forces)
        particles.torque[i] += roll - ri * Vec3{b.nx[c], b.ny[c], b.nz[c]};
        particles.dissipated_sliding[i] += b.e_sliding[c];
        particles.dissipated_rolling[i] += b.e_rolling[c];
        damping_load_[i] += b.e_load[c];
        buf.d_sliding += b.e_sliding[c];
        buf.d_rolling += b.e_rolling[c];
        buf.d_damping += b.e_damping[c];
        // Reaction on the wall at the contact point x_i - R_i n (rj holds |d|).
        const Vec3 point = p.position[i] - (ri / b.rj[c]) * Vec3{b.dx[c], b.dy[c], b.dz[c]};
        wf -= f;
        wt -= cross(point - wall.center, f) + roll;
      }
      buf.contacts += static_cast<std::size_t>(b.count);
      b.count = 0;
    };
    b.count = 0;
    for (std::int64_t k = k0; k < k1; ++k) {
      const std::int32_t i = list.particles[k];
      // A wall's particles lie far apart in memory (one in a few dozen is at the floor), long since
      // evicted by the pair loop: every one of them a handful of misses, which the list lets us issue
      // ahead (settled 100k bed: the walls from 7.9 % to 4.4 % of the step; at 20k, where the rest of the
      // prefetch is off, 0.97x).
      if (Prefetch && k + kWallAhead < k1) {
        const std::int32_t a = list.particles[k + kWallAhead];
        __builtin_prefetch(&p.position[a]);
        __builtin_prefetch(&p.radius[a]);
        __builtin_prefetch(&p.velocity[a]);
        __builtin_prefetch(&p.angular_velocity[a]);
        __builtin_prefetch(&p.inv_mass[a]);
        __builtin_prefetch(&p.inv_inertia[a]);
        __builtin_prefetch(&particles.force[a], 1);
        __builtin_prefetch(&particles.torque[a], 1);
        __builtin_prefetch(&particles.dissipated_sliding[a], 1);
        __builtin_prefetch(&particles.dissipated_rolling[a], 1);
      }
      TangentialHistory& h = list.history[k];
      const double ri = p.radius[i];
      Vec3 normal;
      double overlap = 0.0;
      const bool near = wall_contact(wall, p.position[i], ri, 0.0, normal, overlap);
      if (!near || overlap <= 0.0) {
        if (h.stiffness != 0.0) {  // opened this step
          if (!near)
            wall_contact(wall, p.position[i], ri, std::numeric_limits<double>::max(), normal, overlap);
          const ClosedContact closed = close_contact(
              h, p.velocity[i] - wall.velocity - cross(ri * p.angular_velocity[i], normal), p.angular_velocity[i], dt);
          buf.d_damping += closed.damping;
          buf.d_rolling += closed.rolling;
          particles.dissipated_rolling[i] += closed.rolling;
        }
        continue;
      }
      // The wall's nearest point to the centre; a centre inside the wall's solid (overlap >= R, pushed
      // out through the nearest face) has none, and its normal from wall_contact is taken as it is.
      const double dist = std::max(ri - overlap, 0.0);
      if (dist == 0.0) {
        wall_contact_inside(buf, wall, w, k, normal, overlap, wf, wt);
        continue;
      }
      const int c = b.count++;
      b.first[c] = i;
      b.second[c] = static_cast<std::int32_t>(k);
      b.dx[c] = dist * normal.x, b.dy[c] = dist * normal.y, b.dz[c] = dist * normal.z;
      b.ri[c] = ri;
      b.rj[c] = dist;
      const Vec3 v = p.velocity[i] - wall.velocity;
      const Vec3 s = ri * p.angular_velocity[i];
      b.vx[c] = v.x, b.vy[c] = v.y, b.vz[c] = v.z;
      b.sx[c] = s.x, b.sy[c] = s.y, b.sz[c] = s.z;
      b.wx[c] = p.angular_velocity[i].x, b.wy[c] = p.angular_velocity[i].y, b.wz[c] = p.angular_velocity[i].z;
      b.inv_mass[c] = p.inv_mass[i];
      b.inv_inertia[c] = p.inv_inertia[i];
      b.xd[c] = implicit_dt * damping_load_previous_[i] * p.inv_mass[i];
      b.hfx[c] = h.spring_force.x, b.hfy[c] = h.spring_force.y, b.hfz[c] = h.spring_force.z;
      b.hk[c] = h.stiffness;
      b.hdx[c] = h.damping_force.x, b.hdy[c] = h.damping_force.y, b.hdz[c] = h.damping_force.z;
      b.hrx[c] = h.rolling_torque.x, b.hry[c] = h.rolling_torque.y, b.hrz[c] = h.rolling_torque.z;
      if constexpr (!OneMaterial) b.set_constants(c, pairs.constants(p.material[i], wall.material));
      if (b.count == ContactBatch::kCapacity) flush();
    }
    if (b.count > 0) flush();
    buf.wall_force[w] += wf;
    buf.wall_torque[w] += wt;
  }
}

void Simulation::wall_contact_inside(ThreadBuffers& buf, const Wall& wall, std::size_t w, std::int64_t k,
                                     const Vec3& normal, double overlap, Vec3& wall_force, Vec3& wall_torque) {
  const Particles& p = particles;
  const std::int32_t i = lists_.walls[w].particles[k];
  const double ri = p.radius[i];
  ContactGeometry g;
  g.normal = normal;
  g.overlap = overlap;
  g.v_rel = p.velocity[i] - wall.velocity - cross(ri * p.angular_velocity[i], g.normal);
  g.w_rel = p.angular_velocity[i];
  g.r_eff = ri;
  g.m_eff = 1.0 / p.inv_mass[i];
  g.inertia_eff = 1.0 / p.inv_inertia[i];
  g.damping_scale = 1.0 / (1.0 + implicit_damping_factor() * time_step * damping_load_previous_[i] * p.inv_mass[i]);
  const ContactForces c =
      contact_force(pairs.constants(p.material[i], wall.material), g, lists_.walls[w].history[k], time_step);
  particles.force[i] += c.force;
  particles.torque[i] += c.rolling_torque - ri * c.n_cross_ft;
  particles.dissipated_sliding[i] += c.dissipated_sliding;
  particles.dissipated_rolling[i] += c.dissipated_rolling;
  damping_load_[i] += c.damping_load;
  buf.d_sliding += c.dissipated_sliding;
  buf.d_rolling += c.dissipated_rolling;
  buf.d_damping += c.dissipated_damping;
  ++buf.contacts;
  const Vec3 point = p.position[i] - ri * g.normal;
  wall_force -= c.force;
  wall_torque -= cross(point - wall.center, c.force) + c.rolling_torque;
}

void Simulation::compute_forces(bool integrate_rotation, bool defer_merge) {
  const auto n = static_cast<std::int64_t>(particles.size());
  const bool periodic = domain.any_periodic();
  if (merge_pending_) {  // not left by any caller (advance() kicks first); the buffers must be zero below
#pragma omp parallel num_threads(team_)
    {
      const auto [lo, hi] = thread_range(n);
      merge_spill(lo, hi);
    }
    merge_pending_ = false;
  }
  // One segment of contacts per force block (below); split again when the blocks moved (particles
  // added, a checkpoint or a renumbering read).
  if (block_start_.size() != static_cast<std::size_t>(team_) + 1 || block_start_.back() != n) balance_blocks();
  PairContacts& contacts = lists_.contacts;
  if (contacts.starts != block_start_) contacts.assign(contacts.gathered(), block_start_);
  // Prefetching the partners' data pays where the step's working set is far beyond the last-level cache
  // and costs where it is not (measured with the batch size that goes with each: 100 000 settled beads,
  // ~57 MB, 1.18x over the build before this session's prefetches; 20 000, ~12 MB, 0.93x).
  const double step_bytes = 240.0 * static_cast<double>(n) + 2.0 * sizeof(PairContact) * static_cast<double>(contacts_);
  prefetch_now_ = prefetch_partners == Prefetch::Automatic ? step_bytes > kPrefetchFromBytes
                                                           : prefetch_partners == Prefetch::On;
  if (!scan_rows_valid_) {
    const PairList& list = scanned_list();
    scan_rows_.resize(list.neighbors.size());
#pragma omp parallel for schedule(static) num_threads(team_)
    for (std::int64_t i = 0; i < n; ++i)
      std::fill(scan_rows_.begin() + list.offsets[i], scan_rows_.begin() + list.offsets[i + 1],
                static_cast<std::int32_t>(i));
    scan_rows_valid_ = true;
    ++scanned_version_;
  }
#pragma omp parallel num_threads(team_)
  {
    // Each thread owns a contiguous block of particles, [first, last): it evaluates their pair rows
    // (partners j > i, mostly just above the block once the particles are sorted spatially) and their
    // wall contacts, and adds the results straight onto its own particles' force, torque and dissipation
    // (kick_and_drift left the forces at m g); what falls on a partner above the block goes to the
    // block's buffer in [last, touched), the only range of it cleared and read. No pass over all the
    // particles' buffers: at 100 000 beads the step is bound by the bytes streamed per particle.
    // Blocks are per buffer (team_ of them); a thread takes every threads_here()-th, so that a region
    // given fewer threads than the team (nested, OMP_DYNAMIC) still evaluates every particle.
    for (int block = thread_id(); block < team_; block += threads_here()) {
      ThreadBuffers& buf = buffers_[block];
      buf.first = block_start_[block];
      buf.last = block_start_[block + 1];
      // A pass over the block's rows, only when the scanned list or the block changed (1-2 % of a
      // step otherwise).
      if (buf.bounds_version != scanned_version_ || buf.bounds_first != buf.first || buf.bounds_last != buf.last) {
        buf.touched = buf.last;
        const std::int32_t* offsets = scanned_list().offsets.data();
        const std::int32_t* neighbors = scanned_list().neighbors.data();
        buf.spill_from = buf.last;
        for (std::int64_t i = buf.first; i < buf.last; ++i)
          if (offsets[i + 1] > offsets[i]) {
            const std::int64_t end = neighbors[offsets[i + 1] - 1] + 1;
            if (end > buf.last && buf.spill_from == buf.last) buf.spill_from = i;
            buf.touched = std::max(buf.touched, end);
          }
        buf.bounds_version = scanned_version_;
        buf.bounds_first = buf.first;
        buf.bounds_last = buf.last;
      }
      // Spill range [last, touched), stored from index 0; it grows only after a list build extends it.
      // All zero here: the merge that reads an entry zeroes it (merge_spill), and nothing else writes it.
      const auto spill = static_cast<std::size_t>(buf.touched - buf.last);
      if (buf.force.size() < spill) {
        buf.force.resize(spill);
        buf.torque.resize(spill);
        buf.sliding.resize(spill);
        buf.rolling.resize(spill);
        buf.damping_load.resize(spill);
      }
      std::fill(buf.wall_force.begin(), buf.wall_force.end(), Vec3{});
      std::fill(buf.wall_torque.begin(), buf.wall_torque.end(), Vec3{});
      buf.d_sliding = buf.d_rolling = buf.d_damping = 0.0;
      buf.contacts = 0;
      // The block's contacts of the last step are read while this step's are written beside them.
      ContactSegment& segment = lists_.contacts.segments[block];
      buf.contacts_now.clear();
      const bool one_material = particle_material_ >= 0;
      auto evaluate = [&]<bool Prefetch>() {
        if (periodic)
          one_material ? pair_forces<true, true, Prefetch>(buf, segment, integrate_rotation)
                       : pair_forces<true, false, Prefetch>(buf, segment, integrate_rotation);
        else
          one_material ? pair_forces<false, true, Prefetch>(buf, segment, integrate_rotation)
                       : pair_forces<false, false, Prefetch>(buf, segment, integrate_rotation);
      };
      prefetch_now_ ? evaluate.template operator()<true>() : evaluate.template operator()<false>();
      segment.swap(buf.contacts_now);
      if (prefetch_now_)
        one_material ? wall_forces<true, true>(buf) : wall_forces<false, true>(buf);
      else
        one_material ? wall_forces<true, false>(buf) : wall_forces<false, false>(buf);
    }
    // Each block adds what the blocks below it left for its particles; deferred, the next kick does it
    // (kick_and_drift, complete_step): the same sums without this barrier and without a pass in which
    // the bottom block's thread waits (at 20 000 beads on 2 threads, the merge took 7 us a step).
    if (!defer_merge) {
#pragma omp barrier
      for (int block = thread_id(); block < team_; block += threads_here())
        merge_spill(block_start_[block], block_start_[block + 1]);
    }
  }
  merge_pending_ = defer_merge && team_ > 1;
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
  require_complete("energy_state");
  EnergyState e;
  const Particles& p = particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    e.kinetic_translational += 0.5 * p.mass[i] * norm2(p.velocity[i]);
    e.kinetic_rotational += 0.5 / p.inv_inertia[i] * norm2(p.angular_velocity[i]);
  }
  for (const auto& segment : lists_.contacts.segments)
    for (const PairContact& c : segment) {
      const double dist = norm(domain.minimum_image(p.position[c.i] - p.position[c.j]));
      const double overlap = p.radius[c.i] + p.radius[c.j] - dist;
      if (overlap <= 0.0) continue;
      const PairParams& pp = pairs(p.material[c.i], p.material[c.j]);
      add_contact_energy(e, pp, p.radius[c.i] * p.radius[c.j] / (p.radius[c.i] + p.radius[c.j]), overlap,
                         c.history);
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

void Simulation::save(BinaryWriter& out) const {
  require_complete("save");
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
  out.put(block_start_);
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
  out.put<std::uint8_t>(damping_integration == DampingIntegration::Implicit ? 1 : 0);
  out.put(damping_load_);
  out.put(damping_load_previous_);  // read by an evaluation before the next kick (initialise() again)
  out.put(damping_rate_max_);
  out.put(list_skin_);
  out.put<std::uint64_t>(step_at_build_);
  out.put(kSimulationTag);
}

void Simulation::load(BinaryReader& in) {
  kick_pending_ = merge_pending_ = false;  // what was held before is replaced whole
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
  pairs.load(in, layout);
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
  lists_.load(in, std::min(layout, 3));
  in.get(position_at_build_);
  // The displacement since the last build, as the last drift measured it (a skin_used() after the read
  // must equal the original's: the list is rebuilt, and the skin adapted, at the same step).
  double moved2 = 0.0;
  if (position_at_build_.size() == n)
    for (std::size_t i = 0; i < n; ++i)
      moved2 = std::max(moved2, norm2(p.position[i] - position_at_build_[i]));
  max_moved_since_build_ = std::sqrt(moved2);
  block_start_.clear();  // v1: balanced at the first force evaluation
  if (!v1) in.get(block_start_);
  inner_valid_ = false;
  scan_rows_valid_ = false;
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
  damping_load_.assign(initialised_ ? n : 0, 0.0);
  damping_load_previous_ = damping_load_;
  damping_rate_max_ = 0.0;
  if (layout >= 3) {
    const auto implicit = in.get<std::uint8_t>();
    if (implicit > 1) in.fail("bad damping integration");
    damping_integration = implicit ? DampingIntegration::Implicit : DampingIntegration::Explicit;
    in.get(damping_load_);
    if (layout >= 4)
      in.get(damping_load_previous_);
    else
      damping_load_previous_ = damping_load_;
    in.get(damping_rate_max_);
    if (damping_load_.size() != damping_load_previous_.size() ||
        damping_load_.size() != (initialised_ ? n : damping_load_.size()))
      in.fail("damping loads do not match the particles");
  }
  list_skin_ = skin;
  step_at_build_ = step_count_;
  if (layout >= 5) {
    in.get(list_skin_);
    step_at_build_ = in.get<std::uint64_t>();
    if (!(list_skin_ > 0.0 && list_skin_ <= skin) || step_at_build_ > step_count_)
      in.fail("bad neighbour-list skin");
  }
  find_particle_material();
  if (in.get<std::uint64_t>() != tag) in.fail("state does not end where it should");
  if (lists_.pairs.offsets.size() != (initialised_ ? n + 1 : lists_.pairs.offsets.size()) ||
      lists_.walls.size() != (initialised_ ? walls.size() : lists_.walls.size()))
    in.fail("neighbour lists do not match the particles and walls");
  // Everything the step indexes by particle, wall or material must fit, or a checkpoint of another build
  // (or a bug) would read out of bounds instead of being refused.
  // The force loop relies on more than bounds: rows strictly ascending above their particle (the spill
  // range and the block ownership follow from it), contacts sorted by (i, j) (the merge), blocks covering
  // the particles from 0.
  bool fits = true;
  const PairContact* before = nullptr;
  for (const auto& segment : lists_.contacts.segments)
    for (const PairContact& c : segment) {
      fits = fits && c.i >= 0 && c.i < c.j && static_cast<std::size_t>(c.j) < n &&
             (!before || before->i < c.i || (before->i == c.i && before->j < c.j));
      before = &c;
    }
  const std::vector<std::int32_t>& offsets = lists_.pairs.offsets;
  for (std::size_t i = 0; fits && i + 1 < offsets.size(); ++i) {
    fits = offsets[i] <= offsets[i + 1] && offsets[i + 1] <= static_cast<std::int32_t>(lists_.pairs.neighbors.size());
    for (std::int32_t k = offsets[i]; fits && k < offsets[i + 1]; ++k)
      fits = lists_.pairs.neighbors[k] > (k == offsets[i] ? static_cast<std::int32_t>(i) : lists_.pairs.neighbors[k - 1]);
  }
  fits = fits && (block_start_.empty() ||
                  (block_start_.size() == static_cast<std::size_t>(team_) + 1 && block_start_.front() == 0));
  for (const WallList& wl : lists_.walls) fits = fits && wl.history.size() == wl.particles.size();
  if (initialised_)
    fits = fits && position_at_build_.size() == n && wall_position_at_build_.size() == walls.size() &&
           wall_force_previous_.size() == walls.size() &&
           (lists_.pairs.offsets.empty() ||
            static_cast<std::size_t>(lists_.pairs.offsets.back()) == lists_.pairs.neighbors.size());
  for (std::int32_t j : lists_.pairs.neighbors) fits = fits && j >= 0 && static_cast<std::size_t>(j) < n;
  for (std::size_t b = 0; b < block_start_.size(); ++b)
    fits = fits && block_start_[b] >= (b == 0 ? 0 : block_start_[b - 1]) && static_cast<std::size_t>(block_start_[b]) <= n;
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

namespace {
// Simulation::SpatialOrder::Fine: new index -> old index. Cells of mean diameter + skin, the axes ordered
// by the particles' extent (longest slowest; ties in axis order), cells in that lexicographic order,
// particles within a cell in their present order.
std::vector<std::int32_t> fine_order(const Particles& p, const Domain& domain, double skin) {
  const std::size_t n = p.size();
  std::vector<std::int32_t> old_of_new(n);
  for (std::size_t k = 0; k < n; ++k) old_of_new[k] = static_cast<std::int32_t>(k);
  if (n == 0) return old_of_new;
  double diameters = 0.0;
  for (double r : p.radius) diameters += 2.0 * r;
  const double cell = diameters / static_cast<double>(n) + skin;
  Vec3 lo = p.position[0], hi = p.position[0];
  for (const Vec3& x : p.position)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], x[k]), hi[k] = std::max(hi[k], x[k]);
  for (int k = 0; k < 3; ++k)
    if (domain.periodic[k]) lo[k] = domain.lo[k], hi[k] = domain.hi[k];
  int axes[3] = {0, 1, 2};  // slowest first
  std::stable_sort(axes, axes + 3, [&](int a, int b) { return hi[a] - lo[a] > hi[b] - lo[b]; });
  std::uint64_t cells[3];
  for (int k = 0; k < 3; ++k) {
    const double span = (hi[k] - lo[k]) / cell;
    cells[k] = span > 0.0 ? static_cast<std::uint64_t>(std::min(span, 1e6)) + 1 : 1;  // key below 2^60
  }
  std::vector<std::uint64_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t c = 0;
    for (int a : axes) {
      // Clamped, and a non-finite position (a blown-up run) to cell 0: the cast would be undefined.
      const double x = std::floor((p.position[i][a] - lo[a]) / cell);
      c = c * cells[a] + (x > 0.0 ? static_cast<std::uint64_t>(std::min(x, static_cast<double>(cells[a] - 1))) : 0);
    }
    key[i] = c;
  }
  std::stable_sort(old_of_new.begin(), old_of_new.end(), [&](std::int32_t a, std::int32_t b) { return key[a] < key[b]; });
  return old_of_new;
}
}  // namespace

std::vector<std::int32_t> Simulation::sort_spatially(SpatialOrder order) {
  complete_step();
  // Lists of every particle are what renumber needs: a simulation with particles added since its last
  // initialise() is initialised again first. The order comes from the positions alone (no extra build,
  // which would change the lists' reference positions and cost a third list's memory at its peak).
  if (!initialised_ || lists_.pairs.offsets.size() != particles.size() + 1 || buffers_.empty() ||
      position_at_build_.size() != particles.size())
    initialise();
  const std::vector<std::int32_t> old_of_new =
      order == SpatialOrder::Fine ? fine_order(particles, domain, skin) : lists_.bin_cells(particles, domain, skin);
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
  if (damping_load_.size() == old_of_new.size()) {
    permute(damping_load_, old_of_new);
    permute(damping_load_previous_, old_of_new);
  }
  lists_.renumber(new_of_old);
  inner_valid_ = false;
  scan_rows_valid_ = false;
  balance_blocks();
  return new_of_old;
}

void Simulation::balance_blocks() {
  const auto n = static_cast<std::int64_t>(particles.size());
  block_start_.assign(static_cast<std::size_t>(team_) + 1, 0);
  block_start_[team_] = static_cast<std::int32_t>(n);
  if (team_ == 1 || n == 0) return;
  // Work of particle i's block entry: its listed pairs, kContactCost per contact it had at the last
  // evaluation (a touching pair costs the gather, the contact law and the sums besides its scan: about
  // eight scans, perf), and one for the particle. A settled bed has most contacts near its floor (the
  // 100 000-bead bed: 95 % in the lower half), so blocks of equal particle counts leave a thread waiting.
  constexpr double kContactCost = 8.0;
  const std::vector<std::int32_t>& offsets = lists_.pairs.offsets;
  const double total = static_cast<double>(n) + static_cast<double>(offsets.back()) +
                       kContactCost * static_cast<double>(lists_.contacts.size());
  std::size_t segment = 0, next = 0;
  double done = 0.0;
  int block = 1;
  for (std::int64_t i = 0; i < n && block < team_; ++i) {
    double cost = 1.0 + (offsets[i + 1] - offsets[i]);
    const auto& segments = lists_.contacts.segments;
    while (segment < segments.size()) {
      if (next == segments[segment].size()) {
        ++segment, next = 0;
        continue;
      }
      if (segments[segment][next].i != i) break;
      cost += kContactCost;
      ++next;
    }
    done += cost;
    while (block < team_ && done >= total * block / team_) block_start_[block++] = static_cast<std::int32_t>(i + 1);
  }
  for (; block < team_; ++block) block_start_[block] = static_cast<std::int32_t>(n);
}

void Simulation::find_particle_material() {
  particle_material_ = particles.size() > 0 ? particles.material[0] : 0;
  for (const std::int32_t m : particles.material)
    if (m != particle_material_) particle_material_ = -1;
}

void Simulation::set_threads(int threads) {
  if (threads < 1 || threads > 4096) throw std::invalid_argument("threads must lie in [1, 4096]");
  complete_step();
  team_ = threads;
  if (!initialised_) return;
  allocate_buffers();
  block_start_.clear();  // balanced again, and the contacts split again, by the next force evaluation
}

void Simulation::allocate_buffers() {
  buffers_.resize(static_cast<std::size_t>(team_));
  for (auto& b : buffers_) {
    // The spill buffers grow to what the lists need (compute_forces): none with one thread.
    b.force.clear();
    b.torque.clear();
    b.sliding.clear();
    b.rolling.clear();
    b.damping_load.clear();
    b.wall_force.assign(walls.size(), {});
    b.wall_torque.assign(walls.size(), {});
    b.first = b.last = b.touched = 0;  // nothing spilled for a merge to read
  }
}

}  // namespace sigran
