// Regression tests for the bugs found in the core (issue #8, part 2). Each expected value comes
// from the contract in simplifier.hpp or from a hand calculation written next to it, never from a
// run of the code under test; each test failed on the code before its fix.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <tuple>
#include <vector>

#include "seamstream/simplifier.hpp"
#include "seamstream/window/octree.hpp"
#include "test_util.hpp"
#include "cross_split.hpp"

namespace ss = seamstream;
using ss::test::make_scan;
using ss::test::short_sim;

namespace {

// A Simplifier in a vector-backed arena with a caller callback.
struct Owned {
  std::vector<unsigned char> raw;
  ss::Simplifier* s = nullptr;
  Owned(const ss::Config& cfg, const ss::Budget& bud, ss::EmitFn fn, void* ctx) {
    const std::size_t need = ss::Simplifier::required_bytes(cfg, bud);
    raw.resize(need + ss::kArenaAlignment);
    ss::Status st;
    s = ss::Simplifier::create(cfg, bud, ss::align_up(raw.data(), ss::kArenaAlignment), need, fn, ctx, &st);
  }
};

struct CellRecord {
  ss::PointClass cls;
  bool own_steep;
};
using CellKey = std::tuple<std::int64_t, std::uint32_t, std::uint32_t>;

void record_cell(void* ctx, const ss::Point*, std::size_t, const ss::CellInfo& c) {
  auto* m = static_cast<std::map<CellKey, CellRecord>*>(ctx);
  const auto ix = ss::octree::decode(c.code);
  (*m)[CellKey{c.travel_index, ix.j, ix.k}] =
      CellRecord{c.cls, c.threshold > 0.0f && c.curvature > c.threshold};
}

// Every emitted neighbour of a cell whose own curvature was steep came out steep.
// `span` 1: the 26-neighbourhood; 0: the 8 in the same cross-section slab.
std::size_t flat_neighbours_of_steep(const std::map<CellKey, CellRecord>& cells, int span, std::size_t* steep_cells) {
  std::size_t bad = 0;
  *steep_cells = 0;
  for (const auto& [k, r] : cells) {
    if (!r.own_steep) continue;
    ++*steep_cells;
    for (int di = -span; di <= span; ++di)
      for (int dj = -1; dj <= 1; ++dj)
        for (int dk = -1; dk <= 1; ++dk) {
          const CellKey n{std::get<0>(k) + di, std::get<1>(k) + static_cast<std::uint32_t>(dj),
                          std::get<2>(k) + static_cast<std::uint32_t>(dk)};
          auto it = cells.find(n);
          if (it != cells.end() && it->second.cls != ss::PointClass::kSteep) ++bad;
        }
  }
  return bad;
}

}  // namespace

// Bug 1: with --dilate full, a slab was reduced before the slab after it was classified, so the
// cells behind a steep cell came out flat.
TEST(Regression, DilateFullMarksNeighboursInTheNextSlabBeforeReducing) {
  SEAMSTREAM_CROSS_AARCH64_ONLY();
  const auto scan = make_scan(short_sim(80.0f));
  for (ss::Dilate d : {ss::Dilate::kFull, ss::Dilate::kCrossSection}) {
    ss::Config cfg;
    cfg.dilate = d;
    std::map<CellKey, CellRecord> cells;
    Owned o(cfg, ss::Budget{}, &record_cell, &cells);
    ASSERT_NE(o.s, nullptr);
    for (const auto& l : scan.lines) ASSERT_EQ(o.s->push(l), ss::Status::kOk);
    ASSERT_EQ(o.s->flush(), ss::Status::kOk);
    ASSERT_EQ(o.s->stats().forced_finishes, 0u);  // in order: the dilation contract applies
    std::size_t steep = 0;
    EXPECT_EQ(flat_neighbours_of_steep(cells, d == ss::Dilate::kFull ? 1 : 0, &steep), 0u)
        << "dilate " << static_cast<int>(d);
    EXPECT_GT(steep, 20u);
  }
}

