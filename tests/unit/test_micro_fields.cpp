// Micro-scale analysis of direct shear frames on synthetic frames with known answers: grid fields and
// profiles (solid fraction of a cubic lattice, mass-weighted means, densities), the shear band from tanh
// velocity and Gaussian rotation profiles, its extent along x, and the contact-normal fabric.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "sigran/micro/band.hpp"
#include "sigran/micro/fabric.hpp"
#include "sigran/micro/fields.hpp"

using namespace sigran;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDensity = 2450.0;  // kg/m^3

void add_particle(MicroFrame& f, Vec3 x, double r, Vec3 v = {}, Vec3 w = {}) {
  f.position.push_back(x);
  f.velocity.push_back(v);
  f.angular_velocity.push_back(w);
  f.rotation.push_back({});
  f.radius.push_back(r);
  f.mass.push_back(kDensity * 4.0 / 3.0 * kPi * r * r * r);
  f.coordination.push_back(0);
  f.dissipated_sliding.push_back(0.0);
  f.dissipated_rolling.push_back(0.0);
  f.sliding_rate.push_back(0.0);
  f.rotational_energy.push_back(0.0);
}

// A simple cubic lattice of touching spheres of diameter a filling x in [x0, x0 + nx a], y in [0, ny a],
// z in [0, nz a]; velocity and spin given as functions of the centre.
MicroFrame lattice(double a, int nx, int ny, int nz, double x0 = 0.0,
                   const std::function<Vec3(const Vec3&)>& velocity = {},
                   const std::function<Vec3(const Vec3&)>& spin = {}) {
  MicroFrame f;
  f.length = nx * a;
  f.width = ny * a;
  f.lower_height = 0.5 * nz * a;
  f.periodic_width = true;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Vec3 x{x0 + (i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a};
        add_particle(f, x, 0.5 * a, velocity ? velocity(x) : Vec3{}, spin ? spin(x) : Vec3{});
      }
  return f;
}

// u(z) = (1 - tanh((z - zc) / w)) / 2: 1 below the band, 0 above; 10-90 % width 2 w atanh(0.8).
double tanh_band(double z, double zc, double w) { return 0.5 * (1.0 - std::tanh((z - zc) / w)); }

ContactRecord contact(Vec3 n, double force, int32_t j = 1) {
  ContactRecord c;
  c.i = 0;
  c.j = j;
  c.normal = n * (1.0 / norm(n));
  c.normal_force = c.normal * force;
  return c;
}

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (const char c : s) n += c == '\n' ? 1 : 0;
  return n;
}

}  // namespace

// ---- fields ----------------------------------------------------------------------------------------

TEST(MicroFields, CubicLatticeSolidFractionIsPiOverSix) {
  const double a = 1e-3;
  const MicroFrame f = lattice(a, 12, 3, 8);
  // Cells 2a x 4a (multiples of the spacing): every sphere lies whole in one cell, so the sphere-volume
  // rule is exact: pi/6 in every cell.
  const PlaneField pf = plane_field(f, GridSpec{0.0, 12 * a, 0.0, 8 * a, 6, 2});
  ASSERT_EQ(pf.count.size(), 12u);
  for (std::size_t c = 0; c < pf.count.size(); ++c) {
    EXPECT_EQ(pf.count[c], 2u * 3u * 4u);
    EXPECT_NEAR(pf.solid_fraction[c], kPi / 6.0, 1e-12);
  }
  // The default grid: the shear plane (z = 4a) is a cell boundary, cells of 2a.
  const GridSpec g = frame_grid(f, 2 * a);
  EXPECT_EQ(g.nx, 6);
  EXPECT_EQ(g.nz, 4);
  EXPECT_NEAR(g.z1, 8 * a, 1e-15);
  const PlaneField pd = plane_field(f, g);
  for (const double phi : pd.solid_fraction) EXPECT_NEAR(phi, kPi / 6.0, 1e-12);
}

