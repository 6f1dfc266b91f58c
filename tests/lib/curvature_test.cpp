#include "seamstream/classify/curvature.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "seamstream/core/rng.hpp"

using seamstream::fit_mean_curvature;
using seamstream::Point;

namespace {

constexpr float kPi = 3.14159265f;

// Points on a sphere cap of radius r around direction (dx, dy, dz), spread over a patch of
// angular radius a; the first point is the cap's centre.
std::vector<Point> sphere_cap(float r, float a, int n, float noise = 0.0f, std::uint64_t seed = 1) {
  seamstream::Rng rng(seed);
  std::vector<Point> v;
  v.push_back({0, 0, r, 0, 0});
  for (int i = 1; i < n; ++i) {
    const float t = a * std::sqrt(rng.uniform()), ph = 2 * kPi * rng.uniform();
    const float rr = r + noise * static_cast<float>(rng.normal());
    v.push_back({rr * std::sin(t) * std::cos(ph), rr * std::sin(t) * std::sin(ph), rr * std::cos(t), 0, 0});
  }
  return v;
}

// Rotates all points (about x by ax, then about z by az) and shifts them.
void pose(std::vector<Point>& v, float ax, float az, float sx, float sy, float sz) {
  for (Point& p : v) {
    const float y1 = std::cos(ax) * p.y_mm - std::sin(ax) * p.z_mm, z1 = std::sin(ax) * p.y_mm + std::cos(ax) * p.z_mm;
    const float x2 = std::cos(az) * p.x_mm - std::sin(az) * y1, y2 = std::sin(az) * p.x_mm + std::cos(az) * y1;
    p = {x2 + sx, y2 + sy, z1 + sz, 0, 0};
  }
}

}  // namespace

TEST(Curvature, SphereGivesOneOverRadius) {
  for (float r : {2.0f, 5.0f, 20.0f}) {
    // A small cap: over a wide one the sphere's quartic term biases any quadric fit upward.
    auto v = sphere_cap(r, 0.2f, 60);
    const auto res = fit_mean_curvature(v.data(), v.size(), 0);
    ASSERT_TRUE(res.valid);
    EXPECT_NEAR(res.mean_curvature, 1.0f / r, 0.03f / r) << "r=" << r;
  }
}

TEST(Curvature, CylinderGivesOneOverTwoRadii) {
  for (float r : {3.0f, 9.5f}) {
    seamstream::Rng rng(3);
    std::vector<Point> v = {{0, 0, r, 0, 0}};
    for (int i = 1; i < 50; ++i) {
      const float t = 0.5f * (rng.uniform() - 0.5f), x = 2.0f * (rng.uniform() - 0.5f);
      v.push_back({x, r * std::sin(t), r * std::cos(t), 0, 0});
    }
    const auto res = fit_mean_curvature(v.data(), v.size(), 0);
    ASSERT_TRUE(res.valid);
    EXPECT_NEAR(res.mean_curvature, 0.5f / r, 0.03f / r) << "r=" << r;
  }
}

TEST(Curvature, PlaneIsFlatInAnyOrientation) {
  // Includes a vertical plane (the web), which a z(x, y) fit could not represent.
  for (float ax : {0.0f, 0.7f, kPi / 2}) {
    seamstream::Rng rng(5);
    std::vector<Point> v;
    for (int i = 0; i < 40; ++i) v.push_back({4 * rng.uniform(), 4 * rng.uniform(), 0, 0, 0});
    pose(v, ax, 0.3f, 500, -20, 7);
    const auto res = fit_mean_curvature(v.data(), v.size(), 0);
    ASSERT_TRUE(res.valid);
    EXPECT_LT(res.mean_curvature, 1e-3f) << "ax=" << ax;
  }
}

TEST(Curvature, SphereOnTheWebSideStillMeasures) {
  // A sphere cap seen sideways, far from the origin: the PCA frame must find it.
  auto v = sphere_cap(4.0f, 0.2f, 60);
  pose(v, kPi / 2, 1.1f, 1000, 250, -40);
  const auto res = fit_mean_curvature(v.data(), v.size(), 0);
  ASSERT_TRUE(res.valid);
  EXPECT_NEAR(res.mean_curvature, 0.25f, 0.01f);
}

