// The reduce/ room's samplers against brute-force references written here from their specification
// (docs/algorithm.md): group the points by sub-cube or stratum, keep the first point nearest the
// group's mean or spot, emit in input order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <memory>
#include <tuple>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/core/rounding.hpp"
#include "seamstream/reduce/rate_control.hpp"
#include "seamstream/reduce/stratified_sampler.hpp"
#include "seamstream/reduce/subcube_reducer.hpp"
#include "test_util.hpp"

namespace ss = seamstream;
namespace rd = seamstream::reduce;

namespace {

using seamstream::test::lay_out;

struct Reducer {
  std::vector<unsigned char> mem;
  rd::SubCubeReducer r;
  explicit Reducer(std::uint32_t cap) {
    lay_out(r, mem, cap);
    r.init();
  }
};

struct Sampler {
  std::vector<unsigned char> mem;
  rd::StratifiedSampler s;
  explicit Sampler(std::uint32_t cap) { lay_out(s, mem, cap); }
};

// Points on a wavy sheet through a cell of side 2 mm at a far corner (a long scan's coordinates),
// tagged with their index.
std::vector<ss::Point> sheet(std::uint32_t n, std::uint64_t seed, const double corner[3]) {
  ss::Rng rng(seed);
  std::vector<ss::Point> v;
  for (std::uint32_t i = 0; i < n; ++i) {
    const float u = 2.0f * static_cast<float>(rng.uniform()), w = 2.0f * static_cast<float>(rng.uniform());
    const float h = 1.0f + 0.4f * std::sin(2.0f * u) * std::cos(1.5f * w);
    v.push_back({static_cast<float>(corner[0] + u), static_cast<float>(corner[1] + w), static_cast<float>(corner[2] + h),
                 0.0f, i});
  }
  return v;
}

// The reference: sub-cube (a, b, c) = clamp(floor(local / side), 0, m - 1); gravity keeps the
// point nearest the sub-cube's mean, box centre the one nearest the box's centre. Returns "" when
// `kept` (indices, in the order emitted) is exactly one point per occupied sub-cube, in input
// order, each within float rounding of its sub-cube's nearest distance (two points of a sub-cube
// of two are equally near their mean: which one float arithmetic picks is not the reference's
// business).
std::string check(const std::vector<ss::Point>& v, const std::vector<std::uint32_t>& kept, const rd::SubGrid& g,
                  rd::SubPick pick) {
  using Key = std::tuple<int, int, int>;
  const auto local = [&](const ss::Point& p, int a) {
    const double c = static_cast<double>(ss::coord(p, static_cast<unsigned>(a)));
    return static_cast<double>(static_cast<float>(c - g.corner[a]));
  };
  const auto key = [&](const ss::Point& p) {
    int k[3];
    for (int a = 0; a < 3; ++a) {
      // In float, as a sub-cube boundary is a float multiple of the side: which side of it a
      // point lies on must not depend on the precision.
      const float s = static_cast<float>(local(p, a)) * (1.0f / g.side_mm);
      k[a] = s > 0.0f ? std::min(static_cast<int>(s), static_cast<int>(g.divisions) - 1) : 0;
    }
    return Key{k[0], k[1], k[2]};
  };
  std::map<Key, std::vector<std::uint32_t>> groups;
  for (std::uint32_t i = 0; i < v.size(); ++i) groups[key(v[i])].push_back(i);
  std::map<Key, std::uint32_t> chosen;
  for (std::size_t j = 0; j < kept.size(); ++j) {
    if (j > 0 && kept[j] <= kept[j - 1]) return "not in input order at " + std::to_string(j);
    if (!chosen.emplace(key(v[kept[j]]), kept[j]).second) return "two points of one sub-cube: " + std::to_string(kept[j]);
  }
  if (chosen.size() != groups.size())
    return std::to_string(chosen.size()) + " sub-cubes kept of " + std::to_string(groups.size());
  for (const auto& [k, idx] : groups) {
    double c[3] = {0, 0, 0};
    if (pick == rd::SubPick::kGravity) {
      for (std::uint32_t i : idx)
        for (int a = 0; a < 3; ++a) c[a] += local(v[i], a) / static_cast<double>(idx.size());
    } else {
      const int kk[3] = {std::get<0>(k), std::get<1>(k), std::get<2>(k)};
      for (int a = 0; a < 3; ++a) {
        const double lo = kk[a] * static_cast<double>(g.side_mm);
        c[a] = 0.5 * (lo + std::min(lo + static_cast<double>(g.side_mm), static_cast<double>(g.cell_mm)));
      }
    }
    const auto dist = [&](std::uint32_t i) {
      double d = 0;
      for (int a = 0; a < 3; ++a) d += (local(v[i], a) - c[a]) * (local(v[i], a) - c[a]);
      return std::sqrt(d);
    };
    double best = 1e300;
    for (std::uint32_t i : idx) best = std::min(best, dist(i));
    if (dist(chosen[k]) > best + 1e-5 * static_cast<double>(g.cell_mm))
      return "point " + std::to_string(chosen[k]) + " is " + std::to_string(dist(chosen[k])) + " from its sub-cube's " +
             (pick == rd::SubPick::kGravity ? "mean" : "centre") + ", the nearest " + std::to_string(best);
  }
  return "";
}

std::vector<std::uint32_t> tags(const std::vector<ss::Point>& v, std::uint32_t n) {
  std::vector<std::uint32_t> t;
  for (std::uint32_t i = 0; i < n; ++i) t.push_back(v[i].tag);
  return t;
}

}  // namespace

