// Neighbour lists against a brute-force O(N^2) search on random polydisperse packings (4:1 size ratio),
// open and periodic; and contact history carried across a rebuild.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "sigran/core/generate.hpp"
#include "sigran/neighbor/verlet_list.hpp"

using namespace sigran;

namespace {

Particles random_packing(std::size_t count, double solid_fraction, const Domain& d, std::uint64_t seed) {
  PlacementRequest req;
  req.lo = d.lo;
  req.hi = d.hi;
  req.solid_fraction = solid_fraction;
  req.count = count;
  req.radius_min = 0.25e-3;
  req.radius_max = 1.0e-3;
  req.seed = seed;
  const Placement pl = place_spheres(req);
  Particles p;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> jitter(0.0, 0.05e-3);
  for (std::size_t i = 0; i < pl.position.size(); ++i) {
    // Jitter so that some spheres overlap and some cross periodic bounds, as in a running simulation.
    Vec3 x = pl.position[i] + Vec3{jitter(rng), jitter(rng), jitter(rng)};
    p.add(d.wrap(x), {}, {}, pl.radius[i], 2450.0, 0);
  }
  return p;
}

std::vector<std::pair<int32_t, int32_t>> listed_pairs(const NeighborList& nl) {
  std::vector<std::pair<int32_t, int32_t>> out;
  for (std::size_t i = 0; i + 1 < nl.pairs.offsets.size(); ++i)
    for (int32_t k = nl.pairs.offsets[i]; k < nl.pairs.offsets[i + 1]; ++k)
      out.emplace_back(static_cast<int32_t>(i), nl.pairs.neighbors[k]);
  return out;
}

}  // namespace

class NeighborVsBruteForce : public ::testing::TestWithParam<std::array<bool, 3>> {};

TEST_P(NeighborVsBruteForce, SamePairs) {
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {0.024, 0.012, 0.020};
  d.periodic = GetParam();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Particles p = random_packing(1500, 0.0, d, seed);
    ASSERT_GT(p.size(), 800u);
    const double skin = 0.1e-3;
    NeighborList nl;
    nl.build(p, d, {}, skin);
    auto listed = listed_pairs(nl);
    auto expected = brute_force_pairs(p, d, skin);
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(listed, expected) << "seed " << seed;
    // Rows sorted ascending (history transfer relies on it): `listed` is then already sorted.
    EXPECT_TRUE(std::is_sorted(listed.begin(), listed.end()));
  }
}

INSTANTIATE_TEST_SUITE_P(Boundaries, NeighborVsBruteForce,
                         ::testing::Values(std::array<bool, 3>{false, false, false},
                                           std::array<bool, 3>{true, false, false},
                                           std::array<bool, 3>{false, true, true},
                                           std::array<bool, 3>{true, true, true}));

TEST(NeighborList, HistorySurvivesRebuild) {
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {0.01, 0.01, 0.01};
  Particles p = random_packing(400, 0.0, d, 7);
  NeighborList nl;
  nl.build(p, d, {}, 0.2e-3);
  // Tag every entry with its pair, then move particles a little and rebuild.
  for (std::size_t i = 0; i + 1 < nl.pairs.offsets.size(); ++i)
    for (int32_t k = nl.pairs.offsets[i]; k < nl.pairs.offsets[i + 1]; ++k)
      nl.pairs.history[k] = {Vec3{double(i), double(nl.pairs.neighbors[k]), 1.0}, 1.0, {}};
  std::mt19937_64 rng(3);
  std::normal_distribution<double> step(0.0, 0.05e-3);
  for (auto& x : p.position) x += Vec3{step(rng), step(rng), step(rng)};
  nl.build(p, d, {}, 0.2e-3);
  std::size_t carried = 0, fresh = 0;
  for (std::size_t i = 0; i + 1 < nl.pairs.offsets.size(); ++i)
    for (int32_t k = nl.pairs.offsets[i]; k < nl.pairs.offsets[i + 1]; ++k) {
      const TangentialHistory& h = nl.pairs.history[k];
      if (h.stiffness == 1.0) {
        EXPECT_EQ(h.spring_force.x, double(i));
        EXPECT_EQ(h.spring_force.y, double(nl.pairs.neighbors[k]));
        ++carried;
      } else {
        EXPECT_EQ(h.stiffness, 0.0);
        ++fresh;
      }
    }
  EXPECT_GT(carried, 100u);
  EXPECT_GT(fresh, 0u);
}