TEST(Curvature, NoiseRaisesAFlatPatchOnlySlightly) {
  seamstream::Rng rng(9);
  std::vector<Point> v;
  for (int i = 0; i < 64; ++i)
    v.push_back({2 * rng.uniform(), 2 * rng.uniform(), 0.02f * static_cast<float>(rng.normal()), 0, 0});
  const auto flat = fit_mean_curvature(v.data(), v.size(), 0);
  auto s = sphere_cap(2.0f, 0.5f, 64, 0.02f);  // wide enough to stand out of the noise
  const auto round = fit_mean_curvature(s.data(), s.size(), 0);
  ASSERT_TRUE(flat.valid && round.valid);
  EXPECT_LT(flat.mean_curvature * 3, round.mean_curvature);
}

TEST(Curvature, DegenerateInputIsInvalid) {
  std::vector<Point> line;
  for (int i = 0; i < 20; ++i) line.push_back({static_cast<float>(i), 2.0f * static_cast<float>(i), 0, 0, 0});
  EXPECT_FALSE(fit_mean_curvature(line.data(), line.size(), 0).valid);
  std::vector<Point> few(5, Point{1, 2, 3, 0, 0});
  EXPECT_FALSE(fit_mean_curvature(few.data(), few.size(), 0).valid);
  EXPECT_FALSE(fit_mean_curvature(nullptr, 10, 0).valid);
  std::vector<Point> same(30, Point{1, 2, 3, 0, 0});
  EXPECT_FALSE(fit_mean_curvature(same.data(), same.size(), 0).valid);
}

TEST(Curvature, UsesAtMostThirtyPointsSpreadOverTheCell) {
  // 3000 points: the result must match a fit of the evenly spread subset, and stay accurate.
  auto v = sphere_cap(5.0f, 0.2f, 3000);
  const auto res = fit_mean_curvature(v.data(), v.size(), 0);
  ASSERT_TRUE(res.valid);
  EXPECT_NEAR(res.mean_curvature, 0.2f, 0.01f);
}

#include "seamstream/calibrate/travel_axis.hpp"

namespace {
// Scanlines of 50 points across `across`, advancing `step` per line along `along`.
std::vector<seamstream::Point> line_at(int along, int across, float t, float offset) {
  std::vector<seamstream::Point> v(50);
  for (int i = 0; i < 50; ++i) {
    float c[3] = {0.0f, 0.0f, 1.0f};
    c[along] = t;
    c[across] = offset + 0.2f * static_cast<float>(i);
    v[static_cast<std::size_t>(i)] = {c[0], c[1], c[2], 0, 0};
  }
  return v;
}
}  // namespace

TEST(TravelAxis, OneSensorTwoInterleavedSensorsAndAFrame) {
  namespace cal = seamstream::calibrate;
  {  // one sensor travelling along -z
    cal::TravelAxisDetector d;
    for (int l = 0; l < 40; ++l) d.add(line_at(2, 0, -0.25f * static_cast<float>(l), 0).data(), 50);
    const auto v = d.verdict();
    EXPECT_TRUE(v.decided && v.advances);
    EXPECT_EQ(v.axis, 2);
    EXPECT_NEAR(v.step_mm, -0.25f, 1e-4f);
  }
  {  // two sensors, one each side of the web (+-60 mm across), at the same travel position
    cal::TravelAxisDetector d;
    for (int l = 0; l < 40; ++l) d.add(line_at(1, 0, 0.25f * static_cast<float>(l / 2), l % 2 ? 60.0f : -60.0f).data(), 50);
    const auto v = d.verdict();
    EXPECT_TRUE(v.advances);
    EXPECT_EQ(v.axis, 1);
    EXPECT_NEAR(v.step_mm, 0.125f, 1e-3f);
  }
  {  // rows in no order (a seeded shuffle): a frame, not a scan
    cal::TravelAxisDetector d;
    std::vector<int> order(64);
    for (int l = 0; l < 64; ++l) order[static_cast<std::size_t>(l)] = l;
    seamstream::Rng r(5);
    for (std::uint32_t i = 63; i > 0; --i) std::swap(order[i], order[r.below(i + 1)]);
    for (int l : order) d.add(line_at(0, 1, static_cast<float>(l), 0).data(), 50);
    EXPECT_TRUE(d.verdict().decided);
    EXPECT_FALSE(d.verdict().advances) << d.verdict().monotone;
  }
  {  // too few lines to say
    cal::TravelAxisDetector d;
    for (int l = 0; l < 5; ++l) d.add(line_at(0, 1, static_cast<float>(l), 0).data(), 50);
    EXPECT_FALSE(d.verdict().decided);
  }
}