TEST(SubCubeReducer, KeepsTheReferencePointOfEverySubCube) {
  // Divisions 1..16: up to 12 the sub-cube's slot is its index (12^3 <= 2048 slots), above it the
  // key is hashed; both must agree with the reference, for both picks, at a far corner.
  Reducer red(1024);
  const double corner[3] = {123456.0, -2000.0, 40.0};
  std::vector<ss::Point> out(1024);
  for (std::uint32_t m = 1; m <= 16; ++m) {
    for (const rd::SubPick pick : {rd::SubPick::kGravity, rd::SubPick::kBoxCentre}) {
      const auto v = sheet(600, 7 + m, corner);
      const rd::SubGrid g = rd::SubCubeReducer::grid_of_divisions(corner, 2.0f, m);
      const std::uint32_t k = red.r.reduce(v.data(), static_cast<std::uint32_t>(v.size()), g, pick, out.data());
      EXPECT_EQ(check(v, tags(out, k), g, pick), "") << "m " << m << " pick " << static_cast<int>(pick);
    }
  }
}

TEST(SubCubeReducer, ChooseThenReduceIsReduceOnTheChosenGrid) {
  // choose() leaves its last assignment for reduce() to reuse; a reused buffer holding the next
  // cell's points (same address, same count) must not reuse the previous cell's coordinates.
  Reducer red(1024);
  const double c1[3] = {0.0, 0.0, 0.0}, c2[3] = {10.0, 0.0, 0.0};
  std::vector<ss::Point> buf = sheet(500, 1, c1), out(1024);
  for (const double* corner : {c1, c2, c1}) {
    const auto cell = sheet(500, static_cast<std::uint64_t>(corner[0]) + 3, corner);
    std::copy(cell.begin(), cell.end(), buf.begin());
    const rd::SubGrid g = red.r.choose(buf.data(), 500, corner, 2.0f, 0.5f);
    EXPECT_GT(g.divisions, 1u);
    const std::uint32_t k = red.r.reduce(buf.data(), 500, g, rd::SubPick::kGravity, out.data());
    EXPECT_EQ(check(buf, tags(out, k), g, rd::SubPick::kGravity), "");
    EXPECT_NEAR(static_cast<double>(k), 250.0, 0.25 * 250.0);  // near r n: the point of choose()
    // The same buffer refilled, reduced on a fixed grid with no choose() before it.
    const auto next = sheet(500, static_cast<std::uint64_t>(corner[0]) + 4, corner);
    std::copy(next.begin(), next.end(), buf.begin());  // in place: the same address
    const rd::SubGrid fixed = rd::SubCubeReducer::grid_of_divisions(corner, 2.0f, 5);
    const std::uint32_t k2 = red.r.reduce(buf.data(), 500, fixed, rd::SubPick::kGravity, out.data());
    EXPECT_EQ(check(buf, tags(out, k2), fixed, rd::SubPick::kGravity), "");
  }
}

