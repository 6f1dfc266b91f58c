// The cell window's placing loop: the AVX2 build (runs of four points, chunks linked inside the
// run) against the point-by-point loop of the SSE2 build, on scanlines and a pool small enough to
// reach the run's edges: chunks filled mid-run, cells filled (the reservoir), the pool empty
// mid-run, points out of the volume and not finite.
#include "seamstream/window/cell_window.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/lanes.hpp"

namespace ss = seamstream;
namespace win = seamstream::window;

namespace {

// What a placing pass leaves: every place() result, the counters, and the points of every cell
// released (in release order) and of the cells still live at the end.
struct Trace {
  std::vector<std::uint64_t> results;  // done, pool_full and protect of each call, packed
  win::PlaceCounters k;
  std::vector<ss::Point> out;
  std::vector<std::uint64_t> cells;    // key, count and seen of each cell, as it is released
  std::uint64_t pool_full = 0, squeezed = 0, chunk_fills = 0;
};

// Scanlines across the plate (travel along x, a line every 0.2 cells), their points 0.07 cells
// apart along y and swaying in z over two cells, with a point not finite or out of the volume now
// and then.
std::vector<std::vector<ss::Point>> scanlines() {
  std::vector<std::vector<ss::Point>> lines;
  for (int l = 0; l < 90; ++l) {
    std::vector<ss::Point> line;
    const float x = 3.3f + 0.2f * static_cast<float>(l);
    for (int i = 0; i < 100; ++i) {
      const float y = -0.4f + 0.07f * static_cast<float>(i);
      ss::Point p{x + 0.01f * static_cast<float>(i % 3), y, 1.2f + 0.6f * std::sin(0.9f * y + 0.1f * static_cast<float>(l)),
                  static_cast<float>(i), static_cast<std::uint32_t>(l * 1000 + i)};
      if ((l * 100 + i) % 37 == 5) p.y_mm = std::numeric_limits<float>::quiet_NaN();
      if ((l * 100 + i) % 53 == 7) p.z_mm = 9.0f;  // beyond the cross volume
      line.push_back(p);
    }
    lines.push_back(line);
  }
  return lines;
}

Trace run(bool avx2) {
#if SEAMSTREAM_AVX2_KERNELS
  ss::g_avx2_disabled = !avx2;
#else
  (void)avx2;
#endif
  win::WindowBudget b{};
  b.live_cells = 14;
  b.points_per_cell = 40;        // three chunks, the last one half
  b.window_points = 16 * 11;     // eleven chunks: the pool runs out while lines are placed
  b.travel_slabs = 64;
  b.ages = false;
  ss::ArenaLayout count;
  win::CellWindow w;
  w.layout(count, b);
  std::vector<unsigned char> mem(count.bytes() + ss::kArenaAlignment);
  ss::ArenaLayout arena(ss::align_up(mem.data(), ss::kArenaAlignment));
  w.layout(arena, b);
  w.init(11);
  w.set_cell(1.0f, 0);
  const double lo[2] = {0.0, 0.0}, hi[2] = {6.0, 2.5};
  w.set_cross_volume(lo, hi);

  Trace t;
  std::vector<ss::Point> buf(b.points_per_cell);
  const auto release = [&](std::uint32_t id) {
    const win::Cell& c = w.cell(id);
    t.cells.push_back(c.key);
    t.cells.push_back(c.count);
    t.cells.push_back(c.seen);
    const std::uint32_t n = w.release(id, buf.data());
    t.out.insert(t.out.end(), buf.begin(), buf.begin() + n);
  };
  // The live cell of the lowest slab, other than `keep` (kNone: none).
  const auto oldest = [&](std::uint32_t keep) {
    for (std::int64_t s = w.base(); s < w.base() + static_cast<std::int64_t>(w.slabs()); ++s)
      for (std::uint32_t id = w.first(s); id != win::kNone; id = w.next(id))
        if (id != keep) return id;
    return win::kNone;
  };
  std::uint64_t points_in = 0;
  for (const auto& line : scanlines()) {
    float tmin = std::numeric_limits<float>::max();
    for (const ss::Point& p : line) tmin = p.x_mm < tmin ? p.x_mm : tmin;
    (void)w.advance_front(w.travel_index(tmin), 2);
    // Slabs two behind the front are finished.
    while (w.base() < w.front() - 2) {
      for (std::uint32_t id = w.first(w.base()); id != win::kNone; id = w.first(w.base())) release(id);
      w.set_base(w.base() + 1);
      w.set_closed(w.base());
    }
    for (std::size_t i = 0; i < line.size();) {
      const win::PlaceResult r = w.place(line.data() + i, line.size() - i, points_in, t.k);
      t.results.push_back(r.done << 33 | std::uint64_t{r.pool_full} << 32 | r.protect);
      i += r.done;
      if (!r.pool_full) break;
      ++t.pool_full;
      const std::uint32_t id = oldest(r.protect);
      if (id != win::kNone) {
        release(id);
        continue;
      }
      if (r.protect != win::kNone) {
        w.squeeze(line[i], t.k);
        ++t.squeezed;
      }
      ++i;
    }
    points_in += line.size();
    EXPECT_TRUE(w.self_check());
  }
  for (std::uint32_t id = oldest(win::kNone); id != win::kNone; id = oldest(win::kNone)) release(id);
  for (std::uint64_t c = 1; c < t.cells.size(); c += 3) t.chunk_fills += t.cells[c] / win::kChunkPoints;
#if SEAMSTREAM_AVX2_KERNELS
  ss::g_avx2_disabled = false;
#endif
  return t;
}

}  // namespace

TEST(Window, TheAvx2PlacingLoopPlacesAsThePointByPointLoop) {
#if SEAMSTREAM_AVX2_KERNELS
  if (!ss::cpu_has_avx2()) GTEST_SKIP() << "this CPU has no AVX2";
  const Trace a = run(true), b = run(false);
  // The scan reaches the edges it is meant to.
  EXPECT_GT(b.pool_full, 20u);
  EXPECT_GT(b.k.subsampled, 100u);
  EXPECT_GT(b.k.nonfinite, 100u);
  EXPECT_GT(b.k.outside, 100u);
  EXPECT_GT(b.chunk_fills, 200u);
  EXPECT_EQ(a.results, b.results);
  EXPECT_EQ(a.cells, b.cells);
  EXPECT_EQ(a.pool_full, b.pool_full);
  EXPECT_EQ(a.squeezed, b.squeezed);
  EXPECT_EQ(a.k.nonfinite, b.k.nonfinite);
  EXPECT_EQ(a.k.outside, b.k.outside);
  EXPECT_EQ(a.k.late, b.k.late);
  EXPECT_EQ(a.k.subsampled, b.k.subsampled);
  ASSERT_EQ(a.out.size(), b.out.size());
  EXPECT_EQ(std::memcmp(a.out.data(), b.out.data(), sizeof(ss::Point) * a.out.size()), 0);
#else
  GTEST_SKIP() << "no AVX2 build in this target (not x86-64, or SEAMSTREAM_NO_AVX2)";
#endif
}