TEST(MicroFields, MassWeightedMeansAndDensities) {
  MicroFrame f;
  f.length = 4e-3;
  f.width = 2e-3;
  f.lower_height = 2e-3;
  // Cell (0, 0) of a 2 x 2 grid of 2 mm cells: a small and a large grain (mass ratio 8).
  add_particle(f, {0.5e-3, 1e-3, 0.5e-3}, 0.25e-3, {1.0, 0, 0.1}, {0, -2.0, 0});
  add_particle(f, {1.5e-3, 1e-3, 1.5e-3}, 0.5e-3, {2.0, 0, 0.0}, {3.0, 4.0, 0});
  f.sliding_rate = {0.3, 0.5};
  f.rotational_energy = {1e-6, 2e-6};
  f.dissipated_sliding = {4e-6, 1e-6};
  f.dissipated_rolling = {1e-7, 0.0};
  // Cell (1, 1) and one grain outside the grid (ignored).
  add_particle(f, {3e-3, 1e-3, 3e-3}, 0.5e-3, {-1.0, 0, 0}, {0, 1.0, 0});
  add_particle(f, {5e-3, 1e-3, 3e-3}, 0.5e-3, {9.0, 0, 0}, {0, 9.0, 0});
  const PlaneField pf = plane_field(f, GridSpec{0.0, 4e-3, 0.0, 4e-3, 2, 2});
  const std::size_t c00 = pf.grid.index(0, 0), c11 = pf.grid.index(1, 1), c10 = pf.grid.index(1, 0);
  const double volume = 2e-3 * 2e-3 * 2e-3;
  EXPECT_EQ(pf.count[c00], 2u);
  EXPECT_NEAR(pf.velocity_x[c00], (1.0 * 1.0 + 8.0 * 2.0) / 9.0, 1e-12);  // mass-weighted, not 1.5
  EXPECT_NEAR(pf.velocity_z[c00], 0.1 / 9.0, 1e-12);
  EXPECT_NEAR(pf.rotation_rate_y[c00], (-2.0 + 4.0) / 2.0, 1e-12);                // number mean
  EXPECT_NEAR(pf.rotation_rate[c00], (2.0 + 5.0) / 2.0, 1e-12);                   // mean |w|
  EXPECT_NEAR(pf.sliding_rate_density[c00], 0.8 / volume, 1e-12 * 0.8 / volume);  // 1e8 W/m^3: relative
  EXPECT_NEAR(pf.rotational_energy_density[c00], 3e-6 / volume, 1e-12 * 3e-6 / volume);
  EXPECT_NEAR(pf.dissipated_sliding_density[c00], 5e-6 / volume, 1e-12 * 5e-6 / volume);
  EXPECT_NEAR(pf.dissipated_rolling_density[c00], 1e-7 / volume, 1e-12 * 1e-7 / volume);
  const double vol00 = 4.0 / 3.0 * kPi * (std::pow(0.25e-3, 3) + std::pow(0.5e-3, 3));
  EXPECT_NEAR(pf.solid_fraction[c00], vol00 / volume, 1e-12);
  EXPECT_EQ(pf.count[c11], 1u);
  EXPECT_NEAR(pf.velocity_x[c11], -1.0, 1e-12);
  EXPECT_EQ(pf.count[c10], 0u);  // empty: NaN means, zero densities
  EXPECT_TRUE(std::isnan(pf.velocity_x[c10]));
  EXPECT_TRUE(std::isnan(pf.rotation_rate_y[c10]));
  EXPECT_EQ(pf.solid_fraction[c10], 0.0);
  EXPECT_EQ(pf.sliding_rate_density[c10], 0.0);

  const std::string csv = plane_field_csv(pf);
  EXPECT_EQ(csv.rfind("x_m,z_m,count,solid_fraction,velocity_x_m_s,", 0), 0u);
  EXPECT_NE(csv.find("sliding_rate_density_w_m3"), std::string::npos);
  EXPECT_EQ(lines(csv), 1u + 4u);
  EXPECT_NE(csv.find("nan"), std::string::npos);
}