TEST(SubCubeReducer, EveryPointAloneIsKeptAndAPairIsNot) {
  // Each point alone in its sub-cube keeps every point, in input order (reduce() copies them at
  // once then); one sub-cube of two among them keeps one of the two, as the reference says.
  Reducer red(256);
  const double corner[3] = {5000.0, -300.0, 12.0};
  const rd::SubGrid g = rd::SubCubeReducer::grid_of_divisions(corner, 2.0f, 8);  // sides of 0.25 mm
  ss::Rng rng(11);
  std::vector<ss::Point> v;
  for (std::uint32_t a = 0; a < 8; a += 2)
    for (std::uint32_t b = 0; b < 8; ++b)
      for (std::uint32_t c = 0; c < 8; c += 3) {  // a sub-cube's centre, jittered within its middle half
        const auto at = [&](std::uint32_t q, double o) {
          return static_cast<float>(o + 0.25 * (q + 0.25 + 0.5 * static_cast<double>(rng.uniform())));
        };
        v.push_back({at(a, corner[0]), at(b, corner[1]), at(c, corner[2]), 0.0f, static_cast<std::uint32_t>(v.size())});
      }
  std::vector<ss::Point> out(256);
  for (const rd::SubPick pick : {rd::SubPick::kGravity, rd::SubPick::kBoxCentre}) {
    const auto n = static_cast<std::uint32_t>(v.size());
    std::uint32_t k = red.r.reduce(v.data(), n, g, pick, out.data());
    EXPECT_EQ(k, n);
    EXPECT_EQ(check(v, tags(out, k), g, pick), "");
    // One more point, in the first point's sub-cube: n + 1 points, n sub-cubes.
    auto w = v;
    w.push_back({v[0].x_mm + 0.01f, v[0].y_mm, v[0].z_mm, 0.0f, n});
    k = red.r.reduce(w.data(), n + 1, g, pick, out.data());
    EXPECT_EQ(k, n);
    EXPECT_EQ(check(w, tags(out, k), g, pick), "");
  }
}

namespace {
// A flat patch at height z stored line after line: `lines` scanlines `line_step` apart along x, each
// of `per_line` points `point_step` apart along y, tagged with their index.
std::vector<ss::Point> scanlines_patch(std::uint32_t lines, std::uint32_t per_line, float line_step, float point_step,
                                       float z) {
  std::vector<ss::Point> v;
  for (std::uint32_t line = 0; line < lines; ++line)
    for (std::uint32_t i = 0; i < per_line; ++i)
      v.push_back({line_step * static_cast<float>(line), point_step * static_cast<float>(i), z, 0.0f, line * per_line + i});
  return v;
}
}  // namespace

TEST(StratifiedSampler, EveryQuadrantOfAFullPatchKeepsOnePoint) {
  // A flat 12 x 12 patch stored line after line, asked for 4 of its 144 points: a 2 x 2 grid of
  // strata (the box is square), so one kept point in each quadrant, original and in input order.
  Sampler smp(1024);
  const std::vector<ss::Point> v = scanlines_patch(12, 12, 0.25f, 0.25f, 5.0f);
  std::vector<ss::Point> out(144);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    smp.s.seed(seed);
    const std::uint32_t k = smp.s.sample(v.data(), 144, 4.0f / 144.0f, out.data());
    ASSERT_EQ(k, 4u) << seed;
    int quadrants = 0;
    for (std::uint32_t j = 0; j < k; ++j) {
      const ss::Point& p = v[out[j].tag];
      EXPECT_EQ(p.x_mm, out[j].x_mm);
      EXPECT_EQ(p.y_mm, out[j].y_mm);
      if (j > 0) {
        EXPECT_LT(out[j - 1].tag, out[j].tag);
      }
      quadrants |= 1 << ((p.x_mm > 1.4f ? 2 : 0) + (p.y_mm > 1.4f ? 1 : 0));
    }
    EXPECT_EQ(quadrants, 15) << seed;
  }
}