// Bug 2: points subsampled away inside a full cell were counted twice by the keep-rate controller
// (once on arrival, once in the cell's received count), so the kept rate overshot the target.
TEST(Regression, FullCellsDoNotSkewTheKeepRate) {
  SEAMSTREAM_CROSS_ARMHF_ONLY();
  const auto scan = make_scan(short_sim(120.0f));
  ss::Config cfg;
  cfg.target_keep = 0.15f;
  ss::Budget bud;
  bud.points_per_cell = 24;  // cells hold ~90 points: most overflow
  Owned o(cfg, bud, nullptr, nullptr);
  ASSERT_NE(o.s, nullptr);
  for (const auto& l : scan.lines) ASSERT_EQ(o.s->push(l), ss::Status::kOk);
  ASSERT_EQ(o.s->flush(), ss::Status::kOk);
  const auto& st = o.s->stats();
  ASSERT_GT(st.cell_overflow_points, st.points_in / 4);
  const double accepted = static_cast<double>(st.points_in - st.rejected_total());
  EXPECT_NEAR(static_cast<double>(st.kept()) / accepted, 0.15, 0.0075);  // within 5% of the target
}

// Bug 3: the age FIFO held live_cells entries with no capacity check; dead entries piled up,
// wrapped over live ones, and a cell outlived its age bound many times over.
TEST(Regression, AgeBoundHoldsWithAFewLiveCells) {
  ss::Config cfg;
  cfg.max_cell_age_points = 5000;
  cfg.cell_mm = 1.0f;
  ss::Budget bud;
  bud.live_cells = 128;
  struct Ctx {
    ss::Simplifier* s = nullptr;
    std::uint64_t worst = 0;
  } ctx;
  Owned o(cfg, bud,
          [](void* c, const ss::Point*, std::size_t, const ss::CellInfo& cell) {
            auto* x = static_cast<Ctx*>(c);
            x->worst = std::max(x->worst, x->s->stats().points_in - cell.born);
          },
          &ctx);
  ASSERT_NE(o.s, nullptr);
  ctx.s = o.s;
  // Each scanline: ten points across at the scan front, which advances half a cell per line (ten
  // cells born and finished every two lines), and one point far ahead of the front that keeps one
  // cell alive: only the age bound can finish that cell.
  std::vector<ss::Point> line(11);
  for (int i = 0; i < 1500; ++i) {
    for (int j = 0; j < 10; ++j) line[static_cast<std::size_t>(j)] = {0.5f * static_cast<float>(i), static_cast<float>(j) + 0.5f, 0.0f, 0, 0};
    line[10] = {800.5f, 0.5f, 0.0f, 0, 0};
    ASSERT_EQ(o.s->push({{}, line.data(), line.size()}), ss::Status::kOk);
  }
  EXPECT_GT(o.s->stats().aged_finishes, 2u);
  // The contract: finished within the bound plus the scanline whose push passed it.
  EXPECT_LE(ctx.worst, 5000u + line.size());
  ASSERT_EQ(o.s->flush(), ss::Status::kOk);
  EXPECT_TRUE(o.s->self_check());
}

// Bug 4: octree codes keep 21 bits of the travel index, so a window of more than 2^21 slabs lets
// two live cells share a code.
TEST(Regression, WindowLongerThanTheCodeIsRejected) {
  ss::Config cfg;
  cfg.cell_mm = 1.0f;
  ss::Budget bud;
  bud.calib_points = 0;
  bud.travel_slabs = 1u << 21;
  EXPECT_GT(ss::Simplifier::required_bytes(cfg, bud), 0u);
  bud.travel_slabs = 1u << 22;
  EXPECT_EQ(ss::Simplifier::required_bytes(cfg, bud), 0u);
}

// Bug 5: the cross volume [min, max) was cut to whole cells, so points in its last partial cell
// were rejected as outside.
TEST(Regression, CrossVolumeKeepsItsLastPartialCell) {
  ss::Config cfg;
  cfg.cell_mm = 3.0f;  // 10 mm / 3 mm: the fourth cell is a third inside the volume
  cfg.cross_min_mm[0] = 0.0f;
  cfg.cross_max_mm[0] = 10.0f;
  cfg.cross_min_mm[1] = 0.0f;
  cfg.cross_max_mm[1] = 10.0f;
  Owned o(cfg, ss::Budget{}, nullptr, nullptr);
  ASSERT_NE(o.s, nullptr);
  const std::vector<ss::Point> pts = {{1.0f, 9.5f, 9.5f, 0, 0},   // inside, last partial cell
                                      {1.0f, 0.0f, 9.99f, 0, 0},  // inside
                                      {1.0f, 10.0f, 5.0f, 0, 0},  // y == max: outside
                                      {1.0f, 5.0f, 11.0f, 0, 0},  // z > max: outside
                                      {1.0f, -0.1f, 5.0f, 0, 0}}; // y < min: outside
  ASSERT_EQ(o.s->push({{}, pts.data(), pts.size()}), ss::Status::kOk);
  ASSERT_EQ(o.s->flush(), ss::Status::kOk);
  EXPECT_EQ(o.s->stats().rejected_outside, 3u);
  EXPECT_EQ(o.s->stats().kept() + o.s->stats().represented, 2u);
}

