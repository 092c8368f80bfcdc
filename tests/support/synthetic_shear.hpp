// Synthetic direct shear curves with known answers, for the analysis tests and the plotting test's series
// generator: a stress ratio that rises to a known peak and decays to a known critical value, and a platen
// that contracts to a known lowest point and then dilates at a known largest rate.
#pragma once

#include <cmath>
#include <cstddef>
#include <numbers>

#include "sigran/analysis/direct_shear_analysis.hpp"

namespace sigran::testing {

struct SyntheticShear {
  double normal_stress_pa = 200e3;
  std::size_t samples = 801;  // x = 0, 0.01 mm, ..., 8 mm
  double spacing_m = 1e-5;
  // Stress ratio: r_peak (2 s - s^2), s = x / x_peak, up to the peak (zero slope there), then
  // r_cv + (r_peak - r_cv) exp(-((x - x_peak) / decay)^2): constant to 1e-10 beyond x_peak + 4 decay.
  double r_peak = 0.68, x_peak_m = 2.0e-3, r_cv = 0.52, decay_m = 0.8e-3;
  // Vertical displacement: the parabola k ((x - x_low)^2 - x_low^2) from 0 at x = 0 down to its lowest
  // point at x_low and up again to x_join, then, joined with the same slope, the dilation
  // z_join + s_max L (tanh((x - x_steep) / L) - tanh((x_join - x_steep) / L)), steepest (slope s_max) at
  // x_steep = x_join + L and flat at the end. The parabola is symmetric about x_low over more than a
  // smoothing window, so the smoothed curve's lowest point is x_low exactly.
  double x_low_m = 0.5e-3, x_join_m = 0.9e-3, dilation_length_m = 1.0e-3,
         s_max = std::tan(10.0 * std::numbers::pi / 180.0);

  double x_steep() const { return x_join_m + dilation_length_m; }
  // The parabola's curvature that matches the tanh's slope at the join.
  double k() const {
    const double c = std::cosh((x_join_m - x_steep()) / dilation_length_m);
    return s_max / (c * c) / (2.0 * (x_join_m - x_low_m));
  }
  double ratio(double x) const {
    if (x <= x_peak_m) {
      const double s = x / x_peak_m;
      return r_peak * (2.0 * s - s * s);
    }
    const double u = (x - x_peak_m) / decay_m;
    return r_cv + (r_peak - r_cv) * std::exp(-u * u);
  }
  double z(double x) const {
    const double kk = k();
    if (x <= x_join_m) return kk * ((x - x_low_m) * (x - x_low_m) - x_low_m * x_low_m);
    const double z_join = kk * ((x_join_m - x_low_m) * (x_join_m - x_low_m) - x_low_m * x_low_m);
    const double l = dilation_length_m;
    return z_join + s_max * l * (std::tanh((x - x_steep()) / l) - std::tanh((x_join_m - x_steep()) / l));
  }
  ShearCurve curve() const {
    ShearCurve c;
    c.normal_stress_pa = normal_stress_pa;
    for (std::size_t i = 0; i < samples; ++i) {
      const double x = static_cast<double>(i) * spacing_m;
      c.shear_displacement_m.push_back(x);
      c.stress_ratio.push_back(ratio(x));
      c.vertical_displacement_m.push_back(z(x));
    }
    return c;
  }
};

}  // namespace sigran::testing