TEST(StratifiedSampler, AStratumOfOddIndicesOnlyStillKeepsOne) {
  // 32 points alternating between x in [0, 1) (even indices) and x in [3, 4) (odd), asked for 2:
  // two strata side by side along x, the second holding odd indices only. The first look at every
  // second point misses it; it must still keep one (and the first stratum one).
  Sampler smp(1024);
  ss::Rng rng(5);
  std::vector<ss::Point> v, out(32);
  for (std::uint32_t i = 0; i < 32; ++i) {
    const float x = (i % 2 == 0 ? 0.0f : 3.0f) + static_cast<float>(rng.uniform());
    v.push_back({x, static_cast<float>(rng.uniform()), 0.0f, 0.0f, i});
  }
  const std::uint32_t k = smp.s.sample(v.data(), 32, 2.0f / 32.0f, out.data());
  ASSERT_EQ(k, 2u);
  EXPECT_EQ(out[0].tag % 2 + out[1].tag % 2, 1u);  // one of each half
  EXPECT_LT(std::min(out[0].x_mm, out[1].x_mm), 1.0f);
  EXPECT_GE(std::max(out[0].x_mm, out[1].x_mm), 3.0f);
}

TEST(StratifiedSampler, StrataRowsFallOnTheScanlines) {
  // Three scanlines 0.5 mm apart along travel (x), 20 points 0.08 mm apart on each, asked for 9.
  // The points' box is 1.0 x 1.52 mm, but the lines stand for bands 0.5 mm wide: 1.5 x 1.52. Over
  // the bands the grid is 3 x 3 (round(sqrt(9 x 1.5 / 1.52)) = 3 rows), one row on each line, and
  // every line keeps three points. Over the bare box it would be 2 x 5 (round(sqrt(9 / 1.52)) = 2
  // rows for three lines, ten points): one line's points all half a line or more from a kept one.
  Sampler smp(1024);
  const std::vector<ss::Point> v = scanlines_patch(3, 20, 0.5f, 0.08f, 2.0f);
  std::vector<ss::Point> out(60);
  smp.s.set_travel(0, 0.5f);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    smp.s.seed(seed);
    const std::uint32_t k = smp.s.sample(v.data(), 60, 9.0f / 60.0f, out.data());
    ASSERT_EQ(k, 9u) << seed;
    int per_line[3] = {0, 0, 0};
    for (std::uint32_t j = 0; j < k; ++j) ++per_line[out[j].tag / 20];
    EXPECT_EQ(per_line[0], 3) << seed;
    EXPECT_EQ(per_line[1], 3) << seed;
    EXPECT_EQ(per_line[2], 3) << seed;
  }
}

TEST(StratifiedSampler, APatchCoveringHalfItsBoxStillKeepsAboutK) {
  // A slanted face cut by a cell boundary covers a triangle of its box. 41 x 41 points on a
  // 0.025 mm grid over the unit square, those with u + v <= 1 (861), asked for 16: a 4 x 4 grid of
  // strata, of which the 13 with row + col <= 4 hold points (a stratum's corner (row/4, col/4) is a
  // point when row + col = 4), so 13 kept where 16 were asked, two or more short. Once more with
  // round(16 x 16 / 13) = 20 strata, 4 x 5 (round(sqrt 20) = 4 rows, 20 / 4 = 5 columns): stratum
  // (row, col) holds a point when row / 4 + col / 5 <= 1, which 5 + 4 + 3 + 2 = 14 do.
  Sampler smp(1024);
  std::vector<ss::Point> v;
  for (std::uint32_t i = 0; i <= 40; ++i)
    for (std::uint32_t j = 0; i + j <= 40; ++j)
      v.push_back({0.025f * static_cast<float>(i), 0.025f * static_cast<float>(j), 1.0f, 0.0f,
                   static_cast<std::uint32_t>(v.size())});
  ASSERT_EQ(v.size(), 861u);
  std::vector<ss::Point> out(v.size());
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    smp.s.seed(seed);
    const std::uint32_t k = smp.s.sample(v.data(), 861, 16.0f / 861.0f, out.data());
    EXPECT_EQ(k, 14u) << seed;
  }
}