TEST(MicroFields, ProfileOverTheOverlap) {
  const double a = 1e-3, d = 3e-3;
  // Upper half (z > 4 mm) over [0, 20 mm], lower half shifted by d over [3, 23 mm]; the default profile
  // takes only x in the overlap [d, L] = [3, 20 mm].
  MicroFrame f = lattice(a, 23, 2, 8);
  f.length = 20 * a;
  f.shear_displacement = d;
  MicroFrame g = f;
  g.position.clear();
  g.velocity.clear();
  g.angular_velocity.clear();
  g.radius.clear();
  g.mass.clear();
  g.sliding_rate.clear();
  g.rotational_energy.clear();
  g.dissipated_sliding.clear();
  g.dissipated_rolling.clear();
  for (std::size_t p = 0; p < f.size(); ++p) {
    const Vec3 x = f.position[p];
    const bool lower = x.z < f.lower_height;
    if (lower ? x.x < d : x.x > f.length) continue;  // the empty corners
    g.position.push_back(x);
    g.velocity.push_back({lower ? 0.01 : 0.0, 0, 0});
    g.angular_velocity.push_back({});
    g.radius.push_back(f.radius[p]);
    g.mass.push_back(f.mass[p]);
    g.sliding_rate.push_back(1e-3);
    g.rotational_energy.push_back(0.0);
    g.dissipated_sliding.push_back(0.0);
    g.dissipated_rolling.push_back(0.0);
  }
  const XRange xr = shear_overlap(g);
  EXPECT_DOUBLE_EQ(xr.x0, d);
  EXPECT_DOUBLE_EQ(xr.x1, 20 * a);
  const Profile p = height_profile(g, 2 * a);
  ASSERT_EQ(p.z.size(), 4u);
  EXPECT_NEAR(p.z[0], a, 1e-15);
  EXPECT_NEAR(p.z[3], 7 * a, 1e-15);
  const double volume = 17 * a * 2 * a * 2 * a;
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(p.count[k], 17u * 2u * 2u);  // x = 3.5 .. 19.5 mm
    EXPECT_NEAR(p.solid_fraction[k], kPi / 6.0, 1e-12);
    EXPECT_NEAR(p.velocity_x[k], k < 2 ? 0.01 : 0.0, 1e-15);
    EXPECT_NEAR(p.sliding_rate_density[k], 68 * 1e-3 / volume, 1e-12 * 68 * 1e-3 / volume);
  }
  const std::string csv = profile_csv(p);
  EXPECT_EQ(csv.rfind("z_m,count,solid_fraction,velocity_x_m_s,", 0), 0u);
  EXPECT_EQ(lines(csv), 5u);
  // The whole-box grid reaches L + d and shows the empty corners.
  const GridSpec grid = frame_grid(g, a);
  EXPECT_NEAR(grid.x1, 23 * a, 1e-15);
  const PlaneField pf = plane_field(g, grid);
  EXPECT_EQ(pf.count[pf.grid.index(0, 0)], 0u);
  EXPECT_EQ(pf.count[pf.grid.index(22, 7)], 0u);
  EXPECT_EQ(pf.count[pf.grid.index(22, 0)], 2u);
}

// ---- band ------------------------------------------------------------------------------------------

TEST(MicroBand, VelocityBandOfATanhProfile) {
  const double d50 = 1e-3, v = 0.02, zc = 10.3e-3, w = 1.5e-3;
  const MicroFrame f = lattice(d50, 20, 3, 20, 0.0, [&](const Vec3& x) {
    return Vec3{v * tanh_band(x.z, zc, w), 0, 0};
  });
  const double expected = 2.0 * w * std::atanh(0.8);
  for (const double bin : {1e-3, 2e-3}) {
    const Profile p = height_profile(f, bin);
    const BandReport rep = measure_band(p, v, d50);
    ASSERT_TRUE(rep.velocity.found) << bin;
    // Linear interpolation between bin means: the centre within half a bin, the width within a bin.
    EXPECT_NEAR(rep.velocity.centre_m, zc, 0.5 * bin);
    EXPECT_NEAR(rep.velocity.thickness_m, expected, bin);
    EXPECT_NEAR(rep.velocity.centre_d50, zc / d50, 0.5 * bin / d50);
    EXPECT_NEAR(rep.velocity.thickness_d50, expected / d50, bin / d50);
    EXPECT_LT(rep.velocity.lower_m, zc);
    EXPECT_GT(rep.velocity.upper_m, zc);
  }
  // With one lattice layer per bin the bin means are the exact u at the bin centres, and the only error is
  // the chord's: tiny at the centre (tanh is linear there to third order), about a fifth of a bin at the
  // 10 % and 90 % edges, where the profile curves most.
  const BandReport fine = measure_band(height_profile(f, 1e-3), v, d50);
  EXPECT_NEAR(fine.velocity.centre_m, zc, 0.02e-3);
  EXPECT_NEAR(fine.velocity.thickness_m, expected, 0.25e-3);
  // No spin: no rotation band.
  EXPECT_FALSE(fine.rotation.found);
}

