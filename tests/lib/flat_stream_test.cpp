// Config::flat_stream (issue #38, section 1): cells predicted flat by the cell behind them store a
// share of their points; at their finish they are classified as any cell, and a predicted-flat
// cell that proves steep is reduced as steep from what it stored.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "seamstream/classify/threshold.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/simplifier.hpp"
#include "test_util.hpp"

namespace ss = seamstream;

namespace {

struct Cell {
  ss::CellInfo info;
  float x, y;  // the mean of its kept points
};

struct FlatOut {
  std::vector<ss::Point> kept;
  std::map<std::uint64_t, Cell> cells;  // by octree code
};

void collect(void* ctx, const ss::Point* pts, std::size_t n, const ss::CellInfo& c) {
  auto* o = static_cast<FlatOut*>(ctx);
  o->kept.insert(o->kept.end(), pts, pts + n);
  float x = 0.0f, y = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    x += pts[i].x_mm;
    y += pts[i].y_mm;
  }
  const float k = n != 0 ? 1.0f / static_cast<float>(n) : 0.0f;
  o->cells[c.code] = Cell{c, x * k, y * k};
}

// A plate z = 0 scanned along x (lines along y, 0.25 mm apart both ways, 60 mm), with a groove
// 0.6 mm deep and 4 mm wide around y = 21 from x = 30 on: z = -0.3 |y - 21| within 2 mm of it,
// -0.6 within 3 mm (flat bottom edges: creases at y = 19, 21 and 23). The groove lies inside the
// plate's band of cells (z in [-1, 1) with the volume below), so its first cells have cells behind
// them that finished flat: predicted flat, they prove steep.
ss::test::Scan groove_scan() {
  ss::test::Scan s;
  ss::Rng rng(7);
  const int lines = 240, per_line = 161;
  s.points.reserve(static_cast<std::size_t>(lines * per_line));
  for (int l = 0; l < lines; ++l) {
    const float x = 0.25f * static_cast<float>(l);
    for (int i = 0; i < per_line; ++i) {
      const float y = 0.25f * static_cast<float>(i);
      float z = 0.0f;
      if (x >= 30.0f) {
        const float d = std::fabs(y - 21.0f);
        if (d < 2.0f) z = -0.3f * d;
        else if (d < 3.0f) z = -0.6f;
      }
      z += 0.005f * (static_cast<float>(rng.below(1001)) / 500.0f - 1.0f);  // +-5 um
      s.points.push_back(ss::Point{x, y, z, 0.0f, 0u});
    }
  }
  for (int l = 0; l < lines; ++l) {
    ss::Scanline line;
    line.points = s.points.data() + static_cast<std::size_t>(l * per_line);
    line.count = static_cast<std::size_t>(per_line);
    line.header.sequence = static_cast<std::uint32_t>(l);
    s.lines.push_back(line);
  }
  return s;
}

ss::Config groove_config(bool on) {
  ss::Config c;
  c.cell_mm = 2.0f;
  c.cross_min_mm[0] = -100.0f;  // y: cells [2n, 2n + 2)
  c.cross_max_mm[0] = 100.0f;
  c.cross_min_mm[1] = -101.0f;  // z: the plate and the groove in [-1, 1)
  c.cross_max_mm[1] = 100.0f;
  c.target_keep = 0.15f;
  c.flat_stream = on;
  return c;
}

// Streams the scan; *window_peak: the most points stored in the window after any push from the
// 8 x calib_scanlines-th on (the first pushes' peak is the calibration's buffer and its replay, the
// same with and without the switch).
FlatOut run(const ss::Config& cfg, const ss::test::Scan& scan, ss::Stats* stats, bool check_each = false,
        std::uint64_t* window_peak = nullptr) {
  FlatOut o;
  std::string err;
  auto h = ss::Harness::make(cfg, ss::Budget{}, &err, collect, &o);
  EXPECT_TRUE(h) << err;
  if (!h) return o;
  for (const ss::Scanline& l : scan.lines) {
    EXPECT_EQ(h->stage().push(l), ss::Status::kOk);
    if (window_peak != nullptr && h->stage().stats().scanlines > 8u * cfg.calib_scanlines)
      *window_peak = std::max(*window_peak, h->stage().stats().live_points);
    if (check_each) {
      EXPECT_TRUE(h->stage().stats().balanced());
      EXPECT_TRUE(h->stage().self_check());
    }
  }
  EXPECT_EQ(h->stage().flush(), ss::Status::kOk);
  *stats = h->stage().stats();
  return o;
}