TEST(StratifiedSampler, AStrayPointDoesNotTurnAFaceOnItsSide) {
  // A web's face in the x-z plane, 12 lines 0.25 mm apart along x of 12 points 0.25 mm apart along z
  // (2.75 mm a side), and one stray return 2.9 mm off it along y, at (1.4, 2.9, 1.4): the box is
  // longer along y than along x or z. Asked for 4 of the 145: the face is thin along y (its points'
  // spread along y is 2.9 / sqrt(145) = 0.24 mm, along x and z 2.75 / sqrt(12) = 0.79 mm), so 2 x 2
  // strata over x and z, one face point in each quadrant (the stray point, 0.32 mm or more from
  // its stratum's spot, loses to the face point within 0.18 mm of it). Over the box's thin axis
  // (x or z), one row of the strata would lie beside the face, holding the stray point alone.
  Sampler smp(1024);
  std::vector<ss::Point> v;
  for (std::uint32_t line = 0; line < 12; ++line)
    for (std::uint32_t i = 0; i < 12; ++i)
      v.push_back({0.25f * static_cast<float>(line), 0.0f, 0.25f * static_cast<float>(i), 0.0f,
                   static_cast<std::uint32_t>(v.size())});
  v.push_back({1.4f, 2.9f, 1.4f, 0.0f, static_cast<std::uint32_t>(v.size())});
  std::vector<ss::Point> out(v.size());
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    smp.s.seed(seed);
    const std::uint32_t k = smp.s.sample(v.data(), 145, 4.0f / 145.0f, out.data());
    ASSERT_EQ(k, 4u) << seed;
    int quadrants = 0;
    for (std::uint32_t j = 0; j < k; ++j) {
      EXPECT_EQ(out[j].y_mm, 0.0f) << seed;
      quadrants |= 1 << ((out[j].x_mm > 1.4f ? 2 : 0) + (out[j].z_mm > 1.4f ? 1 : 0));
    }
    EXPECT_EQ(quadrants, 15) << seed;
  }
}

// set_point_area: a strip of one row (a plate's end face seen edge-on in one cell: one point a
// scanline, 13 lines 0.25 mm apart, 3.25 mm with the lines' bands) at a rate of 0.06 asks for one
// point by its count (0.8 rounds to 1), which leaves its ends 1.6 mm bare. The scan's nominal density
// (0.2 mm x 0.25 mm a point) makes the plate's strata s0 = sqrt(0.05 / 0.06) = 0.91 mm a side, so the
// strip keeps a point about every s0 of its length: no point of it farther than s0 from a kept one.
TEST(StratifiedSampler, AStripKeepsAPointEveryPlateStratumOfItsLength) {
  Sampler smp(1024);
  std::vector<ss::Point> v;
  for (std::uint32_t line = 0; line < 13; ++line)
    v.push_back({0.25f * static_cast<float>(line), 0.0f, 0.003f * static_cast<float>(line % 3), 0.0f, line});
  std::vector<ss::Point> out(v.size());
  smp.s.set_travel(0, 0.25f);
  smp.s.set_point_area(0.2f * 0.25f);
  const float r = 0.06f, s0 = std::sqrt(0.05f / r);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    smp.s.seed(seed);
    const std::uint32_t k = smp.s.sample(v.data(), 13, r, out.data());
    ASSERT_GE(k, 3u) << seed;
    float worst = 0.0f;
    for (const auto& p : v) {
      float best = 1e9f;
      for (std::uint32_t j = 0; j < k; ++j) best = std::min(best, std::fabs(p.x_mm - out[j].x_mm));
      worst = std::max(worst, best);
    }
    EXPECT_LE(worst, s0) << seed;
  }
}

