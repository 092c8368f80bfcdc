// Damping ratio <-> restitution: integration of the dimensionless damped Hertz oscillator.
#include "sigran/contact/restitution.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace sigran {

namespace {
// Right-hand side of X'' = -X^1.5 - 2 beta X^0.25 X' (X >= 0).
inline double accel(double x, double v, double beta) {
  const double xp = x > 0.0 ? x : 0.0;
  const double f = std::pow(xp, 1.5) + 2.0 * beta * std::pow(xp, 0.25) * v;
  return f > 0.0 ? -f : 0.0;  // the contact force is never attractive
}
}  // namespace

double restitution_from_damping_ratio(double beta) {
  if (beta < 0.0) throw std::invalid_argument("damping ratio must be >= 0");
  if (beta == 0.0) return 1.0;
  // Undamped contact time in these units is about 3.22; 2e5 RK4 steps resolve it to ~1e-10.
  const double h = 2e-5;
  double x = 0.0, v = 1.0;
  for (int step = 0; step < 2'000'000; ++step) {
    const double k1x = v, k1v = accel(x, v, beta);
    const double k2x = v + 0.5 * h * k1v, k2v = accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v, beta);
    const double k3x = v + 0.5 * h * k2v, k3v = accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v, beta);
    const double k4x = v + h * k3v, k4v = accel(x + h * k3x, v + h * k3v, beta);
    x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    // Separation: overlap gone, or the clamped force is zero while moving apart (free flight after).
    if (v < 0.0 && (x <= 0.0 || accel(x, v, beta) == 0.0)) return -v;
  }
  return 0.0;  // overdamped beyond resolution: no rebound
}

double damping_ratio_from_restitution(double e) {
  if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must be in (0, 1]");
  if (e == 1.0) return 0.0;
  double lo = 0.0, hi = 1.0;
  while (restitution_from_damping_ratio(hi) > e) hi *= 2.0;
  for (int it = 0; it < 60 && hi - lo > 1e-12; ++it) {
    const double mid = 0.5 * (lo + hi);
    (restitution_from_damping_ratio(mid) > e ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

DampingRatios liggghts_damping_ratios(double e) {
  if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must be in (0, 1]");
  const double l = std::log(e);
  const double beta_l = -l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
  return {std::sqrt(5.0 / 4.0) * beta_l, std::sqrt(5.0 / 6.0) * beta_l};
}

}  // namespace sigran