// On 2026-12-22 (cb89077): the index path scaled a point's offset from the cross volume's origin by 1 / d0
// rounded to float, while the cells' boxes (what a point is tested against while it stays in a
// cell) are whole multiples of d0 from that origin. With the origin 10^6 cells away, as the
// Simplifier centres its volume, the two disagreed by up to 0.03 cell at d0 = 3 mm, and points in
// that strip beside a cell side went to the neighbouring cell. Expected cell: floor((y - min) / d0)
// in double (y + 3e6 is exact, the division correctly rounded).
TEST(Regression, EveryPointLandsInTheCellThatHoldsIt) {
  ss::Config cfg;
  cfg.mode = ss::Mode::kRandom;
  cfg.flat_keep = 1.0f;  // every point comes back out, with its cell
  cfg.cell_mm = 3.0f;    // 1 / 3 is inexact in float (and in double)
  cfg.cross_min_mm[0] = cfg.cross_min_mm[1] = -3.0e6f;  // 2 x 10^6 cells wide, under 2^21
  cfg.cross_max_mm[0] = cfg.cross_max_mm[1] = 3.0e6f;
  struct Ctx {
    std::size_t points = 0, wrong = 0;
  } ctx;
  Owned o(cfg, ss::Budget{},
          [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
            auto* x = static_cast<Ctx*>(c);
            const auto ix = ss::octree::decode(cell.code);
            for (std::size_t i = 0; i < n; ++i) {
              const double cj = std::floor((static_cast<double>(p[i].y_mm) + 3.0e6) / 3.0);
              const double ck = std::floor((static_cast<double>(p[i].z_mm) + 3.0e6) / 3.0);
              x->wrong += cj != static_cast<double>(ix.j) || ck != static_cast<double>(ix.k);
            }
            x->points += n;
          },
          &ctx);
  ASSERT_NE(o.s, nullptr);
  // Lines 1 mm apart along y over four cells, every second one backwards (a strip is entered from
  // either side), points 0.01 mm apart: a few in every strip beside a cell side; 900 points a
  // cell, under Budget::points_per_cell (none subsampled away).
  std::vector<ss::Point> line(1200);
  std::size_t in = 0;
  for (int i = 0; i < 12; ++i) {
    for (std::size_t j = 0; j < line.size(); ++j) {
      const std::size_t at = i % 2 == 0 ? j : line.size() - 1 - j;  // both ways across each side
      line[j] = {1.0f * static_cast<float>(i), 0.005f + 0.01f * static_cast<float>(at), 1.5f, 0, 0};
    }
    ASSERT_EQ(o.s->push({{}, line.data(), line.size()}), ss::Status::kOk);
    in += line.size();
  }
  ASSERT_EQ(o.s->flush(), ss::Status::kOk);
  EXPECT_EQ(ctx.points, in);
  EXPECT_EQ(ctx.wrong, 0u) << "of " << ctx.points << " points";
}