// set_point_area: a plate's top (z = 0, 11 x 11 points 0.25 mm apart) and its end face (x = 2.5,
// z down to -2.5, 11 x 11) in one cell: as thick (2.5 mm) as its strata are wide, so it is
// stratified in layers along z, and the end face keeps points of its own: none of its points farther
// than 1.5 plate strata from a kept one. In one layer the top's strata hold the face's points too,
// and the face keeps a point only where it wins a stratum from the top.
TEST(StratifiedSampler, TwoFacesInACellKeepPointsOnBoth) {
  Sampler smp(1024);
  std::vector<ss::Point> v;
  for (std::uint32_t i = 0; i < 11; ++i)
    for (std::uint32_t j = 0; j < 11; ++j)
      v.push_back({0.25f * static_cast<float>(i), 0.25f * static_cast<float>(j), 0.0f, 0.0f, 0});
  for (std::uint32_t i = 0; i < 11; ++i)
    for (std::uint32_t j = 1; j <= 10; ++j)
      v.push_back({2.5f, 0.25f * static_cast<float>(i), -0.25f * static_cast<float>(j), 0.0f, 1});
  const auto n = static_cast<std::uint32_t>(v.size());
  std::vector<ss::Point> out(n);
  smp.s.set_point_area(0.25f * 0.25f);
  const float r = 0.06f, s0 = std::sqrt(0.0625f / r);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    smp.s.seed(seed);
    const std::uint32_t k = smp.s.sample(v.data(), n, r, out.data());
    float worst = 0.0f;
    for (const auto& p : v) {
      if (p.tag != 1) continue;
      float best = 1e9f;
      for (std::uint32_t j = 0; j < k; ++j) {
        const float dx = p.x_mm - out[j].x_mm, dy = p.y_mm - out[j].y_mm, dz = p.z_mm - out[j].z_mm;
        best = std::min(best, std::sqrt(dx * dx + dy * dy + dz * dz));
      }
      worst = std::max(worst, best);
    }
    EXPECT_LE(worst, 1.5f * s0) << seed << " kept " << k;
  }
}

// set_point_area: a face seen edge-on in one cell: two rows 1.1 mm apart (a grazing sensor's) on
// 16 scanlines 0.25 mm apart, where the plate's rows are 0.2 mm apart. Each row stands for a band
// one of its own spacings wide, as each line does along the travel, so the cell is 2.2 mm of bands
// across, not the 1.1 mm between its rows, and keeps by area 11 points, 4 x 3 strata, a row of them
// on each row: no point farther than a plate stratum's side s0 = sqrt(0.05 / 0.06) = 0.91 mm from
// a kept one. Without the bands it asks 5 points in 5 x 1 strata, the two rows compete for each,
// and a row's points are 1.1 mm and more from a kept point where the other row won.
TEST(StratifiedSampler, RowsOfAFaceSeenEdgeOnAreBandsOfTheirOwnSpacing) {
  Sampler smp(1024);
  std::vector<ss::Point> v;
  for (std::uint32_t line = 0; line < 16; ++line)
    for (std::uint32_t row = 0; row < 2; ++row)
      v.push_back({0.25f * static_cast<float>(line), 0.0f, -1.1f * static_cast<float>(row), 0.0f, row});
  const auto n = static_cast<std::uint32_t>(v.size());
  std::vector<ss::Point> out(n);
  smp.s.set_travel(0, 0.25f);
  smp.s.set_point_area(0.2f * 0.25f);
  const float r = 0.06f, s0 = std::sqrt(0.05f / r);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    smp.s.seed(seed);
    const std::uint32_t k = smp.s.sample(v.data(), n, r, out.data());
    float worst = 0.0f;
    for (const auto& p : v) {
      float best = 1e9f;
      for (std::uint32_t j = 0; j < k; ++j) {
        const float dx = p.x_mm - out[j].x_mm, dz = p.z_mm - out[j].z_mm;
        best = std::min(best, std::sqrt(dx * dx + dz * dz));
      }
      worst = std::max(worst, best);
    }
    EXPECT_LE(worst, s0) << seed << " kept " << k;
  }
}

// sample's r_area: a cell asked by its count at one rate keeps by area at another. A full plate
// patch (11 x 11 points at the nominal density) asked for none by count keeps what its area asks
// at r_area: with r_area 0.1, about 0.1 x 121.
TEST(StratifiedSampler, TheAreaRuleKeepsItsOwnRate) {
  Sampler smp(1024);
  std::vector<ss::Point> v;
  for (std::uint32_t i = 0; i < 11; ++i)
    for (std::uint32_t j = 0; j < 11; ++j)
      v.push_back({0.25f * static_cast<float>(i), 0.2f * static_cast<float>(j), 0.0f, 0.0f, 0});
  const auto n = static_cast<std::uint32_t>(v.size());
  std::vector<ss::Point> out(n);
  smp.s.set_travel(0, 0.25f);
  smp.s.set_point_area(0.2f * 0.25f);
  const std::uint32_t k = smp.s.sample(v.data(), n, 0.0f, out.data(), 0.1f);
  EXPECT_GE(k, 10u);
  EXPECT_LE(k, 16u);
}