TEST(MicroBand, VelocityCentreNearestTheShearPlaneAndMissingEdges) {
  Profile p;
  p.shear_plane_z = 6.8;
  // u crosses 0.5 five times, at z = 3.0, 4.81, 7.0, 10.33 and 11.0: the centre is the one nearest the
  // plane, 7.0.
  const std::vector<double> u = {1.0, 1.0, 0.8, 0.2, 0.3, 0.95, 1.0, 0.0, 0.0, 0.0, 0.6, 0.4};
  for (std::size_t k = 0; k < u.size(); ++k) {
    p.z.push_back(static_cast<double>(k) + 0.5);
    p.count.push_back(1);
    p.velocity_x.push_back(2.0 * u[k]);
    p.rotation_rate_y.push_back(0.0);
  }
  const BandReport rep = measure_band(p, 2.0, 1.0);
  EXPECT_TRUE(rep.velocity.found);
  EXPECT_NEAR(rep.velocity.centre_m, 7.0, 1e-12);       // between 6.5 (u = 1) and 7.5 (u = 0)
  EXPECT_NEAR(rep.velocity.lower_m, 6.5 + 0.1, 1e-12);  // u = 0.9 between 6.5 and 7.5 (not 2.0 or 5.42)
  EXPECT_NEAR(rep.velocity.upper_m, 7.5 - 0.1, 1e-12);
  EXPECT_NEAR(rep.velocity.thickness_m, 0.8, 1e-12);
  // An empty bin is skipped, not read as u = 0.
  p.count[7] = 0;
  p.velocity_x[7] = std::nan("");
  const BandReport skip = measure_band(p, 2.0, 1.0);
  EXPECT_NEAR(skip.velocity.centre_m, 6.5 + 0.5 / 1.0 * 2.0, 1e-12);  // between 6.5 (1) and 8.5 (0)
  // u never reaches 0.1 above the centre: the thickness is not found, the centre still is.
  Profile q = p;
  q.count[7] = 1;
  for (std::size_t k = 7; k < u.size(); ++k) q.velocity_x[k] = 2.0 * 0.3;
  const BandReport part = measure_band(q, 2.0, 1.0);
  EXPECT_FALSE(part.velocity.found);
  EXPECT_TRUE(std::isfinite(part.velocity.centre_m));
  EXPECT_TRUE(std::isnan(part.velocity.thickness_m));
}

TEST(MicroBand, RotationBandOfAGaussianPeak) {
  const double d50 = 1e-3, v = 0.02, zc = 9.6e-3, sigma = 1.2e-3;
  const double base = 0.5, amplitude = 10.0;  // rad/s
  const MicroFrame f = lattice(
      d50, 10, 3, 24, 0.0,
      [&](const Vec3& x) {
        return Vec3{v * tanh_band(x.z, zc, 1e-3), 0, 0};
      },
      [&](const Vec3& x) {
        // Negative: the sense of the shear (v_x falls with z); the measure uses |mean w_y|.
        const double s = (x.z - zc) / sigma;
        return Vec3{0.3 * std::sin(1e4 * x.x), -(base + amplitude * std::exp(-0.5 * s * s)), 0};
      });
  const double fwhm = 2.0 * std::sqrt(2.0 * std::log(2.0)) * sigma;
  EXPECT_NEAR(fwhm, 2.3548 * sigma, 1e-4 * sigma);
  for (const double bin : {1e-3, 2e-3}) {
    const BandReport rep = measure_band(height_profile(f, bin), v, d50);
    ASSERT_TRUE(rep.rotation.found) << bin;
    EXPECT_NEAR(rep.rotation_baseline_rad_s, base, 0.05);  // most bins lie in the rigid halves
    EXPECT_NEAR(rep.rotation.centre_m, zc, 0.5 * bin);
    EXPECT_NEAR(rep.rotation.thickness_m, fwhm, bin);
    EXPECT_NEAR(rep.rotation.thickness_d50, fwhm / d50, bin / d50);
    EXPECT_NEAR(rep.rotation.centre_d50, zc / d50, 0.5 * bin / d50);
  }
}