#include "seamstream/classify/cell_curvature.hpp"

TEST(Curvature, SteppedPicksAreTheFormula) {
  // fit_picks steps fit_pick's formula without dividing; the formula is the reference for the
  // stepping, and every pick lies in its own run of indices, [k n / m, (k + 1) n / m).
  std::uint32_t idx[seamstream::kFitPoints];
  for (std::uint32_t n = 1; n <= 5000; ++n) {
    for (std::uint32_t m = 1; m <= seamstream::kFitPoints && m <= n; ++m) {
      seamstream::fit_picks(m, n, idx);
      for (std::uint32_t k = 0; k < m; ++k) {
        ASSERT_EQ(idx[k], seamstream::fit_pick(k, m, n)) << n << " " << m << " " << k;
        ASSERT_GE(idx[k], k * n / m) << n << " " << m << " " << k;
        ASSERT_LT(idx[k], (k + 1) * n / m) << n << " " << m << " " << k;
      }
    }
  }
  // By hand, 270 points in 30 runs of 9: u_k = (32768 + 40503 k) mod 65536 = 32768, 7735, 48238,
  // 23205, 63708; the pick is 9 k + floor(9 u_k / 65536) = 4, 9 + 1, 18 + 6, 27 + 3, 36 + 8.
  seamstream::fit_picks(30, 270, idx);
  const std::uint32_t want[5] = {4, 10, 24, 30, 44};
  for (int k = 0; k < 5; ++k) EXPECT_EQ(idx[k], want[k]) << k;
}

TEST(Curvature, PicksDoNotAliasWithTheLineLength) {
  // A noisy plane stored line after line, 9 points a line and 30 lines: 270 points, so each of
  // the 30 picks' runs is one line long. Picks at a fixed place in their run (the runs' middles,
  // before) all fall on the lines' fifth point, one line of points along the travel, and the
  // quadric over it reads the noise as curvature: a 3 mm cell at 0.33 x 0.1 mm (the simulator's
  // sparse-lines scan at 80 points a cell) read 44% of its cells as steep: there every one of these
  // 20 patches read 0.08-0.27 /mm. Flat means every patch under the 0.05 /mm feature curvature (a
  // weld bead of 10 mm radius) and the median under a third of it, the calibration's own margin
  // (measured: at most 0.018, median 0.006).
  seamstream::Rng rng(21);
  std::vector<float> h;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Point> v;
    for (int line = 0; line < 30; ++line)
      for (int i = 0; i < 9; ++i) {
        const float x = 0.1f * static_cast<float>(line), y = 0.333f * static_cast<float>(i);
        v.push_back({x, y, 0.2f * x + 0.1f * y + 0.02f * static_cast<float>(rng.normal()), 0, 0});
      }
    const auto res = fit_mean_curvature(v.data(), v.size(), 135);
    ASSERT_TRUE(res.valid) << trial;
    EXPECT_LT(res.mean_curvature, 0.05f) << trial;
    h.push_back(res.mean_curvature);
  }
  std::nth_element(h.begin(), h.begin() + 10, h.end());
  EXPECT_LT(h[10], 0.05f / 3);
}

namespace {
// The reference: the first point nearest the mean, in double.
std::uint32_t nearest_to_mean(const std::vector<Point>& v) {
  double mx = 0, my = 0, mz = 0;
  for (const Point& p : v) mx += p.x_mm, my += p.y_mm, mz += p.z_mm;
  const double n = static_cast<double>(v.size());
  mx /= n, my /= n, mz /= n;
  std::uint32_t best = 0;
  double bd = 1e300;
  for (std::uint32_t i = 0; i < v.size(); ++i) {
    const double dx = v[i].x_mm - mx, dy = v[i].y_mm - my, dz = v[i].z_mm - mz, d = dx * dx + dy * dy + dz * dz;
    if (d < bd) bd = d, best = i;
  }
  return best;
}
}  // namespace