// When the steep cells cannot all keep the steep rate, the budget goes first to the cells of most
// curvature over the threshold: 1,000 points at 32x the threshold keep steep_keep, 6,000 at 1x
// (a warped plate just over it) what is left, and the rates still spend the target. One rate for
// both (r.steep, as before 2026-12-25) keeps 0.21 of the bead's points, not 0.9. Only when that
// one rate is under kByCurvatureUnder x the flat rate: with room, curvature makes no difference.
TEST(RateController, AShortSteepBudgetGoesFirstToTheCellsOfMostCurvature) {
  rd::RateController rc;
  rc.set_target(0.15f);
  rc.set_flat_share(0.4f);
  const auto cell = [&](std::uint32_t n, bool own, float over) {
    rc.finished(n, static_cast<std::uint32_t>(0.15f * static_cast<float>(n) + 0.5f), own, false, 0.0f, over);
  };
  for (int i = 0; i < 50; ++i) cell(100, false, 1.0f);
  for (int i = 0; i < 60; ++i) cell(100, true, 1.0f);
  for (int i = 0; i < 10; ++i) cell(100, true, 32.0f);
  ASSERT_NEAR(rc.corrected(), 0.15f, 1e-4f);
  const rd::Rates r = rc.octree_rates(0.9f);
  EXPECT_LT(r.steep, rd::RateController::kByCurvatureUnder * r.flat);  // one rate for both: 0.21
  const float bead = rd::RateController::steep_rate(r, 0.9f, 32.0f), plate = rd::RateController::steep_rate(r, 0.9f, 1.0f);
  EXPECT_NEAR(bead, 0.9f, 1e-4f);
  EXPECT_LT(plate, r.steep);
  EXPECT_GT(plate, r.flat);
  const float spent = (5000.0f * r.flat + 6000.0f * plate + 1000.0f * bead) / 12000.0f;
  EXPECT_NEAR(spent, 0.15f, 2e-3f);
  rd::RateController roomy;
  roomy.set_target(0.15f);
  for (int i = 0; i < 110; ++i) roomy.finished(100, 15, false, false, 0.0f);
  for (int i = 0; i < 10; ++i) roomy.finished(100, 15, true, false, 0.0f, i < 5 ? 1.0f : 32.0f);
  const rd::Rates q = roomy.octree_rates(0.9f);
  EXPECT_EQ(rd::RateController::steep_rate(q, 0.9f, 1.0f), q.steep);
  EXPECT_EQ(rd::RateController::steep_rate(q, 0.9f, 32.0f), q.steep);
}

// Flat cells that keep more than their rate (the area rule in sparse cells) are asked less by
// count after them (Rates::flat_count), never below 0, and the flat rate the area rule keeps by is
// unchanged; cells that keep their rate leave the count at it.
TEST(RateController, FlatCellsOverTheirRateAreAskedLessByCount) {
  rd::RateController rc;
  rc.set_target(0.15f);
  for (int i = 0; i < 100; ++i) rc.finished(100, 15, false, false, 0.0f);
  const rd::Rates before = rc.octree_rates(0.9f);
  EXPECT_FLOAT_EQ(before.flat_count, before.flat);
  const float f = before.flat;  // 0.15: no steep cell yet, the plate has the whole target
  const auto kept = [&](float share) { return static_cast<std::uint32_t>(share * 100.0f + 0.5f); };
  for (int i = 0; i < 20; ++i) rc.flat_finished(100, kept(2.0f * f), f);  // 15 points a cell over
  const rd::Rates after = rc.octree_rates(0.9f);
  EXPECT_FLOAT_EQ(after.flat, before.flat);
  EXPECT_NEAR(after.flat_count, f - 300.0f / rd::RateController::kHorizonPoints, 1e-4f);
  for (int i = 0; i < 10000; ++i) rc.flat_finished(100, 100, f);  // bounded: at most the flat rate
  EXPECT_NEAR(rc.octree_rates(0.9f).flat_count, 0.0f, 1e-6f);
  for (int i = 0; i < 100000; ++i) rc.flat_finished(100, 0, f);  // and paid back, no debt below 0
  EXPECT_FLOAT_EQ(rc.octree_rates(0.9f).flat_count, rc.octree_rates(0.9f).flat);
}

