// A micro-scale frame: a copy of everything the micro-scale outputs need at one instant of a test
// (particles, the contact network with its forces, the walls), taken from a Simulation. The VTK writer,
// the grid fields, the shear band, the fabric and the energy maps all read frames, never the solver.
// SI units (m, s, N, J, rad).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sigran/core/vec3.hpp"

namespace sigran {

class Simulation;

// One touching contact: between particles i and j (j >= 0), or particle i and wall -1 - j (j < 0).
struct ContactRecord {
  int32_t i = 0, j = 0;
  Vec3 point_i, point_j;   // m: the centre of i; the centre of j (or the contact point on the wall)
  Vec3 normal;             // unit, from j (or the wall) to i
  Vec3 normal_force;       // N, on i: elastic + damping along the normal (never attractive)
  Vec3 tangential_force;   // N, on i: spring + damping in the tangent plane (Coulomb-limited)
  bool sliding = false;    // the tangential force sits on the Coulomb limit
  double normal_magnitude() const { return norm(normal_force); }
  double tangential_magnitude() const { return norm(tangential_force); }
};

// A wall as a box: centre, orthonormal axes u, v, n (n the face normal), half extents along u and v
// and its thickness along -n (the face at `center`, the solid behind it).
struct WallRecord {
  std::string name;
  Vec3 center, u, v, n;
  double half_u = 0.0, half_v = 0.0, thickness = 0.0;  // m
};

struct MicroFrame {
  char state = 0;                   // 'O'..'E' for a characteristic state, 0 for an interval frame
  double time = 0.0;                // s since the start of shearing
  double shear_displacement = 0.0;  // m
  // Box inside (for the grid fields): x in [0, length + shear_displacement], y in [0, width], z >= 0.
  double length = 0.0, width = 0.0, lower_height = 0.0;  // m
  bool periodic_width = false;

  // Particles (index = particle).
  std::vector<Vec3> position, velocity, angular_velocity;  // m, m/s, rad/s
  std::vector<Vec3> rotation;                              // rad, accumulated since the start of shearing
  std::vector<double> radius;                              // m
  std::vector<double> mass;                                // kg
  std::vector<int32_t> coordination;                       // touching contacts (particles and walls)
  std::vector<double> dissipated_sliding, dissipated_rolling;  // J, since the start of shearing
  std::vector<double> sliding_rate;  // W: sliding dissipation rate since the previous frame (0 at O)
  std::vector<double> rotational_energy;  // J, 1/2 I w^2
  // Means since the previous frame (displacement and rotation over the interval / its duration; the
  // instant's values at the first frame): the fields and the band use them, being far less noisy.
  std::vector<Vec3> mean_velocity;          // m/s
  std::vector<Vec3> mean_angular_velocity;  // rad/s

  std::vector<ContactRecord> contacts;
  std::vector<WallRecord> walls;

  std::size_t size() const { return radius.size(); }
};

// The per-particle accumulators at the start of shearing: frames report rotation and dissipation since.
struct FrameBaseline {
  std::vector<Vec3> rotation;
  std::vector<double> dissipated_sliding, dissipated_rolling;
};
FrameBaseline frame_baseline(const Simulation& sim);

// Copies the simulation's state into a frame; its time is sim.time() - time_origin. `previous` (may be
// null: rates 0) gives the sliding-dissipation rate by a backward difference. The box fields (length,
// width, lower_height, periodic_width, shear_displacement, state) are the caller's to fill.
MicroFrame capture_frame(const Simulation& sim, const FrameBaseline& baseline, const MicroFrame* previous,
                         double time_origin = 0.0);

}  // namespace sigran
