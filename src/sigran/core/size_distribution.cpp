// Size distributions: by-mass tables are sampled by number through the segment weights
// dm/dd / d^3, exact for a density that is uniform in d inside each segment.
#include "sigran/core/size_distribution.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace sigran {

SizeDistribution::SizeDistribution(std::vector<double> diameters_m, std::vector<double> passing, Basis basis)
    : diameters_(std::move(diameters_m)), passing_(std::move(passing)), basis_(basis) {
  if (diameters_.size() < 2 || diameters_.size() != passing_.size())
    throw std::invalid_argument("size distribution: need at least two diameters, one passing fraction each");
  for (std::size_t k = 0; k < diameters_.size(); ++k) {
    if (!(diameters_[k] > 0.0)) throw std::invalid_argument("size distribution: diameters must be positive");
    if (k > 0 && !(diameters_[k] > diameters_[k - 1]))
      throw std::invalid_argument("size distribution: diameters must increase strictly");
    if (k > 0 && passing_[k] < passing_[k - 1])
      throw std::invalid_argument("size distribution: passing fractions must not decrease");
  }
  if (passing_.front() != 0.0 || passing_.back() != 1.0)
    throw std::invalid_argument("size distribution: passing fractions must run from 0 to 1");
  // Number weight of each segment: basis Number, the passing increment; basis Mass, the increment
  // divided by the segment's mean of d^-3, i.e. (dP/dd) * integral d^-3 dd = dP/dd * (a^-2 - b^-2)/2.
  number_cdf_.resize(diameters_.size() - 1);
  double total = 0.0;
  for (std::size_t k = 0; k + 1 < diameters_.size(); ++k) {
    const double a = diameters_[k], b = diameters_[k + 1], dp = passing_[k + 1] - passing_[k];
    const double w = basis_ == Basis::Number ? dp : dp / (b - a) * 0.5 * (1.0 / (a * a) - 1.0 / (b * b));
    total += w;
    number_cdf_[k] = total;
  }
  for (double& c : number_cdf_) c /= total;
}

SizeDistribution SizeDistribution::seed_glass_beads() {
  return SizeDistribution({500e-6, 691e-6, 853e-6, 1010e-6, 1248e-6, 1534e-6, 2000e-6},
                          {0.0, 0.10, 0.25, 0.50, 0.75, 0.90, 1.0}, Basis::Mass);
}

double SizeDistribution::sample_diameter(std::mt19937_64& rng) const {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double u = unit(rng);
  const auto k = static_cast<std::size_t>(std::lower_bound(number_cdf_.begin(), number_cdf_.end(), u) - number_cdf_.begin());
  const std::size_t seg = std::min(k, number_cdf_.size() - 1);
  const double a = diameters_[seg], b = diameters_[seg + 1], v = unit(rng);
  if (basis_ == Basis::Number) return a + v * (b - a);
  // Number density proportional to d^-3 on [a, b]: invert its cumulative (a^-2 - d^-2) / (a^-2 - b^-2).
  const double ia = 1.0 / (a * a), ib = 1.0 / (b * b);
  return 1.0 / std::sqrt(ia - v * (ia - ib));
}

double SizeDistribution::percentile(double fraction) const {
  if (!(fraction >= 0.0 && fraction <= 1.0)) throw std::invalid_argument("percentile: fraction must be in [0, 1]");
  for (std::size_t k = 0; k + 1 < diameters_.size(); ++k)
    if (fraction <= passing_[k + 1] && passing_[k + 1] > passing_[k])
      return diameters_[k] + (fraction - passing_[k]) / (passing_[k + 1] - passing_[k]) * (diameters_[k + 1] - diameters_[k]);
  return diameters_.back();
}

double passing_fraction(const std::vector<double>& diameters, double d, SizeDistribution::Basis basis) {
  double below = 0.0, total = 0.0;
  for (double x : diameters) {
    const double w = basis == SizeDistribution::Basis::Mass ? x * x * x : 1.0;
    total += w;
    if (x < d) below += w;
  }
  return total > 0.0 ? below / total : 0.0;
}

}  // namespace sigran