// The samplers' rounding of counts and divisions against std::round: every half, its two float
// neighbours and a spread of other values up to 4096; NaN and the negatives give 0.
// The rates spend the target exactly when every cell keeps its rate: a hand-written budget over
// flat points at the flat rate, own-steep points at the steep rate and each dilated cell's points
// at flat + mix (steep - flat). Two dilated cells of different mixes (their points 1/256-exact).
TEST(RateController, TheRatesSpendTheTargetWithEachDilatedCellsMix) {
  rd::RateController rc;
  rc.set_target(0.15f);
  rc.set_flat_share(0.4f);
  // 7,000 flat, 2,000 own steep, 512 dilated at mix 0.25 and 512 at mix 0.5 (a mean of neither 0.5
  // nor kDilatedMix); every cell kept its
  // share of the target, so the error integral is zero.
  const auto cell = [&](std::uint32_t n, bool own, bool dil, float mix) {
    rc.finished(n, static_cast<std::uint32_t>(0.15f * static_cast<float>(n) + 0.5f), own, dil, mix);
  };
  for (int i = 0; i < 70; ++i) cell(100, false, false, 0.0f);
  for (int i = 0; i < 20; ++i) cell(100, true, false, 0.0f);
  cell(512, false, true, 0.25f);
  cell(512, false, true, 0.5f);
  const float total = 10024.0f;
  ASSERT_NEAR(rc.corrected(), 0.15f, 1e-4f);
  const rd::Rates r = rc.octree_rates(0.9f);
  EXPECT_NEAR(r.flat, 0.4f * 0.15f, 1e-5f);  // the steep cells have room: the plate keeps its share
  const float spent = (7000.0f * r.flat + 2000.0f * r.steep + 512.0f * (r.flat + 0.25f * (r.steep - r.flat)) +
                       512.0f * (r.flat + 0.5f * (r.steep - r.flat))) / total;
  EXPECT_NEAR(spent, 0.15f, 1e-4f);
  // A dilated cell's mix: its curvature's share of the threshold, between kDilatedMix and 1.
  EXPECT_EQ(rd::RateController::dilated_mix(0.0f, 0.08f), rd::RateController::kDilatedMix);
  EXPECT_FLOAT_EQ(rd::RateController::dilated_mix(0.06f, 0.08f), 0.75f);
  EXPECT_EQ(rd::RateController::dilated_mix(0.2f, 0.08f), 1.0f);
  EXPECT_EQ(rd::RateController::dilated_mix(0.05f, 0.0f), rd::RateController::kDilatedMix);
  // Under a target without the floor: down to 0 (the flat rate), the same above it.
  EXPECT_EQ(rd::RateController::dilated_mix(0.0f, 0.08f, true), 0.0f);
  EXPECT_FLOAT_EQ(rd::RateController::dilated_mix(0.01f, 0.08f, true), 0.125f);
  EXPECT_FLOAT_EQ(rd::RateController::dilated_mix(0.06f, 0.08f, true), 0.75f);
  EXPECT_EQ(rd::RateController::dilated_mix(0.2f, 0.08f, true), 1.0f);
}

TEST(Rounding, RoundCountIsStdRound) {
  for (int h = 0; h <= 8192; ++h) {
    const float half = static_cast<float>(h) * 0.5f;
    for (const float x : {std::nextafter(half, -1.0f), half, std::nextafter(half, 1e9f), half + 0.2f, half + 0.37f}) {
      if (x < 0.0f) continue;
      ASSERT_EQ(ss::round_count(x), static_cast<std::uint32_t>(std::round(x))) << x;
    }
  }
  EXPECT_EQ(ss::round_count(std::nanf("")), 0u);
  EXPECT_EQ(ss::round_count(-0.7f), 0u);
  EXPECT_EQ(ss::round_count(0.5f), 1u);
  EXPECT_EQ(ss::round_count(0.49999997f), 0u);
}