float nearest_sq(const std::vector<ss::Point>& kept, const ss::Point& p) {
  float best = 1e30f;
  for (const ss::Point& q : kept) {
    const float dx = q.x_mm - p.x_mm, dy = q.y_mm - p.y_mm, dz = q.z_mm - p.z_mm;
    best = std::min(best, dx * dx + dy * dy + dz * dz);
  }
  return best;
}

// The groove's cells (their creases within the cell's cross band, x from 30 mm) steep in `off`: how
// many, and how many of them are steep in `on` too.
std::pair<std::size_t, std::size_t> groove_steep(const FlatOut& off, const FlatOut& on) {
  std::size_t steep_off = 0, steep_both = 0;
  for (const auto& [code, c] : off.cells) {
    if (c.info.cls != ss::PointClass::kSteep || c.x < 30.0f || c.y < 18.0f || c.y > 24.0f) continue;
    ++steep_off;
    const auto it = on.cells.find(code);
    if (it != on.cells.end() && it->second.info.cls == ss::PointClass::kSteep) ++steep_both;
  }
  return {steep_off, steep_both};
}

}  // namespace

// The groove's first slabs are predicted flat (their cells behind are plate) and prove steep: they
// must be classified steep as without the switch, and keep the groove as densely: no input point of
// the groove farther from a kept point than 0.5 mm (the flat reduction there leaves 1 mm holes).
TEST(FlatStream, APredictedFlatCellThatProvesSteepComesOutSteep) {
  const ss::test::Scan scan = groove_scan();
  ss::Stats on_st, off_st;
  const FlatOut on = run(groove_config(true), scan, &on_st, true);
  const FlatOut off = run(groove_config(false), scan, &off_st);
  EXPECT_GT(on_st.cells_thinned, 0u);
  EXPECT_GE(on_st.thinned_steep, 3u) << "the groove's first cells were not predicted flat";
  EXPECT_EQ(off_st.thinned_steep, 0u);
  // Every cell of the groove (its creases within the cell's cross band) steep without the switch is
  // steep with it. (The plate's few cells steep by noise alone, 5 um against a threshold of
  // 0.008 / mm, are left out: their fit sees other points with the switch.)
  const auto [steep_off, steep_both] = groove_steep(off, on);
  EXPECT_GE(steep_off, 40u);
  EXPECT_EQ(steep_both, steep_off) << "a predicted-flat cell that is steep was reduced as flat";
  // The groove's points from its start on (x 30-40 mm: the predicted slabs and the next ones).
  float worst = 0.0f;
  for (const ss::Point& p : scan.points)
    if (p.x_mm >= 30.0f && p.x_mm < 40.0f && std::fabs(p.y_mm - 21.0f) <= 2.0f)
      worst = std::max(worst, std::sqrt(nearest_sq(on.kept, p)));
  EXPECT_LT(worst, 0.5f) << "a hole in the groove's first cells";
  EXPECT_TRUE(on_st.balanced());
  EXPECT_EQ(on_st.live_points, 0u);
}

// Config::flat_stream_screen: most predicted-flat cells are re-checked by the plane screen instead of the fit, and the
// groove's first cells, predicted flat, fail it: they are fitted and come out steep (every cell of
// the groove steep without the switch is steep with it, as in the test above).
TEST(FlatStream, ThePlaneScreenPassesThePlateAndNotTheGroove) {
  const ss::test::Scan scan = groove_scan();
  ss::Stats on_st, off_st, fit_st;
  ss::Config cfg = groove_config(true);
  cfg.flat_stream_screen = true;
  const FlatOut on = run(cfg, scan, &on_st, true);
  const FlatOut off = run(groove_config(false), scan, &off_st);
  (void)run(groove_config(true), scan, &fit_st);  // flat_stream without the screen: every cell fitted
  EXPECT_EQ(off_st.cells_screened, 0u);
  EXPECT_EQ(fit_st.cells_screened, 0u);
  EXPECT_TRUE(on_st.balanced());
  EXPECT_GT(on_st.cells_screened, on_st.cells_thinned / 2) << "the screen replaced few fits";
  EXPECT_LE(on_st.cells_screened + on_st.thinned_steep, on_st.cells_thinned);
  const auto [steep_off, steep_both] = groove_steep(off, on);
  EXPECT_GE(steep_off, 40u);
  EXPECT_EQ(steep_both, steep_off) << "a groove cell passed the screen";
}

