// Grid fields and height profiles of a micro-scale frame (see fields.hpp): one pass accumulates sums per
// cell, a second pass over the cells turns them into means and densities.
#include "sigran/micro/fields.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace sigran {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The cell of coordinate s along an axis of n cells from s0 to s1; -1 outside. The far face belongs to
// the last cell so that a grid spanning exactly the box keeps a particle touching it.
int cell_of(double s, double s0, double s1, int n) {
  if (!(s >= s0 && s <= s1)) return -1;
  const int k = static_cast<int>(std::floor((s - s0) / (s1 - s0) * n));
  return std::min(k, n - 1);
}

void append(std::string& out, double v) { fmt::format_to(std::back_inserter(out), ",{:.9g}", v); }

}  // namespace

XRange shear_overlap(const MicroFrame& frame) {
  const double d = frame.shear_displacement;
  return {std::max(0.0, d), std::min(frame.length, frame.length + d)};
}

double sample_top(const MicroFrame& frame) {
  double top = 0.0;
  for (std::size_t p = 0; p < frame.size(); ++p) top = std::max(top, frame.position[p].z + frame.radius[p]);
  return top;
}

ZBins height_bins(const MicroFrame& frame, double cell_m) {
  if (!(cell_m > 0.0))
    throw std::invalid_argument(fmt::format("micro fields: bin height {} m is not positive", cell_m));
  const double top = sample_top(frame);
  double dz = cell_m;
  if (frame.lower_height > 0.0)
    dz = frame.lower_height / std::max(1.0, std::round(frame.lower_height / cell_m));
  const int nz = std::max(1, static_cast<int>(std::ceil(top / dz - 1e-9)));
  return {0.0, nz * dz, nz};
}

GridSpec frame_grid(const MicroFrame& frame, double cell_m) {
  const ZBins zb = height_bins(frame, cell_m);  // checks cell_m
  const double x1 = frame.length + std::max(0.0, frame.shear_displacement);
  const double x0 = std::min(0.0, frame.shear_displacement);
  const int nx = std::max(1, static_cast<int>(std::lround((x1 - x0) / cell_m)));
  return {x0, x1, zb.z0, zb.z1, nx, zb.nz};
}

PlaneField plane_field(const MicroFrame& frame, const GridSpec& grid) {
  if (grid.nx < 1 || grid.nz < 1 || !(grid.x1 > grid.x0) || !(grid.z1 > grid.z0) || !(frame.width > 0.0))
    throw std::invalid_argument(
        fmt::format("micro fields: bad grid [{}, {}] x [{}, {}] m in {} x {} cells, width {} m", grid.x0,
                    grid.x1, grid.z0, grid.z1, grid.nx, grid.nz, frame.width));
  PlaneField f;
  f.grid = grid;
  f.width = frame.width;
  f.shear_plane_z = frame.lower_height;
  const std::size_t n = grid.cells();
  f.count.assign(n, 0);
  f.solid_fraction.assign(n, 0.0);
  f.velocity_x.assign(n, 0.0);
  f.velocity_z.assign(n, 0.0);
  f.rotation_rate_y.assign(n, 0.0);
  f.rotation_rate.assign(n, 0.0);
  f.sliding_rate_density.assign(n, 0.0);
  f.rotational_energy_density.assign(n, 0.0);
  f.dissipated_sliding_density.assign(n, 0.0);
  f.dissipated_rolling_density.assign(n, 0.0);
  std::vector<double> mass(n, 0.0);

  // Optional per-particle arrays may be absent in a hand-built frame: they then contribute nothing.
  const auto at = [](const std::vector<double>& v, std::size_t p) { return p < v.size() ? v[p] : 0.0; };
  for (std::size_t p = 0; p < frame.size(); ++p) {
    const Vec3& x = frame.position[p];
    const int ix = cell_of(x.x, grid.x0, grid.x1, grid.nx);
    const int iz = cell_of(x.z, grid.z0, grid.z1, grid.nz);
    if (ix < 0 || iz < 0) continue;
    const std::size_t c = grid.index(ix, iz);
    const double r = frame.radius[p];
    const double m = at(frame.mass, p);
    // The means over the frame interval where the frame has them: an instant's velocities carry the
    // grains' rattling, of the order of the shear velocity itself in a dense packing at I = 1e-3.
    const std::vector<Vec3>& vs = frame.mean_velocity.size() == frame.size() ? frame.mean_velocity : frame.velocity;
    const std::vector<Vec3>& ws =
        frame.mean_angular_velocity.size() == frame.size() ? frame.mean_angular_velocity : frame.angular_velocity;
    const Vec3 v = p < vs.size() ? vs[p] : Vec3{};
    const Vec3 w = p < ws.size() ? ws[p] : Vec3{};
    ++f.count[c];
    f.solid_fraction[c] += 4.0 / 3.0 * std::numbers::pi * r * r * r;
    mass[c] += m;
    f.velocity_x[c] += m * v.x;
    f.velocity_z[c] += m * v.z;
    f.rotation_rate_y[c] += w.y;
    f.rotation_rate[c] += norm(w);
    f.sliding_rate_density[c] += at(frame.sliding_rate, p);
    f.rotational_energy_density[c] += at(frame.rotational_energy, p);
    f.dissipated_sliding_density[c] += at(frame.dissipated_sliding, p);
    f.dissipated_rolling_density[c] += at(frame.dissipated_rolling, p);
  }

  const double volume = grid.dx() * frame.width * grid.dz();
  for (std::size_t c = 0; c < n; ++c) {
    f.solid_fraction[c] /= volume;
    f.sliding_rate_density[c] /= volume;
    f.rotational_energy_density[c] /= volume;
    f.dissipated_sliding_density[c] /= volume;
    f.dissipated_rolling_density[c] /= volume;
    if (f.count[c] == 0) {
      f.velocity_x[c] = f.velocity_z[c] = f.rotation_rate_y[c] = f.rotation_rate[c] = kNaN;
      continue;
    }
    const double k = static_cast<double>(f.count[c]);
    f.rotation_rate_y[c] /= k;
    f.rotation_rate[c] /= k;
    // Massless particles (a frame without masses) fall back to NaN velocities rather than 0/0 noise.
    f.velocity_x[c] = mass[c] > 0.0 ? f.velocity_x[c] / mass[c] : kNaN;
    f.velocity_z[c] = mass[c] > 0.0 ? f.velocity_z[c] / mass[c] : kNaN;
  }
  return f;
}