TEST(Curvature, PatchIsCentredOnThePointNearestItsMean) {
  // Random caps of every size 6..30 (the last lanes padded): the same centre as the plain
  // double-precision search, and the same curvature as fitting about that centre point by point.
  seamstream::FitPatch patch;
  for (int n = 6; n <= 30; ++n) {
    auto v = sphere_cap(4.0f, 0.3f, n, 0.0f, static_cast<std::uint64_t>(n));
    pose(v, 0.4f, 1.1f, 1200.0f, -35.0f, 80.0f);
    const auto r = seamstream::classify::points_curvature(v.data(), static_cast<std::uint32_t>(n), patch);
    ASSERT_TRUE(r.valid) << n;
    EXPECT_EQ(r.centre, nearest_to_mean(v)) << n;
    const auto ref = fit_mean_curvature(v.data(), v.size(), r.centre);
    EXPECT_NEAR(r.mean_curvature, ref.mean_curvature, 2e-3f * ref.mean_curvature) << n;
    EXPECT_NEAR(r.mean_curvature, 0.25f, 0.02f) << n;
  }
  // Ties: a plus sign of 4 points about the mean point, in two lanes; the first of the nearest is
  // the mean point itself; without it, the first of the four equidistant ones (index 1).
  std::vector<Point> plus{{5, 5, 0, 0, 0}, {4, 5, 0, 0, 0}, {6, 5, 0, 0, 0}, {5, 4, 0, 0, 0}, {5, 6, 0, 0, 0},
                          {5, 5, 0.0f, 0, 0}, {3, 5, 0, 0, 0}, {7, 5, 0, 0, 0}};
  EXPECT_EQ(seamstream::classify::points_curvature(plus.data(), 8, patch).centre, 0u);
  plus[0] = {5, 5, 50, 0, 0};  // away from the plane: the mean moves up z, the plus stays nearest
  plus[5] = {5, 5, -50, 0, 0};
  EXPECT_EQ(seamstream::classify::points_curvature(plus.data(), 8, patch).centre, nearest_to_mean(plus));
}

TEST(Curvature, CellFitIsTheFitOfItsPicks) {
  // A cell's stored points in chunks linked out of order (as a window hands them out): its fit is
  // the fit of the points fit_pick names, bit for bit, centred on the same point. Cells of 31-128
  // points take their picks from a table, larger ones step them (fit_picks); 6-30 fit every point.
  namespace win = seamstream::window;
  seamstream::FitPatch patch, ref_patch;
  for (std::uint32_t n : {6u, 17u, 30u, 31u, 32u, 47u, 64u, 89u, 90u, 100u, 127u, 128u, 129u, 200u, 300u}) {
    auto v = sphere_cap(4.0f, 0.3f, static_cast<int>(n), 0.01f, n);
    pose(v, 0.4f, 1.1f, 1200.0f, -35.0f, 80.0f);
    const std::uint32_t chunks = (n + win::kChunkPoints - 1) / win::kChunkPoints;
    std::vector<win::Chunk> pool(chunks + 3);
    std::vector<std::uint32_t> table(chunks);
    for (std::uint32_t c = 0; c < chunks; ++c) table[c] = chunks + 2 - c;  // descending, none at 0-2
    for (std::uint32_t i = 0; i < n; ++i) pool[table[i / win::kChunkPoints]].pts[i % win::kChunkPoints] = v[i];
    const win::CellPoints cell(pool.data(), table.data(), n);
    const std::uint32_t m = std::min<std::uint32_t>(n, seamstream::kFitPoints);
    std::vector<Point> picks(m);
    for (std::uint32_t k = 0; k < m; ++k) picks[k] = v[m == n ? k : seamstream::fit_pick(k, m, n)];
    const auto ref = seamstream::classify::points_curvature(picks.data(), m, ref_patch);
    const auto r = seamstream::classify::cell_curvature(cell, patch);
    ASSERT_TRUE(ref.valid) << n;
    EXPECT_EQ(r.valid, ref.valid) << n;
    EXPECT_EQ(r.mean_curvature, ref.mean_curvature) << n;  // the same bits
    EXPECT_EQ(r.centre, m == n ? ref.centre : static_cast<std::uint32_t>(seamstream::fit_pick(ref.centre, m, n))) << n;
  }
}

#include <bit>
#include <cstring>

#include "seamstream/core/lanes.hpp"

