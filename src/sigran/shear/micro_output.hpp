// Micro-scale results of one direct shear test, written into its directory's micro/: the frames at the
// characteristic states O-E as VTK (particles, contacts, walls, one .pvd), the x-z fields and height
// profiles, the shear band (centre, thickness, extent), the contact fabric, the energy budget, and the
// compact force-network files the pictures are drawn from (scripts/plot_micro.py).
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "sigran/analysis/direct_shear_analysis.hpp"
#include "sigran/micro/band.hpp"
#include "sigran/micro/fabric.hpp"
#include "sigran/shear/direct_shear.hpp"

namespace sigran {

struct MicroState {
  char name = '?';
  double shear_displacement = 0.0;  // m, of the state (from the recorded curve)
  std::size_t frame = 0;            // index into ShearReport::frames: the nearest frame
  double frame_displacement = 0.0;  // m, of that frame
  BandReport band;                  // over the overlap of the halves
  BandExtent extent;
  FabricReport fabric;
};

struct MicroSummary {
  std::array<MicroState, 6> states{};  // O, A, B, C, D, E
  double relative_closure_error = 0.0;  // of the energy budget at the end of shearing
  std::size_t files = 0;                // written
};

// The energy budget of the shearing stage, one row per record: the work put in against where it went.
std::string energy_budget_csv(const std::vector<ShearRow>& rows);

// Particle contacts of a frame projected for the force-network pictures: x, z of both centres, the
// normal and tangential force magnitudes, sliding.
std::string network_csv(const MicroFrame& frame);

// Picks the frames of the states, measures them and writes everything into `directory` (created).
// Needs report.frames (spec.micro); throws std::invalid_argument without frames.
MicroSummary write_micro_outputs(const std::filesystem::path& directory, const ShearReport& report,
                                 const ShearResult& result, const DirectShearSpec& spec);

// Writes every frame of the report as VTK under `directory` (frames_particles_0000.vtp ..., frames.pvd).
std::size_t write_all_frames(const std::filesystem::path& directory, const ShearReport& report);

}  // namespace sigran