Profile column_profile(const PlaneField& field, int ix) {
  const GridSpec& g = field.grid;
  Profile p;
  p.x0 = g.x0 + ix * g.dx();
  p.x1 = p.x0 + g.dx();
  p.shear_plane_z = field.shear_plane_z;
  for (int iz = 0; iz < g.nz; ++iz) {
    const std::size_t c = g.index(ix, iz);
    p.z.push_back(g.z_centre(iz));
    p.count.push_back(field.count[c]);
    p.solid_fraction.push_back(field.solid_fraction[c]);
    p.velocity_x.push_back(field.velocity_x[c]);
    p.velocity_z.push_back(field.velocity_z[c]);
    p.rotation_rate_y.push_back(field.rotation_rate_y[c]);
    p.rotation_rate.push_back(field.rotation_rate[c]);
    p.sliding_rate_density.push_back(field.sliding_rate_density[c]);
    p.rotational_energy_density.push_back(field.rotational_energy_density[c]);
  }
  return p;
}

Profile height_profile(const MicroFrame& frame, double x0, double x1, double z0, double z1, int nz) {
  return column_profile(plane_field(frame, GridSpec{x0, x1, z0, z1, 1, nz}), 0);
}

Profile height_profile(const MicroFrame& frame, double bin_m) {
  const XRange xr = shear_overlap(frame);
  const ZBins zb = height_bins(frame, bin_m);
  return height_profile(frame, xr.x0, xr.x1, zb.z0, zb.z1, zb.nz);
}

std::string plane_field_csv(const PlaneField& f) {
  std::string out =
      "x_m,z_m,count,solid_fraction,velocity_x_m_s,velocity_z_m_s,rotation_rate_y_rad_s,rotation_rate_rad_s,"
      "sliding_rate_density_w_m3,rotational_energy_density_j_m3,dissipated_sliding_density_j_m3,"
      "dissipated_rolling_density_j_m3\n";
  const GridSpec& g = f.grid;
  for (int iz = 0; iz < g.nz; ++iz) {
    for (int ix = 0; ix < g.nx; ++ix) {
      const std::size_t c = g.index(ix, iz);
      fmt::format_to(std::back_inserter(out), "{:.9g},{:.9g},{}", g.x_centre(ix), g.z_centre(iz), f.count[c]);
      for (const double v : {f.solid_fraction[c], f.velocity_x[c], f.velocity_z[c], f.rotation_rate_y[c],
                             f.rotation_rate[c], f.sliding_rate_density[c], f.rotational_energy_density[c],
                             f.dissipated_sliding_density[c], f.dissipated_rolling_density[c]})
        append(out, v);
      out += '\n';
    }
  }
  return out;
}

std::string profile_csv(const Profile& p) {
  std::string out =
      "z_m,count,solid_fraction,velocity_x_m_s,velocity_z_m_s,rotation_rate_y_rad_s,rotation_rate_rad_s,"
      "sliding_rate_density_w_m3,rotational_energy_density_j_m3\n";
  for (std::size_t k = 0; k < p.z.size(); ++k) {
    fmt::format_to(std::back_inserter(out), "{:.9g},{}", p.z[k], p.count[k]);
    for (const double v : {p.solid_fraction[k], p.velocity_x[k], p.velocity_z[k], p.rotation_rate_y[k],
                           p.rotation_rate[k], p.sliding_rate_density[k], p.rotational_energy_density[k]})
      append(out, v);
    out += '\n';
  }
  return out;
}

}  // namespace sigran