TEST(MicroBand, SparseTopLayerIsNotTheBand) {
  // The Gaussian band of the test above, plus three grains spinning fast in a partial layer on top (the
  // grains rolling under the platen): the band stays where it is, the sparse bin is left out.
  const double d50 = 1e-3, v = 0.02, zc = 9.6e-3, sigma = 1.2e-3;
  MicroFrame f = lattice(
      d50, 10, 3, 24, 0.0, [&](const Vec3& x) { return Vec3{v * tanh_band(x.z, zc, 1e-3), 0, 0}; },
      [&](const Vec3& x) {
        const double s = (x.z - zc) / sigma;
        return Vec3{0, -(0.5 + 10.0 * std::exp(-0.5 * s * s)), 0};
      });
  const double top = sample_top(f);
  for (int k = 0; k < 3; ++k) {
    f.position.push_back({(2 + 3 * k) * d50, 1.5 * d50, top + 0.5 * d50});
    f.velocity.push_back({});
    f.angular_velocity.push_back({0, -100.0, 0});  // ten times the band's peak
    f.rotation.push_back({});
    f.radius.push_back(0.5 * d50);
    f.mass.push_back(f.mass.back());
    f.coordination.push_back(1);
    f.dissipated_sliding.push_back(0);
    f.dissipated_rolling.push_back(0);
    f.sliding_rate.push_back(0);
    f.rotational_energy.push_back(0);
  }
  const BandReport rep = measure_band(height_profile(f, d50), v, d50);
  ASSERT_TRUE(rep.rotation.found);
  EXPECT_NEAR(rep.rotation.centre_m, zc, 0.5 * d50);
  EXPECT_LT(rep.rotation_peak_rad_s, 11.0);  // the band's peak, not the sparse layer's 100 rad/s
}

TEST(MicroBand, ExtentOfABandGrownFromBothWalls) {
  const double d50 = 1e-3, v = 0.01, length = 40e-3, height = 20e-3;
  // Localised (a tanh band 2.2 d50 wide at mid-height) in the left and right 30 % of the length; uniform
  // shear over the whole height (u = 1 - z / H) in the middle 40 %.
  const auto u = [&](const Vec3& x) {
    const bool band = x.x < 0.3 * length || x.x > 0.7 * length;
    return Vec3{v * (band ? tanh_band(x.z, 10e-3, 1e-3) : 1.0 - x.z / height), 0, 0};
  };
  const MicroFrame f = lattice(d50, 40, 3, 20, 0.0, u);
  const double band_width = 2.0 * 1e-3 * std::atanh(0.8);

  // Ten 4 mm columns (the default: 4 d50 at least): the boundaries fall on 30 % and 70 %.
  const BandExtent e = band_extent(f, v, d50);
  ASSERT_EQ(e.columns.size(), 10u);
  EXPECT_NEAR(e.column_width_m, 4e-3, 1e-15);
  EXPECT_NEAR(e.window_m, 6e-3, 1e-15);
  EXPECT_NEAR(e.extent, 0.6, 1e-12);
  EXPECT_NEAR(e.left_localised_m, 12e-3, 1e-12);
  EXPECT_NEAR(e.right_localised_m, 12e-3, 1e-12);
  for (std::size_t c = 0; c < 10; ++c) {
    const BandColumn& col = e.columns[c];
    const bool band = c < 3 || c >= 7;
    EXPECT_EQ(col.localised, band) << c;
    EXPECT_EQ(col.count, 4u * 3u * 20u);
    EXPECT_NEAR(col.centre_m, 10e-3, 0.5e-3) << c;
    // Per-column 10-90 % thickness, within a bin (1 d50): 2.2 d50 in the band, 0.8 H = 16 d50 outside.
    EXPECT_NEAR(col.thickness_m, band ? band_width : 0.8 * height, 1e-3) << c;
    // Uniform shear over H puts W / H = 6 / 20 of the jump in the window.
    EXPECT_NEAR(col.jump_fraction, band ? std::tanh(3.0) : 0.3, band ? 0.02 : 1e-9) << c;
  }
  const std::string csv = band_extent_csv(e);
  EXPECT_EQ(csv.rfind("x0_m,x1_m,count,centre_m,thickness_m,thickness_d50,jump_fraction,localised\n", 0), 0u);
  EXPECT_EQ(lines(csv), 11u);

  // Seven columns (5.7 mm) that do not fall on the boundaries: right within one column width.
  const BandExtent e7 = band_extent(f, v, d50, 7);
  ASSERT_EQ(e7.columns.size(), 7u);
  EXPECT_NEAR(e7.extent, 0.6, e7.column_width_m / length);
  EXPECT_NEAR(e7.left_localised_m, 12e-3, e7.column_width_m);
  EXPECT_NEAR(e7.right_localised_m, 12e-3, e7.column_width_m);

  // A stricter window (2 d50: tanh(1) = 0.76 of the jump) leaves no column localised.
  ExtentOptions strict;
  strict.window_d50 = 2.0;
  const BandExtent none = band_extent(f, v, d50, 10, strict);
  EXPECT_EQ(none.extent, 0.0);
  EXPECT_EQ(none.left_localised_m, 0.0);
  EXPECT_EQ(none.right_localised_m, 0.0);
}