// A fitted cell standing for the screened cells of its column adds its curvature with their
// weight: at each recompute the threshold is that of as many single adds.
TEST(FlatStream, AWeightedThresholdAddIsThatManyAdds) {
  ss::classify::CurvatureThreshold a, b;
  ss::Rng rng(11);
  std::uint64_t n = 0;
  const auto h_of = [&rng]() { return 0.001f * static_cast<float>(1 + rng.below(1000)); };
  for (; n < 64; ++n) {  // under 64 cells every add recomputes
    const float h = h_of();
    const std::uint32_t w = 1 + rng.below(3);
    a.add(h, w);
    for (std::uint32_t i = 0; i < w; ++i) b.add(h);
    n += w - 1;
    ASSERT_EQ(a.threshold(), b.threshold()) << n;
  }
  for (int step = 0; step < 200; ++step) {  // then every 16th: batches that end on one
    const float h = h_of();
    const auto w = static_cast<std::uint32_t>(16 - n % 16 + 16 * rng.below(2));
    a.add(h, w);
    for (std::uint32_t i = 0; i < w; ++i) b.add(h);
    n += w;
    ASSERT_EQ(a.count(), b.count());
    ASSERT_EQ(a.threshold(), b.threshold()) << step;
    ASSERT_EQ(a.median(), b.median()) << step;
    ASSERT_FLOAT_EQ(a.mean(), b.mean()) << step;
  }
  const float t = a.threshold();
  a.add(1.0f, 0);  // weight 0 adds nothing
  EXPECT_EQ(a.count(), b.count());
  EXPECT_EQ(a.threshold(), t);
}

// The counters add up after every push on the simulator's scan (points_in = kept + represented +
// rejected + live), the thinned points are in `represented`, and the window stores fewer points.
TEST(FlatStream, CountersAddUpAndTheWindowStoresFewerPoints) {
  const ss::test::Scan scan = ss::test::make_scan(ss::test::short_sim(60.0f));
  ss::Config cfg;
  cfg.target_keep = 0.15f;
  ss::Stats off_st, on_st;
  std::uint64_t off_peak = 0, on_peak = 0;
  (void)run(cfg, scan, &off_st, false, &off_peak);
  cfg.flat_stream = true;
  const FlatOut on = run(cfg, scan, &on_st, true, &on_peak);
  EXPECT_TRUE(on_st.balanced());
  EXPECT_EQ(on_st.live_points, 0u);
  EXPECT_GT(on_st.thinned_points, on_st.points_in / 4) << "most of the plate should be thinned";
  EXPECT_LE(on_st.thinned_points, on_st.represented);
  EXPECT_GT(on_st.cells_thinned, 0u);
  EXPECT_EQ(on_st.kept(), on.kept.size());
  // Every finished cell kept a point (the floor), the thinned ones too, however few points they got.
  EXPECT_EQ(on.cells.size(), on_st.cells_flat + on_st.cells_steep) << "a finished cell kept no point";
  // The kept fraction still converges on the target.
  EXPECT_NEAR(static_cast<double>(on_st.kept()) / static_cast<double>(on_st.points_in), 0.15, 0.01);
  EXPECT_LT(on_peak, off_peak * 7 / 10) << "most points stored " << on_peak << " against " << off_peak;
  std::printf("window's most stored points after calibration: %llu, %llu without the switch\n",
              static_cast<unsigned long long>(on_peak), static_cast<unsigned long long>(off_peak));
}

// With a slack so large that no cell would store under 3/4 of its points, no cell is thinned and
// the output is the switch's off output, point for point (the switch's plumbing changes nothing
// else).
TEST(FlatStream, WhenNoCellIsThinnedTheOutputIsTheDefaults) {
  const ss::test::Scan scan = ss::test::make_scan(ss::test::short_sim(40.0f));
  ss::Config cfg;
  cfg.target_keep = 0.15f;
  ss::Stats a_st, b_st;
  const FlatOut a = run(cfg, scan, &a_st);
  cfg.flat_stream = true;
  cfg.flat_stream_slack = 1000.0f;
  const FlatOut b = run(cfg, scan, &b_st);
  EXPECT_EQ(b_st.cells_thinned, 0u);
  ASSERT_EQ(a.kept.size(), b.kept.size());
  for (std::size_t i = 0; i < a.kept.size(); ++i) {
    ASSERT_EQ(a.kept[i].x_mm, b.kept[i].x_mm) << i;
    ASSERT_EQ(a.kept[i].y_mm, b.kept[i].y_mm) << i;
    ASSERT_EQ(a.kept[i].z_mm, b.kept[i].z_mm) << i;
  }
}

// A slack under 1 (a cell asked to store less than it keeps) is refused.
TEST(FlatStream, ASlackUnderOneIsRefused) {
  ss::Config cfg;
  cfg.flat_stream = true;
  cfg.flat_stream_slack = 0.5f;
  std::string err;
  EXPECT_FALSE(ss::Harness::make(cfg, ss::Budget{}, &err, collect, nullptr));
}