namespace {

// The bits of everything a fit hands on: its result and the patch it leaves (classify_cell reads the
// patch again for the flat stream's reference, patch_off_plane).
struct FitBits {
  std::vector<std::uint32_t> words;
  void add(float f) { words.push_back(std::bit_cast<std::uint32_t>(f)); }
  void add(const seamstream::FitPatch& q) {
    for (std::size_t b = 0; b < seamstream::FitPatch::kBlocks; ++b)
      for (int l = 0; l < seamstream::kLanes; ++l) {
        add(q.x[b][l]);
        add(q.y[b][l]);
        add(q.z[b][l]);
        add(q.live[b][l]);
      }
    words.push_back(static_cast<std::uint32_t>(q.m));
  }
};

// One cell of n points (a cap, a plane, a crease or a degenerate line, in its pose; or a lattice) through
// cell_curvature and the patch's fit_centred.
FitBits cell_fit_bits(std::uint32_t n, int shape, std::uint64_t seed) {
  namespace win = seamstream::window;
  std::vector<Point> v;
  if (shape == 0) {
    v = sphere_cap(3.0f + static_cast<float>(seed % 7), 0.35f, static_cast<int>(n), 0.02f, seed);
  } else {
    seamstream::Rng rng(seed);
    for (std::uint32_t i = 0; i < n; ++i) {
      const float a = 3.0f * rng.uniform(), b = 3.0f * rng.uniform(), e = 0.03f * static_cast<float>(rng.normal());
      if (shape == 1) v.push_back({a, b, e, 0, 0});                               // a noisy plane
      else if (shape == 2) v.push_back({a, b, 0.6f * std::fabs(a - 1.5f) + e, 0, 0});  // a crease
      else if (shape == 3) v.push_back({a, 0.5f * a, 0.25f * a, 0, 0});          // collinear
      else {  // rows of 4 on a bowl about the middle, not posed: points equally near the mean (ties) in
              // one lane of two blocks and across lanes
        const std::uint32_t lane = i % 4, row = i / 4, rows = (n + 3) / 4;
        const float l = static_cast<float>(lane), r = static_cast<float>(row), mid = static_cast<float>(rows - 1) * 0.5f;
        v.push_back({1000.0f + l, 20.0f + r, 40.0f + 0.25f * ((l - 1.5f) * (l - 1.5f) + (r - mid) * (r - mid)), 0, 0});
      }
    }
  }
  if (shape < 4) pose(v, 0.3f + 0.1f * static_cast<float>(seed % 5), 0.7f * static_cast<float>(seed % 9), 1500.0f, -40.0f, 75.0f);
  const std::uint32_t chunks = (n + win::kChunkPoints - 1) / win::kChunkPoints;
  std::vector<win::Chunk> pool(chunks + 1);
  std::vector<std::uint32_t> table(chunks);
  for (std::uint32_t c = 0; c < chunks; ++c) table[c] = chunks - c;  // out of order
  for (std::uint32_t i = 0; i < n; ++i) pool[table[i / win::kChunkPoints]].pts[i % win::kChunkPoints] = v[i];
  seamstream::FitPatch patch;
  const auto r = seamstream::classify::cell_curvature(win::CellPoints(pool.data(), table.data(), n), patch);
  FitBits bits;
  bits.add(r.mean_curvature);
  bits.words.push_back(r.centre);
  bits.words.push_back(r.valid ? 1u : 0u);
  if (n < 6) return bits;
  bits.add(patch);
  const auto f = seamstream::fit_centred(patch);
  bits.add(f.mean_curvature);
  bits.add(f.max_curvature);
  for (float c : f.normal) bits.add(c);
  bits.words.push_back(f.valid ? 1u : 0u);
  return bits;
}

}  // namespace

TEST(Curvature, Avx2AndSse2FitsAreTheSameBits) {
  // The fit and its patch have a build for AVX2 (core/lanes.hpp) whose sums are laid out otherwise
  // (two to a 256-bit register, eight points a step): its results, patch included, must be the SSE2
  // build's bit for bit, for every cell size (padding lanes, the pick table, stepped picks) and for
  // curved, flat, creased, degenerate and lattice (tied nearest points) cells.
#if SEAMSTREAM_AVX2_KERNELS
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "this CPU has no AVX2: only the SSE2 build can run here";
  int compared = 0;
  for (std::uint32_t n = 1; n <= 300; n += (n < 40 ? 1u : 7u))
    for (int shape = 0; shape < 5; ++shape)
      for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        seamstream::g_avx2_disabled = false;
        const FitBits a = cell_fit_bits(n, shape, seed * 31 + n);
        seamstream::g_avx2_disabled = true;
        const FitBits b = cell_fit_bits(n, shape, seed * 31 + n);
        seamstream::g_avx2_disabled = false;
        ASSERT_EQ(a.words, b.words) << "n " << n << " shape " << shape << " seed " << seed;
        ++compared;
      }
  EXPECT_GT(compared, 500);
#else
  GTEST_SKIP() << "no AVX2 build in this target (not x86-64, or SEAMSTREAM_NO_AVX2)";
#endif
}
