// The shear band of a direct shear frame: its centre and thickness from the height profile of the
// horizontal velocity and of the particle rotation, and its extent along the shear direction (how far it
// has grown from the lateral walls towards the centre), in m and in d50.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "sigran/micro/fields.hpp"

namespace sigran {

// One measure of the band. found: centre and thickness both measured; otherwise the one that could not
// be is NaN (the other may still be finite). lower_m / upper_m: the band's edges (see measure_band).
struct BandMeasure {
  double centre_m = 0.0, thickness_m = 0.0;
  double centre_d50 = 0.0, thickness_d50 = 0.0;  // centre_d50: height above the box floor (z = 0), in d50
  double lower_m = 0.0, upper_m = 0.0;
  bool found = false;
};

struct BandReport {
  BandMeasure velocity, rotation;
  double rotation_baseline_rad_s = 0.0, rotation_peak_rad_s = 0.0;  // of r(z), see measure_band
};

// The band from a height profile (bins increasing in z; empty bins, NaN, and bins holding fewer than
// half the median population, the partial layers at the platen and the floor, are skipped). v: the velocity
// of the lower half along x (m/s, the upper half is held); d50: m, for the values in d50. Between bins,
// every quantity is linear in z.
//
// Velocity definition. u(z) = velocity_x(z) / v goes from about 1 (lower half) to 0 (upper half).
//  - centre: the height where u crosses 0.5; of several crossings, the one nearest the shear plane.
//  - thickness: z(u = 0.1) - z(u = 0.9), the 10-90 % width of the velocity jump, with z(0.9) the nearest
//    crossing of 0.9 below the centre (lower_m) and z(0.1) the nearest crossing of 0.1 above it (upper_m).
//    For u = (1 - tanh((z - zc) / w)) / 2 it is 2 w atanh(0.8) = 2.197 w.
// Rotation definition. r(z) = |rotation_rate_y(z)|, the magnitude of the bin's mean spin about y (the
// axis of the shear): the rigid halves translate without a mean spin, while in the band the grains
// follow the vorticity (mean w_y = (1/2) dv_x/dz). The mean of |w| would also count the random spins of
// the rattlers and of grains jostled in the rigid halves, which cancel in the mean of w_y but not in |w|:
// a higher, noisier baseline that depends on the bin population.
//  - baseline b = median of r over the profile (the rigid halves, which fill most of the height); peak
//    p = max r; the band region: the contiguous bins around the peak where r - b > (p - b) / 2.
//  - centre: the centroid of r - b over the bins of the band region.
//  - thickness: the full width at half maximum: between the heights where r - b crosses (p - b) / 2 on
//    each side of the region (lower_m, upper_m), linear between the last bin in and the first bin out.
//    For a Gaussian peak of standard deviation s it is 2 sqrt(2 ln 2) s = 2.3548 s. Not found when the
//    region reaches an end of the profile (an edge not bracketed) or the profile has no peak (p = b).
BandReport measure_band(const Profile& profile, double v, double d50);

// Extent of the band along x.
struct ExtentOptions {
  // Width of the fixed window the velocity jump must fall in, in d50 (see band_extent). 6 d50 is less
  // than half the height of the quick default sample (about 13 d50): a uniform shear over the whole
  // height puts only 6/13 = 46 % of the jump in it, and even one spread uniformly over the middle 7.5 d50
  // only just reaches 80 %, while a band with a 10-90 % width of up to 6 d50 passes. It is not a
  // calibrated band width: the extent compares the states of one test (the band's growth from the walls),
  // for which one fixed window serves; on the full-scale sample (about 20 d50 high) a wider window may fit.
  double window_d50 = 6.0;
  double min_jump_fraction = 0.8;  // of the velocity jump v, inside the window, for a localised column
  double bin_d50 = 1.0;            // height of the profile bins, in d50 (velocity means: no 2 d50 needed)
  double min_column_d50 = 4.0;     // the default column count: as many columns as are at least this wide
};

struct BandColumn {
  double x0 = 0.0, x1 = 0.0;  // m
  double centre_m = 0.0;      // the velocity band centre of the column (NaN: u never crosses 0.5)
  double thickness_m = 0.0, thickness_d50 = 0.0;  // its 10-90 % thickness (NaN: an edge not found)
  double jump_fraction = 0.0;  // u(centre - window/2) - u(centre + window/2) (NaN without a centre)
  std::size_t count = 0;       // particles in the column
  bool localised = false;
};

// Definitions. The overlap [x0, x1] (shear_overlap) is split into ncol columns of equal width (ncol <= 0:
// floor(overlap / (min_column_d50 d50)), at least 1). In each column the velocity profile over z in
// [0, sample top] (bins of bin_d50 d50, the shear plane a bin boundary: height_bins) gives its band
// centre and 10-90 % thickness as in measure_band, and its jump fraction: the part of the normalised
// velocity jump that happens inside a window of window_d50 d50 centred on the column's centre,
// u(zc - W/2) - u(zc + W/2) (u linear between bins and constant beyond the end bins). A column is
// localised when the jump fraction is at least min_jump_fraction. For a profile symmetric about its
// centre this is exactly "the 10-90 % thickness is at most W" (at the default 0.8), but it stays defined
// and less noisy when a tail of the profile never reaches 0.1 or 0.9.
//  - extent: the localised columns' total width / the overlap length (0..1).
//  - left_localised_m / right_localised_m: the width of the unbroken run of localised columns starting at
//    the left (x0) / right (x1) end of the overlap (both the whole overlap when every column is).
struct BandExtent {
  double x0 = 0.0, x1 = 0.0;  // m, the overlap
  double column_width_m = 0.0, window_m = 0.0;
  std::vector<BandColumn> columns;
  double extent = 0.0;
  double localised_m = 0.0, left_localised_m = 0.0, right_localised_m = 0.0;
};

// Throws std::invalid_argument for d50, bin_d50 or min_column_d50 <= 0.
BandExtent band_extent(const MicroFrame& frame, double v, double d50, int ncol = 0,
                       const ExtentOptions& options = {});

// One row per column, units in the header.
std::string band_extent_csv(const BandExtent& extent);

}  // namespace sigran
