// The shear band's centre, thickness and extent along x from height profiles (definitions in band.hpp).
// Every measure works on the profile's non-empty bins as a piecewise-linear curve in z.
#include "sigran/micro/band.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <stdexcept>

namespace sigran {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A profile quantity on its non-empty bins, z increasing.
struct Curve {
  std::vector<double> z, y;
  std::size_t size() const { return z.size(); }
};

// Bins holding fewer than half the median population are left out: the partial layer of grains under
// the platen (or on the floor) is a handful of grains whose mean spin is noise, and it would otherwise
// pass for the band's rotation peak.
template <class F>
Curve curve_of(const Profile& p, F value) {
  std::vector<std::size_t> filled;
  for (const std::size_t n : p.count)
    if (n > 0) filled.push_back(n);
  std::size_t min_count = 1;
  if (!filled.empty()) {
    std::nth_element(filled.begin(), filled.begin() + static_cast<std::ptrdiff_t>(filled.size() / 2), filled.end());
    min_count = std::max<std::size_t>(1, filled[filled.size() / 2] / 2);
  }
  Curve c;
  for (std::size_t k = 0; k < p.z.size(); ++k) {
    const double y = value(k);
    if (p.count[k] < min_count || !std::isfinite(y)) continue;
    c.z.push_back(p.z[k]);
    c.y.push_back(y);
  }
  return c;
}

// Heights where the curve crosses `level`, increasing. A bin sitting exactly on the level counts once.
std::vector<double> crossings(const Curve& c, double level) {
  std::vector<double> out;
  for (std::size_t k = 0; k + 1 < c.size(); ++k) {
    const double a = c.y[k] - level, b = c.y[k + 1] - level;
    if (a == 0.0) {
      out.push_back(c.z[k]);
    } else if ((a < 0.0) != (b < 0.0) && b != 0.0) {
      out.push_back(c.z[k] + a / (a - b) * (c.z[k + 1] - c.z[k]));
    }
  }
  if (c.size() > 0 && c.y.back() == level) out.push_back(c.z.back());
  return out;
}

// The curve at z: linear between bins, the end values beyond the end bins.
double value_at(const Curve& c, double z) {
  if (z <= c.z.front()) return c.y.front();
  if (z >= c.z.back()) return c.y.back();
  const auto it = std::upper_bound(c.z.begin(), c.z.end(), z);
  const std::size_t k = static_cast<std::size_t>(it - c.z.begin());
  const double t = (z - c.z[k - 1]) / (c.z[k] - c.z[k - 1]);
  return c.y[k - 1] + t * (c.y[k] - c.y[k - 1]);
}

void finish(BandMeasure& m, double d50) {
  m.thickness_m = m.upper_m - m.lower_m;
  m.centre_d50 = m.centre_m / d50;
  m.thickness_d50 = m.thickness_m / d50;
  m.found = std::isfinite(m.centre_m) && std::isfinite(m.thickness_m);
}

// Velocity definition (band.hpp): u = 0.5 crossing nearest the shear plane, 10-90 % edges around it.
BandMeasure velocity_band(const Curve& u, double shear_plane_z, double d50) {
  BandMeasure m{kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, false};
  const std::vector<double> half = crossings(u, 0.5);
  if (half.empty()) return m;
  m.centre_m = *std::min_element(half.begin(), half.end(), [&](double a, double b) {
    return std::abs(a - shear_plane_z) < std::abs(b - shear_plane_z);
  });
  for (const double z : crossings(u, 0.9))
    if (z <= m.centre_m) m.lower_m = z;  // increasing: the last one below is the nearest
  for (const double z : crossings(u, 0.1)) {
    if (z >= m.centre_m) {
      m.upper_m = z;
      break;
    }
  }
  finish(m, d50);
  return m;
}

// Rotation definition (band.hpp): centroid and FWHM of the peak of r above its median.
BandMeasure rotation_band(const Curve& r, double d50, double& baseline, double& peak) {
  BandMeasure m{kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, false};
  baseline = peak = kNaN;
  const std::size_t n = r.size();
  if (n < 3) return m;
  std::vector<double> sorted = r.y;
  std::sort(sorted.begin(), sorted.end());
  baseline = n % 2 == 1 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  const std::size_t kp = static_cast<std::size_t>(std::max_element(r.y.begin(), r.y.end()) - r.y.begin());
  peak = r.y[kp];
  const double half = 0.5 * (peak - baseline);
  if (!(half > 0.0)) return m;
  std::size_t a = kp, b = kp;  // the band region: [a, b]
  while (a > 0 && r.y[a - 1] - baseline > half) --a;
  while (b + 1 < n && r.y[b + 1] - baseline > half) ++b;
  double sum = 0.0, moment = 0.0;
  for (std::size_t k = a; k <= b; ++k) {
    sum += r.y[k] - baseline;
    moment += (r.y[k] - baseline) * r.z[k];
  }
  m.centre_m = moment / sum;
  const double level = baseline + half;
  const auto edge = [&](std::size_t out, std::size_t in) {
    return r.z[out] + (level - r.y[out]) / (r.y[in] - r.y[out]) * (r.z[in] - r.z[out]);
  };
  if (a > 0) m.lower_m = edge(a - 1, a);
  if (b + 1 < n) m.upper_m = edge(b + 1, b);
  finish(m, d50);
  return m;
}

}  // namespace

