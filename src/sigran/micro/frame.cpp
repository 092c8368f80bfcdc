// Frame capture (see frame.hpp): the contact forces are rebuilt from the neighbour lists' history,
// which holds exactly what the last force evaluation applied (spring and damping forces), so a frame's
// forces equal the solver's to round-off without the hot loop storing anything for the output.
#include "sigran/micro/frame.hpp"

#include <algorithm>
#include <cmath>

#include "sigran/contact/contact_model.hpp"
#include "sigran/solver/simulation.hpp"

namespace sigran {

namespace {

// The force the contact law applied at the last step, from its history and the current overlap.
void fill_forces(ContactRecord& c, const PairParams& pp, double r_eff, double overlap, const TangentialHistory& h) {
  const double fn_el = elastic_normal_force(pp, r_eff, overlap);
  const double fn_damp = dot(h.damping_force, c.normal);
  c.normal_force = std::max(0.0, fn_el + fn_damp) * c.normal;  // the law clamps at 0; round-off
  c.tangential_force = h.spring_force + (h.damping_force - fn_damp * c.normal);
  // On the Coulomb limit the law rescales the spring exactly onto mu F_el (round-off: 1e-9 relative).
  const double limit = pp.sliding_friction * fn_el;
  c.sliding = limit > 0.0 && norm(h.spring_force) >= limit * (1.0 - 1e-9);
}

}  // namespace

FrameBaseline frame_baseline(const Simulation& sim) {
  return {sim.particles.rotation, sim.particles.dissipated_sliding, sim.particles.dissipated_rolling};
}

MicroFrame capture_frame(const Simulation& sim, const FrameBaseline& base, const MicroFrame* previous,
                         double time_origin) {
  const Particles& p = sim.particles;
  const std::size_t n = p.size();
  MicroFrame f;
  f.position = p.position;
  f.velocity = p.velocity;
  f.angular_velocity = p.angular_velocity;
  f.radius = p.radius;
  f.mass = p.mass;
  f.rotation.resize(n);
  f.dissipated_sliding.resize(n);
  f.dissipated_rolling.resize(n);
  f.rotational_energy.resize(n);
  f.sliding_rate.assign(n, 0.0);
  f.coordination.assign(n, 0);
  const bool have_base = base.rotation.size() == n;
  for (std::size_t i = 0; i < n; ++i) {
    f.rotation[i] = have_base ? p.rotation[i] - base.rotation[i] : p.rotation[i];
    f.dissipated_sliding[i] = have_base ? p.dissipated_sliding[i] - base.dissipated_sliding[i] : p.dissipated_sliding[i];
    f.dissipated_rolling[i] = have_base ? p.dissipated_rolling[i] - base.dissipated_rolling[i] : p.dissipated_rolling[i];
    f.rotational_energy[i] = 0.5 / p.inv_inertia[i] * norm2(p.angular_velocity[i]);
  }
  f.time = sim.time() - time_origin;
  f.mean_velocity = p.velocity;
  f.mean_angular_velocity = p.angular_velocity;
  if (previous != nullptr && previous->size() == n && f.time > previous->time) {
    const double inv_dt = 1.0 / (f.time - previous->time);
    for (std::size_t i = 0; i < n; ++i) {
      f.sliding_rate[i] = (f.dissipated_sliding[i] - previous->dissipated_sliding[i]) * inv_dt;
      // Positions are wrapped into a periodic domain: the minimum image is the displacement.
      f.mean_velocity[i] = inv_dt * sim.domain.minimum_image(f.position[i] - previous->position[i]);
      f.mean_angular_velocity[i] = inv_dt * (f.rotation[i] - previous->rotation[i]);
    }
  }

  for (const auto& segment : sim.neighbors().contacts.segments)
    for (const PairContact& pc : segment) {
      const std::int32_t i = pc.i, j = pc.j;
      const Vec3 d = sim.domain.minimum_image(p.position[i] - p.position[j]);
      const double dist = norm(d);
      const double overlap = p.radius[i] + p.radius[j] - dist;
      if (overlap <= 0.0) continue;
      ContactRecord c;
      c.i = i;
      c.j = j;
      c.normal = (1.0 / dist) * d;
      c.point_i = p.position[i];
      c.point_j = p.position[i] - d;  // the image of j next to i, so that the line is a real chord
      fill_forces(c, sim.pairs(p.material[i], p.material[j]), p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]),
                  overlap, pc.history);
      f.contacts.push_back(c);
      ++f.coordination[static_cast<std::size_t>(i)];
      ++f.coordination[static_cast<std::size_t>(j)];
    }
  const auto& wall_lists = sim.neighbors().walls;
  for (std::size_t w = 0; w < sim.walls.size() && w < wall_lists.size(); ++w) {
    const Wall& wall = sim.walls[w];
    const WallList& wl = wall_lists[w];
    for (std::size_t k = 0; k < wl.particles.size(); ++k) {
      const std::int32_t i = wl.particles[k];
      ContactRecord c;
      double overlap = 0.0;
      if (!wall_contact(wall, p.position[i], p.radius[i], 0.0, c.normal, overlap) || overlap <= 0.0) continue;
      c.i = i;
      c.j = -1 - static_cast<std::int32_t>(w);
      c.point_i = p.position[i];
      c.point_j = p.position[i] - p.radius[i] * c.normal;
      fill_forces(c, sim.pairs(p.material[i], wall.material), p.radius[i], overlap, wl.history[k]);
      f.contacts.push_back(c);
      ++f.coordination[static_cast<std::size_t>(i)];
    }
  }
  for (const Wall& w : sim.walls) f.walls.push_back({w.name, w.center, w.u, w.v, w.n, w.half_u, w.half_v, w.thickness});
  return f;
}

}  // namespace sigran
