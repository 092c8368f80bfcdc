// Particle store: spheres in structure-of-arrays form.
// Hot per-step state (position, velocity, spin, force, torque) lives in separate dense arrays;
// derived constants (mass, inverse inertia) are cached so the integrator never recomputes them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sigran/core/vec3.hpp"

namespace sigran {

struct Particles {
  // Hot state, SI units.
  std::vector<Vec3> position;          // m
  std::vector<Vec3> velocity;          // m/s
  std::vector<Vec3> angular_velocity;  // rad/s
  std::vector<Vec3> force;             // N, sum of contact forces + gravity this step
  std::vector<Vec3> torque;            // N m
  // Accumulated rotation vector (integral of angular velocity), rad; used by micro-scale output.
  std::vector<Vec3> rotation;
  // Cumulative per-particle dissipation, J (sliding: half of each pair contact's share).
  std::vector<double> dissipated_sliding;
  std::vector<double> dissipated_rolling;

  // Constants per particle.
  std::vector<double> radius;       // m
  std::vector<double> mass;         // kg
  std::vector<double> inv_mass;     // 1/kg
  std::vector<double> inv_inertia;  // 1/(kg m^2), sphere I = 2/5 m R^2
  std::vector<int32_t> material;    // index into the material table

  std::size_t size() const { return radius.size(); }

  // Appends one sphere; density in kg/m^3. Returns its index.
  std::size_t add(const Vec3& x, const Vec3& v, const Vec3& w, double r, double density, int32_t mat);
};

}  // namespace sigran