// Bug 6: --sub-mm 3 in a 4 mm cell made one division (round(4 / 3) = 1), a 4 mm sub-cube; the
// paper's sub-cube is 3 mm, so a 4 mm cell holds a 3 mm and a 1 mm part per axis.
TEST(Regression, SubCubeSideIsTheOneAskedFor) {
  ss::Config cfg;
  cfg.mode = ss::Mode::kBoundingBox;
  cfg.cell_mm = 4.0f;
  cfg.sub_mm = 3.0f;
  cfg.cross_min_mm[0] = cfg.cross_min_mm[1] = 0.0f;
  cfg.cross_max_mm[0] = cfg.cross_max_mm[1] = 400.0f;
  std::vector<ss::Point> kept;
  Owned o(cfg, ss::Budget{},
          [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo&) {
            auto* v = static_cast<std::vector<ss::Point>*>(c);
            v->insert(v->end(), p, p + n);
          },
          &kept);
  ASSERT_NE(o.s, nullptr);
  // A plane z = 0.5 over one 4 x 4 mm cell, 20 x 20 points, one scanline per x.
  std::vector<ss::Point> line(20);
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j) line[static_cast<std::size_t>(j)] = {0.1f + 0.2f * static_cast<float>(i), 0.1f + 0.2f * static_cast<float>(j), 0.5f, 0, 0};
    ASSERT_EQ(o.s->push({{}, line.data(), line.size()}), ss::Status::kOk);
  }
  ASSERT_EQ(o.s->flush(), ss::Status::kOk);
  // Sub-boxes x in [0,3) or [3,4), y likewise: four on the plane, one point each.
  ASSERT_EQ(kept.size(), 4u);
  int quadrants = 0;
  for (const auto& p : kept) quadrants |= 1 << ((p.x_mm >= 3.0f ? 1 : 0) + (p.y_mm >= 3.0f ? 2 : 0));
  EXPECT_EQ(quadrants, 0xF);
}

// Bug 7: two finite extreme coordinates made the window arithmetic overflow int64 (undefined
// behaviour; the sanitizer build aborts on it). Now: counted, balanced, and the window survives.
TEST(Regression, ExtremeFiniteCoordinatesDoNotOverflow) {
  ss::Config cfg;
  cfg.cell_mm = 0.5f;
  Owned o(cfg, ss::Budget{}, nullptr, nullptr);
  ASSERT_NE(o.s, nullptr);
  const std::vector<ss::Point> lo = {{-FLT_MAX, 0.0f, 0.0f, 0, 0}};
  const std::vector<ss::Point> hi = {{FLT_MAX, 0.0f, 0.0f, 0, 0}};
  const std::vector<ss::Point> mid = {{1.0f, 0.0f, 0.0f, 0, 0}, {1.1f, 0.1f, 0.0f, 0, 0}};
  ASSERT_EQ(o.s->push({{}, lo.data(), lo.size()}), ss::Status::kOk);
  ASSERT_EQ(o.s->push({{}, hi.data(), hi.size()}), ss::Status::kOk);
  ASSERT_EQ(o.s->push({{}, mid.data(), mid.size()}), ss::Status::kOk);
  ASSERT_EQ(o.s->flush(), ss::Status::kOk);
  EXPECT_TRUE(o.s->stats().balanced());
  EXPECT_EQ(o.s->stats().points_in, 4u);
  EXPECT_TRUE(o.s->self_check());
}

// Bug 8: kBadState was never returned. Calling back into the stage from its own emit callback is
// the one out-of-order call the core can see; it must be refused, not corrupt the window.
TEST(Regression, ReentrantPushIsRefusedWithBadState) {
  ss::Config cfg;
  cfg.cell_mm = 1.0f;
  struct Ctx {
    ss::Simplifier* s = nullptr;
    ss::Status inner_push = ss::Status::kOk, inner_flush = ss::Status::kOk;
    int calls = 0;
  } ctx;
  Owned o(cfg, ss::Budget{},
          [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo&) {
            auto* x = static_cast<Ctx*>(c);
            if (x->calls++ != 0) return;
            x->inner_push = x->s->push({{}, p, n});
            x->inner_flush = x->s->flush();
          },
          &ctx);
  ASSERT_NE(o.s, nullptr);
  ctx.s = o.s;
  const std::vector<ss::Point> pts = {{0.5f, 0.5f, 0.0f, 0, 0}, {5.5f, 0.5f, 0.0f, 0, 0}};
  ASSERT_EQ(o.s->push({{}, pts.data(), pts.size()}), ss::Status::kOk);
  ASSERT_EQ(o.s->flush(), ss::Status::kOk);
  EXPECT_GE(ctx.calls, 1);
  EXPECT_EQ(ctx.inner_push, ss::Status::kBadState);
  EXPECT_EQ(ctx.inner_flush, ss::Status::kBadState);
  EXPECT_EQ(o.s->stats().points_in, 2u);
  EXPECT_TRUE(o.s->stats().balanced());
}