// Renumbering (the spatial sort): the same pairs under the new numbers, rows sorted, each pair with its
// own history, and the stored forces flipped exactly where the pair's order flipped.
TEST(NeighborList, RenumberKeepsEveryPairWithItsHistory) {
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {0.016, 0.012, 0.012};
  Particles p = random_packing(600, 0.0, d, 7);
  const auto n = static_cast<int32_t>(p.size());
  const double skin = 0.1e-3;
  NeighborList nl;
  nl.build(p, d, {}, skin);
  // Mark every pair's history with its own numbers (old i < old j), so that a mix-up shows.
  std::vector<std::pair<int32_t, int32_t>> old_pairs = listed_pairs(nl);
  for (std::size_t k = 0; k < old_pairs.size(); ++k) {
    nl.pairs.history[k].spring_force = {double(old_pairs[k].first), double(old_pairs[k].second), 1.0};
    nl.pairs.history[k].damping_force = {2.0, double(old_pairs[k].first), double(old_pairs[k].second)};
    nl.pairs.history[k].stiffness = 1.0 + double(k);
  }
  std::vector<int32_t> new_of_old(n);
  for (int32_t i = 0; i < n; ++i) new_of_old[i] = i;
  std::shuffle(new_of_old.begin(), new_of_old.end(), std::mt19937_64(3));
  std::vector<int32_t> old_of_new(n);
  for (int32_t i = 0; i < n; ++i) old_of_new[new_of_old[i]] = i;
  nl.renumber(new_of_old);

  ASSERT_EQ(nl.pairs.offsets.size(), static_cast<std::size_t>(n) + 1);
  ASSERT_EQ(nl.pairs.neighbors.size(), old_pairs.size());
  std::size_t flipped = 0;
  for (int32_t a = 0; a < n; ++a)
    for (int32_t k = nl.pairs.offsets[a]; k < nl.pairs.offsets[a + 1]; ++k) {
      const int32_t b = nl.pairs.neighbors[k];
      ASSERT_LT(a, b);
      if (k > nl.pairs.offsets[a]) {
        ASSERT_LT(nl.pairs.neighbors[k - 1], b) << "row " << a << " not sorted";
      }
      const TangentialHistory& h = nl.pairs.history[k];
      const int32_t oa = old_of_new[a], ob = old_of_new[b];
      const bool flip = oa > ob;
      const double sign = flip ? -1.0 : 1.0;
      flipped += flip;
      EXPECT_EQ(h.spring_force.x, sign * std::min(oa, ob));
      EXPECT_EQ(h.spring_force.y, sign * std::max(oa, ob));
      EXPECT_EQ(h.spring_force.z, sign);
      EXPECT_EQ(h.damping_force.x, sign * 2.0);
      EXPECT_EQ(h.damping_force.y, sign * std::min(oa, ob));
    }
  EXPECT_GT(flipped, old_pairs.size() / 4);  // a shuffle flips about half of them

  // The renumbered list is the one a fresh build of the renumbered particles finds.
  Particles q = p;
  for (int32_t k = 0; k < n; ++k) {
    q.position[k] = p.position[old_of_new[k]];
    q.radius[k] = p.radius[old_of_new[k]];
  }
  NeighborList fresh;
  fresh.build(q, d, {}, skin);
  EXPECT_EQ(listed_pairs(fresh), listed_pairs(nl));
}
