// VTK XML output of a micro-scale frame for ParaView: particles, the contact network and the walls as
// binary PolyData (.vtp, raw appended Float64 data, UInt64 headers) and a ParaView collection (.pvd)
// that strings frames together in time. Each file is written whole to NAME.part, then renamed.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "sigran/micro/frame.hpp"

namespace sigran {

// One particle per point (a vertex cell each). PointData: radius, velocity, angular_velocity, rotation,
// rotation_angle, coordination (Int32), dissipated_sliding, dissipated_rolling, sliding_rate,
// rotational_energy, speed. FieldData: TIME, TimeValue (the name VTK's own writers use), shear_displacement.
// Throws std::invalid_argument when the frame's particle arrays differ in length, std::runtime_error
// (naming the path) when the file cannot be written.
void write_particles_vtp(const std::filesystem::path& path, const MicroFrame& frame);

// One line cell per contact, from point_i to point_j (two points per contact). CellData: normal_force,
// tangential_force, their magnitudes, force_magnitude |Fn + Ft|, sliding (UInt8), particle_i, particle_j
// (Int32; j < 0 is wall -1 - j). Same FieldData as the particles. No contacts gives a valid empty file.
void write_contacts_vtp(const std::filesystem::path& path, const MicroFrame& frame);

// Each wall as a closed box of 8 points and 6 outward-facing quads: the face at `center` spanning
// +-half_u along u and +-half_v along v, the solid extending `thickness` along -n. CellData: wall (Int32).
void write_walls_vtp(const std::filesystem::path& path, const MicroFrame& frame);

struct PvdEntry {
  double timestep = 0.0;
  int part = 0;      // several datasets at one timestep (particles, contacts, walls) differ by part
  std::string file;  // relative to the .pvd's directory
  std::string name;  // block name shown by ParaView
};

// A ParaView collection: <VTKFile type="Collection"><Collection><DataSet .../>...
void write_pvd(const std::filesystem::path& path, const std::vector<PvdEntry>& entries);

}  // namespace sigran
