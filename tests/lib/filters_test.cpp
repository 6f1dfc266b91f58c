// The whole-cloud filters (host/filters.hpp) against independent references: a brute-force
// nearest-neighbour search for the outlier removal, counts by hand for the voxel grid and the
// pass-through. (Against PCL itself: tests/cli/cli_test.cpp, Cli.FilterKeepsWhatPclKeeps.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "seamstream/core/rng.hpp"
#include "seamstream/host/filters.hpp"

namespace sf = seamstream::filters;
using seamstream::Point;

namespace {
std::tuple<float, float, float> key(const Point& p) { return {p.x_mm, p.y_mm, p.z_mm}; }
}  // namespace

TEST(Filters, OutlierRemovalKeepsWhatABruteForceSearchKeeps) {
  seamstream::Rng r(77);
  std::vector<Point> pts;
  for (int i = 0; i < 1500; ++i) pts.push_back({r.uniform() * 50, r.uniform() * 50, static_cast<float>(0.2 * r.normal()), 0, 0});
  for (int i = 0; i < 30; ++i) pts.push_back({r.uniform() * 50, r.uniform() * 50, 5 + 10 * r.uniform(), 0, 0});
  pts.push_back({NAN, 0, 0, 0, 0});
  for (unsigned k : {1u, 8u, 30u})
    for (double mult : {0.5, 1.0, 2.0}) {
      // Reference: every distance to every other point, the k smallest, by brute force.
      std::vector<Point> fin(pts.begin(), pts.end() - 1);
      std::vector<float> mean(fin.size());
      for (std::size_t i = 0; i < fin.size(); ++i) {
        std::vector<float> d2;
        for (std::size_t j = 0; j < fin.size(); ++j) {
          if (j == i) continue;
          const float dx = fin[i].x_mm - fin[j].x_mm, dy = fin[i].y_mm - fin[j].y_mm, dz = fin[i].z_mm - fin[j].z_mm;
          d2.push_back(dx * dx + dy * dy + dz * dz);
        }
        std::partial_sort(d2.begin(), d2.begin() + k, d2.end());
        double s = 0;
        for (unsigned j = 0; j < k; ++j) s += std::sqrt(static_cast<double>(d2[j]));
        mean[i] = static_cast<float>(s / k);
      }
      double sum = 0, sq = 0;
      for (float m : mean) {
        sum += m;
        sq += static_cast<double>(m) * m;
      }
      const double n = static_cast<double>(mean.size());
      const double thr = sum / n + mult * std::sqrt((sq - sum * sum / n) / (n - 1));
      std::set<std::tuple<float, float, float>> want;
      for (std::size_t i = 0; i < fin.size(); ++i)
        if (mean[i] <= thr) want.insert(key(fin[i]));
      std::vector<Point> out;
      sf::Counts c;
      double got_thr = 0;
      std::string err;
      ASSERT_TRUE(sf::statistical_outliers(pts, k, mult, &out, &c, &got_thr, &err)) << err;
      std::set<std::tuple<float, float, float>> got;
      for (const Point& p : out) got.insert(key(p));
      EXPECT_EQ(got, want) << "k " << k << " mult " << mult;
      EXPECT_NEAR(got_thr, thr, 1e-6 * thr);
      EXPECT_EQ(c.nonfinite, 1u);
      EXPECT_TRUE(c.balanced());
      if (mult <= 1.0) {
        EXPECT_GE(c.outliers, 30u) << "the 30 points far off the plane";
      }
    }
}

TEST(Filters, OutlierRemovalNeedsMoreThanKPoints) {
  std::vector<Point> pts(5, Point{1, 2, 3, 0, 0});
  std::vector<Point> out;
  sf::Counts c;
  double thr;
  std::string err;
  EXPECT_FALSE(sf::statistical_outliers(pts, 5, 1.0, &out, &c, &thr, &err));
  EXPECT_NE(err.find("more than K = 5"), std::string::npos) << err;
}

TEST(Filters, VoxelGridCountsByHand) {
  // A 10 x 10 lattice at 1 mm, leaf 2.5 mm: floor(x / 2.5) for x = 0..9 is 0 0 0 1 1 2 2 2 3 3,
  // so 4 x 4 voxels, holding 9, 6, 9, 6 / 6, 4, 6, 4 / ... points.
  std::vector<Point> pts;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) pts.push_back({static_cast<float>(i), static_cast<float>(j), 0, 0, 0});
  for (bool nearest : {false, true}) {
    std::vector<Point> out;
    sf::Counts c;
    std::string err;
    ASSERT_TRUE(sf::voxel_grid(pts, 2.5f, nearest, &out, &c, &err)) << err;
    ASSERT_EQ(out.size(), 16u);
    EXPECT_EQ(c.merged, 100u - 16u);
    EXPECT_TRUE(c.balanced());
    std::set<std::pair<float, float>> got;
    for (const Point& p : out) got.insert({p.x_mm, p.y_mm});
    // Voxel 0 along an axis holds 0, 1, 2 (centroid 1), voxel 1 holds 3, 4 (3.5; nearest: 3, the
    // first of the two at 0.5), voxel 2 holds 5, 6, 7 (6), voxel 3 holds 8, 9 (8.5; nearest 8).
    const std::vector<float> axis = nearest ? std::vector<float>{1, 3, 6, 8} : std::vector<float>{1, 3.5f, 6, 8.5f};
    std::set<std::pair<float, float>> want;
    for (float u : axis)
      for (float v : axis) want.insert({u, v});
    EXPECT_EQ(got, want) << (nearest ? "nearest" : "centroid");
  }
  std::vector<Point> out;
  sf::Counts c;
  std::string err;
  EXPECT_FALSE(sf::voxel_grid({{0, 0, 0, 0, 0}, {1e6f, 1e6f, 1e6f, 0, 0}}, 1e-3f, false, &out, &c, &err));
  EXPECT_NE(err.find("2^31"), std::string::npos);
}

