// Particle size distributions from a percentile table (a sieve analysis): piecewise-linear cumulative
// curve between the tabulated diameters, by mass or by number, truncated to [d_min, d_max], sampled by
// number with a seeded generator. The seed paper's glass beads (its Table 1) are built in.
#pragma once

#include <random>
#include <vector>

namespace sigran {

class SizeDistribution {
 public:
  enum class Basis { Mass, Number };
  // diameters_m strictly increasing, passing fractions (0..1) non-decreasing, first 0 and last 1
  // (the truncation bounds). Throws std::invalid_argument naming what is wrong.
  SizeDistribution(std::vector<double> diameters_m, std::vector<double> passing, Basis basis);

  // The seed paper's Table 1 (Whitehouse 500-2000 um standard), read as mass fractions: 10 % 691 um,
  // 25 % 853 um, 50 % 1010 um, 75 % 1248 um, 90 % 1534 um, truncated to 500-2000 um.
  static SizeDistribution seed_glass_beads();

  double sample_diameter(std::mt19937_64& rng) const;  // m, drawn by number
  double min_diameter() const { return diameters_.front(); }
  double max_diameter() const { return diameters_.back(); }
  // Diameter below which the given fraction passes, on the table's basis (linear inside a segment).
  double percentile(double fraction) const;
  const std::vector<double>& diameters() const { return diameters_; }
  const std::vector<double>& passing() const { return passing_; }
  Basis basis() const { return basis_; }

 private:
  std::vector<double> diameters_, passing_;
  Basis basis_;
  std::vector<double> number_cdf_;  // cumulative number fraction at the end of each segment
};

// Passing fraction of `diameters` (m) below d, weighted by mass (d^3) or by number: the measured curve of
// a sample, to compare with the requested one.
double passing_fraction(const std::vector<double>& diameters, double d, SizeDistribution::Basis basis);

}  // namespace sigran
