// Grid fields of a direct shear frame in the shearing plane x-z (averaged across the width y) and
// profiles over the height: velocities, rotations, solid fraction and energy densities, with CSV writers.
// Pure functions of a MicroFrame; one pass over the particles (linear in N).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "sigran/micro/frame.hpp"

namespace sigran {

// A regular grid of nx x nz cells over [x0, x1] x [z0, z1] (m). A particle belongs to the cell of its
// centre (half-open cells [x_k, x_k+1); a centre exactly on x1 or z1 goes to the last cell); particles
// outside the grid are ignored.
struct GridSpec {
  double x0 = 0.0, x1 = 0.0, z0 = 0.0, z1 = 0.0;  // m
  int nx = 1, nz = 1;

  double dx() const { return (x1 - x0) / nx; }
  double dz() const { return (z1 - z0) / nz; }
  double x_centre(int ix) const { return x0 + (ix + 0.5) * dx(); }
  double z_centre(int iz) const { return z0 + (iz + 0.5) * dz(); }
  std::size_t cells() const { return static_cast<std::size_t>(nx) * static_cast<std::size_t>(nz); }
  std::size_t index(int ix, int iz) const { return static_cast<std::size_t>(ix + nx * iz); }
};

// The x range where the two halves overlap, [max(0, d), min(L, L + d)]: the upper half spans [0, L], the
// lower one [d, L + d] (d the shear displacement). Profiles and the band are measured here, away from
// the empty corners (below the shear plane in [0, d], above it in [L, L + d]).
struct XRange {
  double x0 = 0.0, x1 = 0.0;  // m
};
XRange shear_overlap(const MicroFrame& frame);

// The top of the sample: the highest point of any particle (max z + r), m; 0 for an empty frame.
double sample_top(const MicroFrame& frame);

// The z bins used by the defaults: from 0 (the box floor) to the sample top, of height close to cell_m
// and chosen so that the shear plane (z = lower_height) is a bin boundary: dz = h / round(h / cell_m)
// with h = lower_height, nz = ceil(top / dz). (Without a lower height: dz = cell_m.)
struct ZBins {
  double z0 = 0.0, z1 = 0.0;
  int nz = 1;
};
ZBins height_bins(const MicroFrame& frame, double cell_m);

// The default grid of the x-z field figures: the whole box, x in [0, L + d] ([d, L] for d < 0), so the
// empty corners show as empty cells, in cells close to cell_m wide (nx = round((L + |d|) / cell_m)), z from
// height_bins.
GridSpec frame_grid(const MicroFrame& frame, double cell_m);

// Per-cell fields, averaged across the whole width y: a cell's volume is dx * width * dz.
//  - count: particles whose centre lies in the cell.
//  - solid_fraction: the full sphere volume of those particles / the cell volume. A sphere is not cut at
//    the cell faces, so the value is exact only on average: it is noisy at cells of about d and can
//    exceed 1 locally; use cells of at least 2 d50 (the config default grid_cell_d50 = 2).
//  - velocity_x, velocity_z: mass-weighted means (m/s): the momentum of the cell over its mass.
//  - rotation_rate_y: the number mean of angular_velocity.y (rad/s); rotation_rate: the number mean of
//    |angular_velocity| (rad/s). Number means, so that a small grain spinning counts as a grain.
//  Velocities and rotation rates are the frame's means over its interval (mean_velocity,
//  mean_angular_velocity) where it has them, else the instant's.
//  - sliding_rate_density: sum of the particles' sliding_rate / cell volume (W/m^3).
//  - rotational_energy_density, dissipated_sliding_density, dissipated_rolling_density: sums / cell
//    volume (J/m^3).
// Means of an empty cell are NaN (no particle is not zero velocity); counts and densities are 0 there.
struct PlaneField {
  GridSpec grid;
  double width = 0.0;          // m, of the frame (the depth the cells are averaged over)
  double shear_plane_z = 0.0;  // m, the frame's lower_height
  std::vector<std::size_t> count;
  std::vector<double> solid_fraction;
  std::vector<double> velocity_x, velocity_z;          // m/s
  std::vector<double> rotation_rate_y, rotation_rate;  // rad/s
  std::vector<double> sliding_rate_density;            // W/m^3
  std::vector<double> rotational_energy_density;       // J/m^3
  std::vector<double> dissipated_sliding_density;      // J/m^3, since the start of shearing
  std::vector<double> dissipated_rolling_density;      // J/m^3, since the start of shearing
};

// Throws std::invalid_argument for an empty grid (no cells, x1 <= x0, z1 <= z0) or a frame without width;
// height_bins and frame_grid for cell_m <= 0.
PlaneField plane_field(const MicroFrame& frame, const GridSpec& grid);

// Profiles over the height: the same quantities as PlaneField in nz bins over an x range (one column).
struct Profile {
  double x0 = 0.0, x1 = 0.0;   // m, the x range averaged over
  double shear_plane_z = 0.0;  // m
  std::vector<double> z;       // m, bin centres, increasing
  std::vector<std::size_t> count;
  std::vector<double> solid_fraction;
  std::vector<double> velocity_x, velocity_z;          // m/s, mass-weighted
  std::vector<double> rotation_rate_y, rotation_rate;  // rad/s, number means
  std::vector<double> sliding_rate_density;            // W/m^3
  std::vector<double> rotational_energy_density;       // J/m^3
};

// Column ix of a plane field as a profile.
Profile column_profile(const PlaneField& field, int ix);

// The profile over x in [x0, x1] in nz bins over [z0, z1].
Profile height_profile(const MicroFrame& frame, double x0, double x1, double z0, double z1, int nz);
// The default profile: over the overlap (shear_overlap) in the bins of height_bins(frame, bin_m).
Profile height_profile(const MicroFrame& frame, double bin_m);

// CSV with a header naming the units; one row per cell (x fastest), NaN written as "nan".
std::string plane_field_csv(const PlaneField& field);
std::string profile_csv(const Profile& profile);

}  // namespace sigran