TEST(MicroBand, FullScaleFrameIsAnalysed) {
  // 100 000 particles and 250 000 contacts, the size of the paper's sample: every measure is defined
  // (speed is the benchmarks' business, not a unit test's).
  const double d50 = 1e-3;
  MicroFrame f = lattice(d50, 100, 25, 40, 0.0, [&](const Vec3& x) {
    return Vec3{0.01 * tanh_band(x.z, 20e-3, 2e-3), 0, 0};
  });
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int k = 0; k < 250000; ++k)
    f.contacts.push_back(contact({g(rng), g(rng), g(rng)}, 1.0 + 0.1 * (k % 7)));
  const PlaneField pf = plane_field(f, frame_grid(f, 2 * d50));
  const BandReport rep = measure_band(height_profile(f, d50), 0.01, d50);
  const BandExtent e = band_extent(f, 0.01, d50);
  const FabricReport fr = fabric(f);
  EXPECT_EQ(pf.count.size(), 50u * 20u);
  EXPECT_TRUE(rep.velocity.found);
  EXPECT_NEAR(e.extent, 1.0, 1e-12);
  EXPECT_EQ(fr.all.contacts, 250000u);
}

// ---- fabric ----------------------------------------------------------------------------------------

TEST(MicroFabric, IsotropicNormals) {
  MicroFrame f;
  for (int k = 0; k < 4; ++k)
    for (const Vec3 n :
         {Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{0, 0, 1}, Vec3{-1, 0, 0}, Vec3{0, -1, 0}, Vec3{0, 0, -1}})
      f.contacts.push_back(contact(n, 1.0 + k));
  const FabricReport axes = fabric(f);
  EXPECT_EQ(axes.all.contacts, 24u);
  for (const double e : axes.all.eigenvalues) EXPECT_NEAR(e, 1.0 / 3.0, 1e-14);
  EXPECT_NEAR(axes.all.anisotropy, 0.0, 1e-12);
  EXPECT_NEAR(axes.all.principal_difference, 0.0, 1e-14);

  // Uniform random normals: the tensor's entries scatter by about sqrt(4/45 / N) = 7e-4 (N = 2e5), the
  // anisotropy by 7.5 times that per entry.
  MicroFrame r;
  std::mt19937 rng(42);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int k = 0; k < 200000; ++k) r.contacts.push_back(contact({g(rng), g(rng), g(rng)}, 1.0));
  const FabricReport rand = fabric(r);
  for (const double e : rand.all.eigenvalues) EXPECT_NEAR(e, 1.0 / 3.0, 5e-3);
  EXPECT_LT(rand.all.anisotropy, 0.05);
  EXPECT_NEAR(rand.all.eigenvalues[0] + rand.all.eigenvalues[1] + rand.all.eigenvalues[2], 1.0, 1e-12);
}

TEST(MicroFabric, NormalsAt45DegreesInTheShearPlane) {
  MicroFrame f;
  for (int k = 0; k < 10; ++k) f.contacts.push_back(contact(k % 2 ? Vec3{1, 0, 1} : Vec3{-1, 0, -1}, 1.0));
  f.contacts.push_back(contact({0, 0, 1}, 50.0, -3));  // a wall contact: not counted
  const FabricReport rep = fabric(f);
  const Fabric& a = rep.all;
  EXPECT_EQ(a.contacts, 10u);
  EXPECT_NEAR(rep.mean_normal_force, 1.0, 1e-14);
  EXPECT_NEAR(a.tensor[0][0], 0.5, 1e-14);
  EXPECT_NEAR(a.tensor[0][2], 0.5, 1e-14);
  EXPECT_NEAR(a.tensor[2][2], 0.5, 1e-14);
  EXPECT_NEAR(a.eigenvalues[0], 1.0, 1e-12);
  EXPECT_NEAR(a.eigenvalues[1], 0.0, 1e-12);
  EXPECT_NEAR(a.eigenvalues[2], 0.0, 1e-12);
  EXPECT_NEAR(std::abs(dot(a.directions[0], Vec3{1, 0, 1})) / std::sqrt(2.0), 1.0, 1e-12);
  EXPECT_NEAR(a.major_angle_xz_deg, 45.0, 1e-10);
  EXPECT_NEAR(a.anisotropy, 7.5, 1e-10);  // every normal on one line
  EXPECT_NEAR(a.principal_difference, 1.0, 1e-12);
  // The other diagonal reads -45; a vertical line +90 (the range is (-90, 90]).
  MicroFrame m;
  m.contacts.push_back(contact({1, 0, -1}, 1.0));
  EXPECT_NEAR(fabric(m).all.major_angle_xz_deg, -45.0, 1e-10);
  m.contacts = {contact({0, 0.5, 1}, 1.0)};
  EXPECT_NEAR(fabric(m).all.major_angle_xz_deg, 90.0, 1e-10);
}

