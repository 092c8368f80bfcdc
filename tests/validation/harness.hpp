// Shared set-up for the validation tests: the seed's materials, single-sphere scenes built directly in
// C++ (a sphere above a floor wall, or two spheres on the x axis), and an impact driver that steps a
// scene through one contact and measures contact time, peak overlap, peak force and rebound state.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>

#include "sigran/contact/pair_table.hpp"
#include "sigran/solver/simulation.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace sigran::validation {

inline constexpr double kPi = std::numbers::pi;

// Seed Table 1 glass beads; the box steel of docs/physics.md (G from E and nu).
inline Material glass() { return {"glass", 6.89e10, 2.96e10, 0.21, 2450.0}; }
inline Material steel() { return {"steel", 2.0e11, 0.0, 0.3, 7850.0}; }

// Runs the scenes of one test on one OpenMP thread (restored on scope exit). A one- or two-sphere scene
// has no parallel work: the engine's four fork-joins per step then cost more than the physics (measured
// 17 us/step on 1 thread against 160 us/step on 2 threads of a busy 2-core machine). Hold it for the
// whole life of a Simulation: the engine sizes its per-thread buffers in initialise().
class SingleThread {
 public:
#ifdef _OPENMP
  SingleThread() : previous_(omp_get_max_threads()) { omp_set_num_threads(1); }
  ~SingleThread() { omp_set_num_threads(previous_); }
#endif
  SingleThread(const SingleThread&) = delete;
  SingleThread& operator=(const SingleThread&) = delete;

 private:
#ifdef _OPENMP
  int previous_;
#endif
};

inline double sphere_mass(double r, double rho) { return 4.0 / 3.0 * kPi * r * r * r * rho; }

// E* and G* of docs/physics.md for a pair of materials.
inline double effective_youngs(const Material& a, const Material& b) {
  return 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus +
                (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
}
inline double shear_of(const Material& m) {
  return m.shear_modulus > 0.0 ? m.shear_modulus : m.youngs_modulus / (2.0 * (1.0 + m.poisson_ratio));
}
inline double effective_shear(const Material& a, const Material& b) {
  return 1.0 / ((2.0 - a.poisson_ratio) / shear_of(a) + (2.0 - b.poisson_ratio) / shear_of(b));
}

// Closed-form elastic Hertz impact (docs/physics.md's E*, R*, m*; v the normal approach speed).
struct HertzPrediction {
  double max_overlap, contact_time, max_force;
};
inline HertzPrediction hertz_prediction(double e_star, double r_star, double m_star, double v) {
  HertzPrediction p;
  p.max_overlap = std::pow(15.0 * m_star * v * v / (16.0 * e_star * std::sqrt(r_star)), 0.4);
  p.contact_time = 2.868 * std::pow(m_star * m_star / (e_star * e_star * r_star * v), 0.2);
  p.max_force = 4.0 / 3.0 * e_star * std::sqrt(r_star) * std::pow(p.max_overlap, 1.5);
  return p;
}

// A floor: the face z = 0 facing +z, large enough for every test, 1 cm thick.
inline Wall floor_wall(int material) {
  Wall w;
  w.name = "floor";
  w.center = {0.0, 0.0, 0.0};
  w.u = {1.0, 0.0, 0.0};
  w.v = {0.0, 1.0, 0.0};
  w.half_u = w.half_v = 0.5;
  w.thickness = 0.01;
  w.material = material;
  return w;
}

// The pair table {glass, steel}: material 0 is glass (the spheres); pairs (0, 0) and (0, wall_material)
// get `in`. Building it is not free for a restitution-based input (the exact Hertz mapping integrates
// an ODE per bisection step, ~0.5 s), so tests build a table once and copy it into each scene.
inline PairTable make_pairs(const PairInput& in, int wall_material = 0) {
  PairTable t({glass(), steel()});
  t.set(0, 0, in);
  if (wall_material != 0) t.set(0, wall_material, in);
  return t;
}

// A simulation with the given pair table, no particles yet, a 1 m open box around the origin and no
// gravity.
inline void set_up(Simulation& sim, const PairTable& pairs) {
  sim.pairs = pairs;
  sim.domain.lo = {-0.5, -0.5, -0.5};
  sim.domain.hi = {0.5, 0.5, 0.5};
  sim.gravity = {};
}
inline void set_up(Simulation& sim, const PairInput& in, int wall_material = 0) {
  set_up(sim, make_pairs(in, wall_material));
}

struct Impact {
  double contact_time = 0.0;  // s, between the interpolated zero crossings of the overlap
  double max_overlap = 0.0;   // m, largest sampled overlap
  double max_force = 0.0;     // N, largest sampled |force| on particle 0
  bool completed = false;     // the contact opened again within the step budget
  std::uint64_t contact_steps = 0;
};

// Steps `sim` (already initialised, bodies approaching) until the overlap returned by `overlap` has
// become positive and then non-positive again. The force on particle 0 is sampled after every step
// (the scenes have no gravity, so it is the contact force). On return the velocities are the rebound
// velocities: the step on which the overlap opens computes a zero force, so no contact impulse is left.
inline Impact run_impact(Simulation& sim, const std::function<double(const Simulation&)>& overlap,
                         std::uint64_t max_steps = 10'000'000) {
  Impact out;
  const double dt = sim.time_step;
  double prev = overlap(sim);
  double t_start = -1.0;
  for (std::uint64_t s = 0; s < max_steps; ++s) {
    const double t0 = sim.time();
    sim.step();
    const double now = overlap(sim);
    if (t_start < 0.0) {
      if (now > 0.0) t_start = t0 + dt * (-prev) / (now - prev);  // free flight: overlap linear in t
    }
    if (t_start >= 0.0) {
      if (now > 0.0) {
        ++out.contact_steps;
        out.max_overlap = std::max(out.max_overlap, now);
        out.max_force = std::max(out.max_force, norm(sim.particles.force[0]));
      } else {
        // Opening: the overlap is linear to O(dt^2 dn'') near dn = 0 (Hertz force vanishes there).
        out.contact_time = t0 + dt * prev / (prev - now) - t_start;
        out.completed = true;
        return out;
      }
    }
    prev = now;
  }
  return out;
}

inline double wall_overlap(const Simulation& s) {
  return s.particles.radius[0] - s.particles.position[0].z;  // floor face at z = 0
}
inline double pair_overlap(const Simulation& s) {
  return s.particles.radius[0] + s.particles.radius[1] - norm(s.particles.position[0] - s.particles.position[1]);
}

}  // namespace sigran::validation