TEST(Filters, VoxelGridRefusesALeafWhoseCountOverflowsAnyInteger) {
  // 1e-30 made (hi - lo) / leaf about 1e33: converted to int64 it wrapped and one voxel came out of
  // 128,303 points. 1e-40 is a denormal, its inverse infinite. A small leaf far from the origin has a
  // small span but indices beyond 2^31.
  const std::vector<Point> pts = {{0, 0, 0, 0, 0}, {1000, 50, 3, 0, 0}, {-200, 10, 7, 0, 0}};
  for (float leaf : {1e-30f, 1e-40f, 1e-20f, 1e-10f}) {
    std::vector<Point> out;
    sf::Counts c;
    std::string err;
    EXPECT_FALSE(sf::voxel_grid(pts, leaf, false, &out, &c, &err)) << leaf << ": " << out.size() << " points out";
    EXPECT_NE(err.find("2^31"), std::string::npos) << leaf;
  }
  const std::vector<Point> far = {{1e9f, 1e9f, 1e9f, 0, 0}, {1e9f + 64, 1e9f, 1e9f, 0, 0}};
  std::vector<Point> out;
  sf::Counts c;
  std::string err;
  EXPECT_FALSE(sf::voxel_grid(far, 0.25f, false, &out, &c, &err)) << out.size() << " points out";
  EXPECT_TRUE(sf::voxel_grid(far, 1e6f, false, &out, &c, &err)) << err;
  EXPECT_EQ(out.size(), 1u);
}

TEST(Filters, VoxelGridKeepsTheFirstOfEqualPointsAcrossAWideCloud) {
  // 3,000 voxels of 1 mm scattered over a 400 mm cube (keys up to 6.4e7: three passes of the sort),
  // each holding its centre c twice (tags in the order they appear) and c +- d, with d in 1/64 mm so
  // every sum is exact: the centroid is c, both copies are nearest, and the first in input order must
  // be kept. The points are shuffled over the whole cloud with NaNs between them. Expected values are
  // the construction's, not the filter's.
  seamstream::Rng r(4242);
  std::set<std::tuple<int, int, int>> cells;
  while (cells.size() < 3000) cells.insert({static_cast<int>(r.below(400)), static_cast<int>(r.below(400)), static_cast<int>(r.below(400))});
  std::vector<Point> pts;
  for (const auto& [i, j, k] : cells) {
    const float cx = static_cast<float>(i) + 0.5f, cy = static_cast<float>(j) + 0.5f, cz = static_cast<float>(k) + 0.5f;
    const float d[3] = {static_cast<float>(r.below(19)) / 64.0f, static_cast<float>(r.below(19)) / 64.0f, static_cast<float>(r.below(19)) / 64.0f};
    pts.push_back({cx, cy, cz, 0, 0});
    pts.push_back({cx, cy, cz, 0, 0});
    pts.push_back({cx + d[0], cy + d[1], cz + d[2], 0, 0});
    pts.push_back({cx - d[0], cy - d[1], cz - d[2], 0, 0});
  }
  for (std::size_t n = 0; n < 500; ++n) pts.push_back({NAN, 1, 1, 0, 0});
  for (std::size_t i = pts.size() - 1; i > 0; --i) std::swap(pts[i], pts[r.below(static_cast<std::uint32_t>(i + 1))]);
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i].tag = static_cast<std::uint32_t>(i);  // input order
  std::map<std::tuple<float, float, float>, std::uint32_t> first;  // each centre's first tag
  for (const Point& p : pts)
    if (std::isfinite(p.x_mm) && std::fmod(p.x_mm, 1.0f) == 0.5f && std::fmod(p.y_mm, 1.0f) == 0.5f &&
        std::fmod(p.z_mm, 1.0f) == 0.5f)
      first.insert({key(p), p.tag});  // keeps the first insertion
  for (bool nearest : {false, true}) {
    std::vector<Point> out;
    sf::Counts c;
    std::string err;
    ASSERT_TRUE(sf::voxel_grid(pts, 1.0f, nearest, &out, &c, &err)) << err;
    ASSERT_EQ(out.size(), 3000u);
    EXPECT_EQ(c.nonfinite, 500u);
    EXPECT_EQ(c.merged, 3u * 3000u);
    EXPECT_TRUE(c.balanced());
    std::size_t wrong = 0;
    for (const Point& p : out) {
      const auto it = first.find(key(p));
      if (it == first.end() || (nearest && p.tag != it->second)) ++wrong;
    }
    EXPECT_EQ(wrong, 0u) << (nearest ? "nearest" : "centroid");
  }
}

TEST(Filters, PassThroughKeepsBothEnds) {
  const std::vector<Point> pts = {{0, 0, 1, 0, 0}, {0, 0, 2, 0, 0}, {0, 0, 2.0001f, 0, 0}, {0, 0, 0.9999f, 0, 0}, {NAN, 0, 1.5f, 0, 0}};
  sf::Counts c;
  const auto out = sf::pass_through(pts, {{2, 1.0f, 2.0f}}, &c);
  EXPECT_EQ(out.size(), 2u);
  EXPECT_EQ(c.outside, 2u);
  EXPECT_EQ(c.nonfinite, 1u);
  EXPECT_TRUE(c.balanced());
}
