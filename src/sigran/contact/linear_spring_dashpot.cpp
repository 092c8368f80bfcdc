// The linear spring-dashpot model's closed forms (see linear_spring_dashpot.hpp).
#include "sigran/contact/linear_spring_dashpot.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sigran::linear {

double critical_time_step(double mass, double normal_stiffness, double tangential_stiffness) {
  return std::sqrt(mass / std::max(normal_stiffness, 3.5 * tangential_stiffness));
}

double restitution_from_damping_ratio(double beta) {
  if (!(beta >= 0.0 && beta < 1.0))
    throw std::invalid_argument("linear contact: damping ratio must lie in [0, 1)");
  const double s = std::sqrt(1.0 - beta * beta);
  const double theta = std::atan2(2.0 * beta * s, 2.0 * beta * beta - 1.0);
  return -std::exp(-beta * theta / s) * (std::cos(theta) - beta / s * std::sin(theta));
}

double damping_ratio_from_restitution(double e) {
  if (!(e > kSmallestRestitution && e <= 1.0))
    throw std::invalid_argument("linear contact: restitution must lie in (exp(-2) = 0.135, 1]");
  if (e == 1.0) return 0.0;
  // e(beta) falls monotonically on [0, 1).
  double lo = 0.0, hi = 1.0 - 1e-15;
  for (int k = 0; k < 200 && hi - lo > 1e-15; ++k) {
    const double mid = 0.5 * (lo + hi);
    (restitution_from_damping_ratio(mid) > e ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace sigran::linear
