// Neighbour lists against a brute-force O(N^2) search on random polydisperse packings (4:1 size ratio),
// open and periodic; the contact history kept by pair across a rebuild and a renumbering; its storage.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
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

// The contact history is kept by pair (PairContacts), not by list entry: a rebuild leaves it alone, and
// the merge in the force loop relies on every pair that can touch being listed again, in (i, j) order.
TEST(NeighborList, RebuildKeepsContactsAndListsEveryTouchingPair) {
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {0.01, 0.01, 0.01};
  Particles p = random_packing(400, 0.0, d, 7);
  const double skin = 0.2e-3;
  NeighborList nl;
  nl.build(p, d, {}, skin);
  std::vector<PairContact> tagged;
  for (const auto& [i, j] : listed_pairs(nl))
    tagged.push_back({i, j, {Vec3{double(i), double(j), 1.0}, 1.0, {}, {}}});
  const auto half = static_cast<int32_t>(p.size() / 2);
  nl.contacts.assign(tagged, {0, half, static_cast<int32_t>(p.size())});
  ASSERT_EQ(nl.contacts.segments.size(), 2u);
  ASSERT_GT(nl.contacts.segments[0].size(), 0u);
  ASSERT_GT(nl.contacts.segments[1].size(), 0u);
  EXPECT_LT(nl.contacts.segments[0].back().i, half);
  EXPECT_GE(nl.contacts.segments[1].front().i, half);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> step(0.0, 0.05e-3);
  for (auto& x : p.position) x += Vec3{step(rng), step(rng), step(rng)};
  nl.build(p, d, {}, skin);
  const std::vector<PairContact> kept = nl.contacts.gathered();
  ASSERT_EQ(kept.size(), tagged.size());
  for (std::size_t k = 0; k < kept.size(); ++k) {
    EXPECT_EQ(kept[k].i, tagged[k].i);
    EXPECT_EQ(kept[k].j, tagged[k].j);
    EXPECT_EQ(kept[k].history.spring_force.x, double(kept[k].i));
  }
  const TangentialHistory* h = nl.contacts.find(tagged[7].i, tagged[7].j);
  ASSERT_NE(h, nullptr);
  EXPECT_EQ(h->spring_force.y, double(tagged[7].j));
  EXPECT_EQ(nl.contacts.find(tagged[7].j, tagged[7].i), nullptr);
  // Every pair within the skin is listed again (brute force), so no contact can be missed by the merge.
  auto expected = brute_force_pairs(p, d, skin);
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(listed_pairs(nl), expected);
}

// Renumbering (the spatial sort): the same pairs under the new numbers, rows sorted, each contact with its
// own history, sorted again, and the stored forces flipped exactly where the pair's order flipped.
TEST(NeighborList, RenumberKeepsEveryPairWithItsHistory) {
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {0.016, 0.012, 0.012};
  Particles p = random_packing(600, 0.0, d, 7);
  const auto n = static_cast<int32_t>(p.size());
  const double skin = 0.1e-3;
  NeighborList nl;
  nl.build(p, d, {}, skin);
  // Every listed pair in contact, its history marked with its own numbers (old i < old j), so that a
  // mix-up shows.
  std::vector<std::pair<int32_t, int32_t>> old_pairs = listed_pairs(nl);
  std::vector<PairContact> marked;
  for (std::size_t k = 0; k < old_pairs.size(); ++k) {
    PairContact c{old_pairs[k].first, old_pairs[k].second, {}};
    c.history.spring_force = {double(old_pairs[k].first), double(old_pairs[k].second), 1.0};
    c.history.damping_force = {2.0, double(old_pairs[k].first), double(old_pairs[k].second)};
    c.history.stiffness = 1.0 + double(k);
    marked.push_back(c);
  }
  nl.contacts.assign(marked, {0, n / 2, n});
  std::vector<int32_t> new_of_old(n);
  for (int32_t i = 0; i < n; ++i) new_of_old[i] = i;
  std::shuffle(new_of_old.begin(), new_of_old.end(), std::mt19937_64(3));
  std::vector<int32_t> old_of_new(n);
  for (int32_t i = 0; i < n; ++i) old_of_new[new_of_old[i]] = i;
  nl.renumber(new_of_old);

  ASSERT_EQ(nl.pairs.offsets.size(), static_cast<std::size_t>(n) + 1);
  ASSERT_EQ(nl.pairs.neighbors.size(), old_pairs.size());
  for (int32_t a = 0; a < n; ++a)
    for (int32_t k = nl.pairs.offsets[a]; k < nl.pairs.offsets[a + 1]; ++k) {
      ASSERT_LT(a, nl.pairs.neighbors[k]);
      if (k > nl.pairs.offsets[a]) {
        ASSERT_LT(nl.pairs.neighbors[k - 1], nl.pairs.neighbors[k]) << "row " << a << " not sorted";
      }
    }
  const std::vector<PairContact> renumbered = nl.contacts.gathered();
  ASSERT_EQ(renumbered.size(), marked.size());
  ASSERT_EQ(nl.contacts.segments.size(), 1u);
  std::size_t flipped = 0;
  for (std::size_t k = 0; k < renumbered.size(); ++k) {
    const int32_t a = renumbered[k].i, b = renumbered[k].j;
    ASSERT_LT(a, b);
    if (k > 0) {
      ASSERT_TRUE(renumbered[k - 1].i < a || (renumbered[k - 1].i == a && renumbered[k - 1].j < b));
    }
    const TangentialHistory& h = renumbered[k].history;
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

// A contact segment's storage starts on a page boundary however it grows, is copied or is emptied (the
// 2-thread force loop depends on it for its speed), and keeps its contents through each.
TEST(ContactSegment, StorageStartsOnAPage) {
  ContactSegment segment;
  for (std::int32_t k = 0; k < 5000; ++k) {
    segment.push_back({k, k + 1, {}});
    ASSERT_EQ(reinterpret_cast<std::uintptr_t>(segment.data()) % 4096, 0u) << "after " << k + 1 << " contacts";
  }
  const ContactSegment copy = segment;
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(copy.data()) % 4096, 0u);
  for (std::int32_t k = 0; k < 5000; ++k) ASSERT_EQ(copy[static_cast<std::size_t>(k)].j, k + 1);
  segment.clear();
  segment.shrink_to_fit();
  segment.resize(3);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(segment.data()) % 4096, 0u);
}
