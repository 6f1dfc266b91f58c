// geometric_error (lib/src/host/metrics.cpp) against a brute-force reference: every surface-error
// bound of the Table 2 tests, the feature tables and the range rests on it. The grid search must give
// the exhaustive nearest-neighbour distances exactly (the same float points, the same double sums)
// on clouds that stress it: dense and sparse, kept points on a plane (a flat box), input far outside
// the kept points' box (past the grid's 24 shells), clusters with gaps, one kept point, NaN inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "seamstream/host/metrics.hpp"

namespace ss = seamstream;

namespace {

ss::GeometricError brute_force(const std::vector<ss::Point>& in, const std::vector<ss::Point>& kept) {
  ss::GeometricError e;
  if (kept.empty() || in.empty()) return e;
  double sum = 0, sum2 = 0, mx = 0;
  std::size_t n = 0;
  for (const ss::Point& q : in) {
    if (!std::isfinite(q.x_mm) || !std::isfinite(q.y_mm) || !std::isfinite(q.z_mm)) continue;
    double best = std::numeric_limits<double>::max();
    for (const ss::Point& k : kept) {
      const double dx = k.x_mm - q.x_mm, dy = k.y_mm - q.y_mm, dz = k.z_mm - q.z_mm;
      best = std::min(best, dx * dx + dy * dy + dz * dz);
    }
    const double d = std::sqrt(best);
    sum += d;
    sum2 += d * d;
    mx = std::max(mx, d);
    ++n;
  }
  e.points = n;
  e.mean_mm = sum / static_cast<double>(n);
  e.rms_mm = std::sqrt(sum2 / static_cast<double>(n));
  e.max_mm = mx;
  return e;
}

ss::Point pt(double x, double y, double z) {
  ss::Point p{};
  p.x_mm = static_cast<float>(x);
  p.y_mm = static_cast<float>(y);
  p.z_mm = static_cast<float>(z);
  return p;
}

void expect_same(const std::vector<ss::Point>& in, const std::vector<ss::Point>& kept, const char* what) {
  const ss::GeometricError g = ss::geometric_error(in, kept);
  const ss::GeometricError b = brute_force(in, kept);
  EXPECT_EQ(g.points, b.points) << what;
  // The same nearest point gives the same double distance; the sums are in the same order.
  EXPECT_EQ(g.max_mm, b.max_mm) << what;
  EXPECT_DOUBLE_EQ(g.mean_mm, b.mean_mm) << what;
  EXPECT_DOUBLE_EQ(g.rms_mm, b.rms_mm) << what;
  EXPECT_GT(b.max_mm, 0.0) << what;  // every case has input points off the kept ones
}

}  // namespace

TEST(GeometricError, GridSearchEqualsBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // A plate: input dense, kept a 15% random subset with small noise, as Table 2 measures it.
  {
    std::vector<ss::Point> in, kept;
    for (int i = 0; i < 4000; ++i) {
      in.push_back(pt(200 * u(rng), 100 * u(rng), 0.05 * u(rng)));
      if (u(rng) < 0.15) kept.push_back(in.back());
    }
    expect_same(in, kept, "plate, 15% kept");
  }
  // Kept points exactly on a plane (the box has no height: the grid's extent floor) and input above it.
  {
    std::vector<ss::Point> in, kept;
    for (int i = 0; i < 600; ++i) kept.push_back(pt(50 * u(rng), 50 * u(rng), 10.0));
    for (int i = 0; i < 2000; ++i) in.push_back(pt(60 * u(rng) - 5, 60 * u(rng) - 5, 10.0 + 3 * u(rng) - 1.5));
    expect_same(in, kept, "kept on a plane");
  }
  // Input far outside the kept points' box (hundreds of grid cells away): the exhaustive fallback.
  {
    std::vector<ss::Point> in, kept;
    for (int i = 0; i < 3000; ++i) kept.push_back(pt(10 * u(rng), 10 * u(rng), 10 * u(rng)));
    for (int i = 0; i < 20; ++i) in.push_back(pt(-500 + 1000 * u(rng), -500 + 1000 * u(rng), 40 + 20 * u(rng)));
    for (int i = 0; i < 300; ++i) in.push_back(pt(10 * u(rng), 10 * u(rng), 10 * u(rng)));
    expect_same(in, kept, "input far outside");
  }
  // Two clusters with a gap of many cells between them, input in the gap (the shells' early stop).
  {
    std::vector<ss::Point> in, kept;
    for (int i = 0; i < 1500; ++i) kept.push_back(pt(u(rng), u(rng), u(rng)));
    for (int i = 0; i < 1500; ++i) kept.push_back(pt(4 + u(rng), u(rng), u(rng)));
    for (int i = 0; i < 2000; ++i) in.push_back(pt(5 * u(rng), u(rng), u(rng)));
    expect_same(in, kept, "two clusters, input between");
  }
  // One kept point; NaN inputs are not counted.
  {
    std::vector<ss::Point> in, kept{pt(1, 2, 3)};
    for (int i = 0; i < 100; ++i) in.push_back(pt(10 * u(rng), 10 * u(rng), 10 * u(rng)));
    in.push_back(pt(std::nan(""), 0, 0));
    expect_same(in, kept, "one kept point, NaN input");
    EXPECT_EQ(ss::geometric_error(in, kept).points, 100u);
  }
}