BandReport measure_band(const Profile& profile, double v, double d50) {
  BandReport rep;
  const Curve u = curve_of(profile, [&](std::size_t k) { return profile.velocity_x[k] / v; });
  rep.velocity = velocity_band(u, profile.shear_plane_z, d50);
  const Curve r = curve_of(profile, [&](std::size_t k) { return std::abs(profile.rotation_rate_y[k]); });
  rep.rotation = rotation_band(r, d50, rep.rotation_baseline_rad_s, rep.rotation_peak_rad_s);
  return rep;
}

BandExtent band_extent(const MicroFrame& frame, double v, double d50, int ncol,
                       const ExtentOptions& options) {
  if (!(d50 > 0.0) || !(options.bin_d50 > 0.0) || !(options.min_column_d50 > 0.0))
    throw std::invalid_argument(
        fmt::format("band extent: d50 {} m, bin {} d50 and column {} d50 must be positive", d50,
                    options.bin_d50, options.min_column_d50));
  BandExtent ext;
  const XRange xr = shear_overlap(frame);
  ext.x0 = xr.x0;
  ext.x1 = xr.x1;
  const double length = xr.x1 - xr.x0;
  if (ncol <= 0)
    ncol = std::max(1, static_cast<int>(std::floor(length / (options.min_column_d50 * d50) + 1e-9)));
  ext.column_width_m = length / ncol;
  ext.window_m = options.window_d50 * d50;
  if (!(length > 0.0)) return ext;

  const ZBins zb = height_bins(frame, options.bin_d50 * d50);
  const PlaneField field = plane_field(frame, GridSpec{xr.x0, xr.x1, zb.z0, zb.z1, ncol, zb.nz});
  for (int ix = 0; ix < ncol; ++ix) {
    const Profile p = column_profile(field, ix);
    const Curve u = curve_of(p, [&](std::size_t k) { return p.velocity_x[k] / v; });
    BandColumn col;
    col.x0 = p.x0;
    col.x1 = p.x1;
    for (const std::size_t c : p.count) col.count += c;
    const BandMeasure m = velocity_band(u, p.shear_plane_z, d50);
    col.centre_m = m.centre_m;
    col.thickness_m = m.thickness_m;
    col.thickness_d50 = m.thickness_d50;
    col.jump_fraction = std::isfinite(m.centre_m) ? value_at(u, m.centre_m - 0.5 * ext.window_m) -
                                                        value_at(u, m.centre_m + 0.5 * ext.window_m)
                                                  : kNaN;
    col.localised = col.jump_fraction >= options.min_jump_fraction;  // false for NaN
    ext.columns.push_back(col);
  }

  std::size_t localised = 0;
  for (const BandColumn& c : ext.columns) localised += c.localised ? 1 : 0;
  std::size_t left = 0, right = 0;
  while (left < ext.columns.size() && ext.columns[left].localised) ++left;
  while (right < ext.columns.size() && ext.columns[ext.columns.size() - 1 - right].localised) ++right;
  ext.localised_m = static_cast<double>(localised) * ext.column_width_m;
  ext.left_localised_m = static_cast<double>(left) * ext.column_width_m;
  ext.right_localised_m = static_cast<double>(right) * ext.column_width_m;
  ext.extent = ext.localised_m / length;
  return ext;
}

std::string band_extent_csv(const BandExtent& e) {
  std::string out = "x0_m,x1_m,count,centre_m,thickness_m,thickness_d50,jump_fraction,localised\n";
  for (const BandColumn& c : e.columns)
    fmt::format_to(std::back_inserter(out), "{:.9g},{:.9g},{},{:.9g},{:.9g},{:.9g},{:.9g},{}\n", c.x0, c.x1,
                   c.count, c.centre_m, c.thickness_m, c.thickness_d50, c.jump_fraction, c.localised ? 1 : 0);
  return out;
}

}  // namespace sigran
