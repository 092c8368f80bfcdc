// The force engine's lists, blocked contact loops and buffers (see force_engine.hpp).
#include "sigran/engine/force_engine.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "sigran/contact/contact_law.hpp"
#include "sigran/engine/spatial_order.hpp"
#include "sigran/engine/threads.hpp"

namespace sigran {

namespace {
constexpr int kPrefetchAhead = 16;  // contacts ahead in a batch whose partner's data is requested
// Contacts ahead in the last step's list (settled 100k bed: 1.01-1.06x over none; 16, 32, 128 no better).
constexpr std::size_t kHistoryAhead = 64;
constexpr std::size_t kHistoryWriteAhead = 32;  // contacts ahead in this step's (64: no better)
constexpr std::int64_t kWallAhead = 8;          // entries ahead in a wall list
constexpr double kPrefetchFromBytes =
    32e6;  // ForceEngineOptions::Prefetch::Automatic: from this estimated step working set
// (i, j) as one number in the same order (i, then j; both >= 0): one comparison in the contact merge.
inline std::uint64_t pair_key(std::int32_t i, std::int32_t j) {
  return static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32 | static_cast<std::uint32_t>(j);
}
// The rotation after a step, rot + dt w, as kick_and_drift wrote it before it moved into the force loop
// (pair_forces): where there are fused multiply-adds, GCC contracted it into them, so the same bytes.
inline Vec3 rotated(const Vec3& rotation, double dt, const Vec3& spin) {
#ifdef __FMA__
  return {std::fma(dt, spin.x, rotation.x), std::fma(dt, spin.y, rotation.y),
          std::fma(dt, spin.z, rotation.z)};
#else
  return rotation + dt * spin;
#endif
}
// Wall: contacts of particle i (first) with a wall, d from the wall's nearest point to the centre.
template <bool OneMaterial, bool Wall, class Batch>
void evaluate_batch(Batch& b, const PairConstants& one_material, double dt) {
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
}  // namespace

void ForceEngine::merge_spill(Particles& particles, std::int64_t lo, std::int64_t hi) {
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

double ForceEngine::skin_used(const std::vector<Wall>& walls) const {
  double wall_max = 0.0;
  for (std::size_t w = 0; w < walls.size() && w < wall_position_at_build_.size(); ++w)
    wall_max = std::max(wall_max, norm(walls[w].center - wall_position_at_build_[w]));
  const double particle_max = max_moved_since_build_;
  return std::max(2.0 * particle_max, particle_max + wall_max);
}

void ForceEngine::reset_forces(const ForceModel& m) {
  const auto n = static_cast<std::int64_t>(m.particles.size());
  Particles& p = m.particles;
#pragma omp parallel for schedule(static) num_threads(team_)
  for (std::int64_t i = 0; i < n; ++i) {
    p.force[i] = p.mass[i] * m.gravity;
    p.torque[i] = {};
    damping_load_[i] = 0.0;
  }
}

void ForceEngine::update_inner_list(const ForceModel& m) {
  if (inner_valid_ && 2.0 * (max_moved_since_build_ + inner_moved_at_filter_) < inner_gap_) return;
  inner_valid_ = false;
  scan_rows_valid_ = false;
  // The gap grows with the displacement already used up, so that a moving bed filters again only each
  // time its largest displacement since the skin list's build has tripled (8 D1: valid up to D = 3 D1);
  // once that reaches the skin, the skin list itself is scanned until its next build.
  // A skin the adaptive rule has shrunk to the motion is as tight as the inner list would be.
  const double gap = std::max(m.options.inner_skin_fraction * list_skin_, 8.0 * max_moved_since_build_);
  if (!m.options.inner_list || list_skin_ < m.skin || !(gap < list_skin_)) return;
  filter_pairs(lists_.pairs, m.particles, m.domain, gap, inner_);
  inner_gap_ = gap;
  ++inner_filters_;
  inner_moved_at_filter_ = max_moved_since_build_;
  inner_valid_ = true;
  scan_rows_valid_ = false;
}

void ForceEngine::rebuild_lists(const ForceModel& m) {
  inner_valid_ = false;
  scan_rows_valid_ = false;
  const std::uint64_t steps = m.step_count - step_at_build_;
  if (!m.options.adaptive_skin || list_skin_ <= 0.0 || list_skin_ > m.skin) {
    list_skin_ = m.skin;
  } else if (steps > 0 && position_at_build_.size() == m.particles.size()) {
    // The rate of the last interval, as if it went on; a faster start rebuilds sooner and adapts again.
    const double rate = skin_used(m.walls) / static_cast<double>(steps);  // m per step
    list_skin_ = std::clamp(rate * static_cast<double>(m.options.skin_rebuild_steps), 0.01 * m.skin, m.skin);
  }
  for (auto& x : m.particles.position) x = m.domain.wrap(x);
  lists_.build(m.particles, m.domain, m.walls, list_skin_);
  step_at_build_ = m.step_count;
  balance_blocks(m.particles.size());
  ++list_builds_;
  position_at_build_ = m.particles.position;
  // Nothing has moved since this build: the measure is then max |x - x_at_build| at every moment, which
  // load() recomputes from the positions, so a state read back rebuilds when the original would have.
  max_moved_since_build_ = 0.0;
  wall_position_at_build_.resize(m.walls.size());
  for (std::size_t w = 0; w < m.walls.size(); ++w) wall_position_at_build_[w] = m.walls[w].center;
}

template <bool Periodic, bool OneMaterial, bool Prefetch>
void ForceEngine::pair_forces(const ForceModel& m, ThreadBuffers& buf, const ContactSegment& previous,
                              bool integrate_rotation) {
  const Particles& p = m.particles;
  const PairList& list = scanned_list();
  const double dt = m.time_step;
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
  const double implicit_dt = m.implicit_damping_factor * dt;
  Vec3* __restrict__ rotation = m.particles.rotation.data();
  double* __restrict__ rolling_of = m.particles.dissipated_rolling.data();
  const std::int32_t* __restrict__ material = p.material.data();
  const std::int32_t* __restrict__ offsets = list.offsets.data();
  const std::int32_t* __restrict__ neighbors = list.neighbors.data();
  const Domain box = m.domain;
  const int m0 = std::max(particle_material_, 0);
  const PairConstants& one_material = m.pairs.constants(m0, m0);
  PairBatch<Prefetch>& b = buf.batch.pairs<Prefetch>();
  // The block's contacts of the last step, sorted by (i, j) as the scan meets the pairs: merged with the
  // pairs found touching now. One that is not met again has opened.
  std::size_t next_previous = 0;
  auto close = [&](const PairContact& c) {
    Vec3 d = position[c.i] - position[c.j];
    if constexpr (Periodic) d = box.minimum_image(d);
    const Vec3 nn = (1.0 / norm(d)) * d;
    const Vec3 v_rel =
        velocity[c.i] - velocity[c.j] - cross(radius[c.i] * spin[c.i] + radius[c.j] * spin[c.j], nn);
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
    if constexpr (!OneMaterial) b.set_constants(c, m.pairs.constants(material[i], material[j]));
  };
  auto gather_history = [&](int c) {
    // The last step's contacts are read in order, but at ~60 ns per contact the hardware's stream
    // prefetch runs too few lines ahead of a read from memory.
    if (Prefetch && next_previous + kHistoryAhead < previous.size())
      __builtin_prefetch(&previous[next_previous + kHistoryAhead]);
    const std::uint64_t key = pair_key(b.first[c], b.second[c]);
    while (next_previous < previous.size() &&
           pair_key(previous[next_previous].i, previous[next_previous].j) < key)
      close(previous[next_previous++]);
    TangentialHistory h;
    if (next_previous < previous.size() &&
        pair_key(previous[next_previous].i, previous[next_previous].j) == key)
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
    evaluate_batch<OneMaterial, false>(b, one_material, dt);
    // Rows come in ascending order: the batch's last row is its highest.
    spill&& b.first[b.count - 1] >= buf.spill_from ? add_batch<true, Prefetch>(m.particles, buf)
                                                   : add_batch<false, Prefetch>(m.particles, buf);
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
  const bool by_entries = m.options.scan_walk == ForceEngineOptions::ScanWalk::Automatic
                              ? buf.scan_entries
                              : m.options.scan_walk == ForceEngineOptions::ScanWalk::Entries;
  if (by_entries) {
    const std::int32_t* __restrict__ rows = scan_rows_.data();
    if (integrate_rotation)
      for (std::int64_t i = buf.first; i < buf.last; ++i) rotation[i] = rotated(rotation[i], dt, spin[i]);
    for (std::int32_t k = k_begin; k < k_end; ++k) scan(rows[k], neighbors[k]);
  } else {
    for (std::int32_t i = static_cast<std::int32_t>(buf.first); i < static_cast<std::int32_t>(buf.last);
         ++i) {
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

template <bool Spill, bool Prefetch>
void ForceEngine::add_batch(Particles& particles, ThreadBuffers& buf) {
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
  // One running sum over the block's contacts, carried from batch to batch: the books are then the same
  // bytes whatever the batch capacity (128 or 256, with and without the prefetch).
  double d_sliding = buf.d_sliding, d_rolling = buf.d_rolling, d_damping = buf.d_damping;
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
    next.push_back({i,
                    j,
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
  buf.d_sliding = d_sliding;
  buf.d_rolling = d_rolling;
  buf.d_damping = d_damping;
  buf.contacts += static_cast<std::size_t>(b.count);
}

template <bool OneMaterial, bool Prefetch>
void ForceEngine::wall_forces(const ForceModel& m, ThreadBuffers& buf) {
  const Particles& p = m.particles;
  const double dt = m.time_step;
  const double implicit_dt = m.implicit_damping_factor * dt;
  ContactBatch& b = *buf.batch;
  const int m0 = std::max(particle_material_, 0);
  for (std::size_t w = 0; w < m.walls.size(); ++w) {
    const Wall& wall = m.walls[w];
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
      evaluate_batch<OneMaterial, true>(b, m.pairs.constants(m0, wall.material), dt);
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
        m.particles.force[i] += f;  // i is the block's own (compute_forces)
        m.particles.torque[i] += roll - ri * Vec3{b.nx[c], b.ny[c], b.nz[c]};
        m.particles.dissipated_sliding[i] += b.e_sliding[c];
        m.particles.dissipated_rolling[i] += b.e_rolling[c];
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
        __builtin_prefetch(&m.particles.force[a], 1);
        __builtin_prefetch(&m.particles.torque[a], 1);
        __builtin_prefetch(&m.particles.dissipated_sliding[a], 1);
        __builtin_prefetch(&m.particles.dissipated_rolling[a], 1);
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
          const ClosedContact closed =
              close_contact(h, p.velocity[i] - wall.velocity - cross(ri * p.angular_velocity[i], normal),
                            p.angular_velocity[i], dt);
          buf.d_damping += closed.damping;
          buf.d_rolling += closed.rolling;
          m.particles.dissipated_rolling[i] += closed.rolling;
        }
        continue;
      }
      // The wall's nearest point to the centre; a centre inside the wall's solid (overlap >= R, pushed
      // out through the nearest face) has none, and its normal from wall_contact is taken as it is.
      const double dist = std::max(ri - overlap, 0.0);
      if (dist == 0.0) {
        wall_contact_inside(m, buf, wall, w, k, normal, overlap, wf, wt);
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
      if constexpr (!OneMaterial) b.set_constants(c, m.pairs.constants(p.material[i], wall.material));
      if (b.count == ContactBatch::kCapacity) flush();
    }
    if (b.count > 0) flush();
    buf.wall_force[w] += wf;
    buf.wall_torque[w] += wt;
  }
}

void ForceEngine::wall_contact_inside(const ForceModel& m, ThreadBuffers& buf, const Wall& wall,
                                      std::size_t w, std::int64_t k, const Vec3& normal, double overlap,
                                      Vec3& wall_force, Vec3& wall_torque) {
  const Particles& p = m.particles;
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
  g.damping_scale =
      1.0 / (1.0 + m.implicit_damping_factor * m.time_step * damping_load_previous_[i] * p.inv_mass[i]);
  const ContactForces c = contact_force(m.pairs.constants(p.material[i], wall.material), g,
                                        lists_.walls[w].history[k], m.time_step);
  m.particles.force[i] += c.force;
  m.particles.torque[i] += c.rolling_torque - ri * c.n_cross_ft;
  m.particles.dissipated_sliding[i] += c.dissipated_sliding;
  m.particles.dissipated_rolling[i] += c.dissipated_rolling;
  damping_load_[i] += c.damping_load;
  buf.d_sliding += c.dissipated_sliding;
  buf.d_rolling += c.dissipated_rolling;
  buf.d_damping += c.dissipated_damping;
  ++buf.contacts;
  const Vec3 point = p.position[i] - ri * g.normal;
  wall_force -= c.force;
  wall_torque -= cross(point - wall.center, c.force) + c.rolling_torque;
}

void ForceEngine::compute_forces(const ForceModel& m, bool integrate_rotation, bool defer_merge) {
  const auto n = static_cast<std::int64_t>(m.particles.size());
  const bool periodic = m.domain.any_periodic();
  if (merge_pending_) {  // not left by any caller (advance() kicks first); the buffers must be zero below
#pragma omp parallel num_threads(team_)
    {
      const auto [lo, hi] = thread_range(n);
      merge_spill(m.particles, lo, hi);
    }
    merge_pending_ = false;
  }
  // One segment of contacts per force block (below); split again when the blocks moved (particles
  // added, a checkpoint or a renumbering read).
  if (block_start_.size() != static_cast<std::size_t>(team_) + 1 || block_start_.back() != n)
    balance_blocks(m.particles.size());
  PairContacts& contacts = lists_.contacts;
  if (contacts.starts != block_start_) contacts.assign(contacts.gathered(), block_start_);
  // Prefetching the partners' data pays where the step's working set is far beyond the last-level cache
  // and costs where it is not (measured with the batch size that goes with each: 100 000 settled beads,
  // ~57 MB, 1.18x over the build before this session's prefetches; 20 000, ~12 MB, 0.93x).
  const double step_bytes =
      240.0 * static_cast<double>(n) + 2.0 * sizeof(PairContact) * static_cast<double>(contacts_);
  prefetch_now_ = m.options.prefetch_partners == ForceEngineOptions::Prefetch::Automatic
                      ? step_bytes > kPrefetchFromBytes
                      : m.options.prefetch_partners == ForceEngineOptions::Prefetch::On;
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
      if (buf.bounds_version != scanned_version_ || buf.bounds_first != buf.first ||
          buf.bounds_last != buf.last) {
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
          one_material ? pair_forces<true, true, Prefetch>(m, buf, segment, integrate_rotation)
                       : pair_forces<true, false, Prefetch>(m, buf, segment, integrate_rotation);
        else
          one_material ? pair_forces<false, true, Prefetch>(m, buf, segment, integrate_rotation)
                       : pair_forces<false, false, Prefetch>(m, buf, segment, integrate_rotation);
      };
      prefetch_now_ ? evaluate.template operator()<true>() : evaluate.template operator()<false>();
      segment.swap(buf.contacts_now);
      if (prefetch_now_)
        one_material ? wall_forces<true, true>(m, buf) : wall_forces<false, true>(m, buf);
      else
        one_material ? wall_forces<true, false>(m, buf) : wall_forces<false, false>(m, buf);
    }
    // Each block adds what the blocks below it left for its particles; deferred, the next kick does it
    // (kick_and_drift, complete_step): the same sums without this barrier and without a pass in which
    // the bottom block's thread waits (at 20 000 beads on 2 threads, the merge took 7 us a step).
    if (!defer_merge) {
#pragma omp barrier
      for (int block = thread_id(); block < team_; block += threads_here())
        merge_spill(m.particles, block_start_[block], block_start_[block + 1]);
    }
  }
  merge_pending_ = defer_merge && team_ > 1;
  contacts_ = 0;
  for (std::size_t w = 0; w < m.walls.size(); ++w) {
    m.walls[w].force_from_particles = {};
    m.walls[w].torque_from_particles = {};
  }
  for (const auto& b : buffers_) {
    m.books.sliding += b.d_sliding;
    m.books.rolling += b.d_rolling;
    m.books.damping += b.d_damping;
    contacts_ += b.contacts;
    for (std::size_t w = 0; w < m.walls.size(); ++w) {
      m.walls[w].force_from_particles += b.wall_force[w];
      m.walls[w].torque_from_particles += b.wall_torque[w];
    }
  }
}

void ForceEngine::balance_blocks(std::size_t particles) {
  const auto n = static_cast<std::int64_t>(particles);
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
    while (block < team_ && done >= total * block / team_)
      block_start_[block++] = static_cast<std::int32_t>(i + 1);
  }
  for (; block < team_; ++block) block_start_[block] = static_cast<std::int32_t>(n);
}

void ForceEngine::find_particle_material(const Particles& particles) {
  particle_material_ = particles.size() > 0 ? particles.material[0] : 0;
  for (const std::int32_t m : particles.material)
    if (m != particle_material_) particle_material_ = -1;
}

void ForceEngine::allocate_buffers(std::size_t walls) {
  buffers_.resize(static_cast<std::size_t>(team_));
  for (auto& b : buffers_) {
    // The spill buffers grow to what the lists need (compute_forces): none with one thread.
    b.force.clear();
    b.torque.clear();
    b.sliding.clear();
    b.rolling.clear();
    b.damping_load.clear();
    b.wall_force.assign(walls, {});
    b.wall_torque.assign(walls, {});
    b.first = b.last = b.touched = 0;  // nothing spilled for a merge to read
  }
}

void ForceEngine::set_team(int threads, std::size_t walls) {
  team_ = threads;
  allocate_buffers(walls);
  block_start_.clear();  // balanced again, and the contacts split again, by the next force evaluation
}

void ForceEngine::prepare(const Particles& particles, std::size_t walls) {
  allocate_buffers(walls);
  damping_load_.resize(particles.size(), 0.0);
  damping_load_previous_.resize(particles.size(), 0.0);
  find_particle_material(particles);
}

bool ForceEngine::ready_for(std::size_t particles) const {
  return lists_.pairs.offsets.size() == particles + 1 && !buffers_.empty() &&
         position_at_build_.size() == particles;
}

void ForceEngine::compute_forces_keeping_history(const ForceModel& m) {
  const PairContacts pair_contacts = lists_.contacts;
  std::vector<std::vector<TangentialHistory>> wall_history;
  for (const WallList& wl : lists_.walls) wall_history.push_back(wl.history);
  const EnergyBooks books = m.books;
  const std::vector<double> sliding = m.particles.dissipated_sliding,
                            rolling = m.particles.dissipated_rolling;
  compute_forces(m);
  lists_.contacts = pair_contacts;
  for (std::size_t w = 0; w < lists_.walls.size(); ++w) lists_.walls[w].history = std::move(wall_history[w]);
  m.books = books;
  m.particles.dissipated_sliding = sliding;
  m.particles.dissipated_rolling = rolling;
}

std::vector<std::int32_t> ForceEngine::spatial_order(SpatialOrder order, const Particles& particles,
                                                     const Domain& domain, double skin) {
  return order == SpatialOrder::Fine ? fine_order(particles, domain, skin)
                                     : lists_.bin_cells(particles, domain, skin);
}

void ForceEngine::renumber(const std::vector<std::int32_t>& old_of_new,
                           const std::vector<std::int32_t>& new_of_old) {
  permute(position_at_build_, old_of_new);
  if (damping_load_.size() == old_of_new.size()) {
    permute(damping_load_, old_of_new);
    permute(damping_load_previous_, old_of_new);
  }
  lists_.renumber(new_of_old);
  inner_valid_ = false;
  scan_rows_valid_ = false;
  balance_blocks(old_of_new.size());
}

}  // namespace sigran