TEST(MicroFabric, StrongAndWeakNetworks) {
  MicroFrame f;
  // Strong chains (3 N) at +45 deg, weak contacts (1 N) at -45 deg: mean 2 N.
  for (int k = 0; k < 8; ++k) {
    f.contacts.push_back(contact({1, 0, 1}, 3.0));
    f.contacts.push_back(contact({1, 0, -1}, 1.0));
  }
  f.contacts.push_back(contact({1, 0, 0}, 100.0, -1));  // wall: in neither the mean nor the fabrics
  const FabricReport rep = fabric(f);
  EXPECT_NEAR(rep.mean_normal_force, 2.0, 1e-14);
  EXPECT_EQ(rep.all.contacts, 16u);
  EXPECT_EQ(rep.strong.contacts, 8u);
  EXPECT_EQ(rep.weak.contacts, 8u);
  EXPECT_NEAR(rep.strong.major_angle_xz_deg, 45.0, 1e-10);
  EXPECT_NEAR(rep.weak.major_angle_xz_deg, -45.0, 1e-10);
  EXPECT_NEAR(rep.all.eigenvalues[0], 0.5, 1e-12);
  EXPECT_NEAR(rep.all.eigenvalues[1], 0.5, 1e-12);
  EXPECT_NEAR(rep.all.eigenvalues[2], 0.0, 1e-12);
  EXPECT_NEAR(std::abs(rep.all.directions[2].y), 1.0, 1e-12);  // the empty direction
  // An empty network: zero tensor, angle NaN.
  const FabricReport none = fabric(MicroFrame{});
  EXPECT_EQ(none.all.contacts, 0u);
  EXPECT_TRUE(std::isnan(none.strong.major_angle_xz_deg));
}

TEST(MicroFabric, JacobiSolverOnAGeneralSymmetricMatrix) {
  const std::array<std::array<double, 3>, 3> a{{{4.0, 1.0, -2.0}, {1.0, 2.0, 0.5}, {-2.0, 0.5, -3.0}}};
  const SymmetricEigen e = symmetric_eigen(a);
  EXPECT_GE(e.values[0], e.values[1]);
  EXPECT_GE(e.values[1], e.values[2]);
  EXPECT_NEAR(e.values[0] + e.values[1] + e.values[2], 3.0, 1e-12);  // the trace
  for (std::size_t k = 0; k < 3; ++k) {
    const Vec3& x = e.vectors[k];
    EXPECT_NEAR(norm(x), 1.0, 1e-12);
    for (int i = 0; i < 3; ++i) {
      const double ax = a[i][0] * x.x + a[i][1] * x.y + a[i][2] * x.z;
      EXPECT_NEAR(ax, e.values[k] * x[i], 1e-12);
    }
  }
  EXPECT_NEAR(dot(cross(e.vectors[0], e.vectors[1]), e.vectors[2]), 1.0, 1e-12);  // right-handed
}

TEST(MicroFields, RefusesEmptyGridsAndBins) {
  const MicroFrame f = lattice(1e-3, 4, 2, 4);
  EXPECT_THROW(plane_field(f, GridSpec{0.0, 4e-3, 0.0, 4e-3, 0, 2}), std::invalid_argument);
  EXPECT_THROW(plane_field(f, GridSpec{4e-3, 4e-3, 0.0, 4e-3, 2, 2}), std::invalid_argument);
  EXPECT_THROW(height_profile(f, 0.0), std::invalid_argument);
  EXPECT_THROW(band_extent(f, 0.01, 0.0), std::invalid_argument);
}
