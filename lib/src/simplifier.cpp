// The streaming simplification stage: the one place that orchestrates the rooms of lib/.
//
//   scanline -> calibrate/ (first scanlines, once) -> window/ (cells) -> classify/ (curvature,
//   threshold, dilation) -> reduce/ (samplers, rate control) -> emit
//
// Finishing a cell happens in two steps: classification once the scan front has passed the cell's
// slab (plus the margin), and reduction once the slabs whose cells may mark it steep are classified
// too (the same slab; with full dilation the next one as well). The window reports a full pool; the
// Simplifier then finishes the oldest cell and places the rest of the scanline.
//
// Arena: Simplifier | Impl | window tables | calibration | scratch | out | sampler | sub-cubes,
// laid out by one function for both required_bytes() and create().
#include "seamstream/simplifier.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <new>

#include "seamstream/calibrate/calibration.hpp"
#include "seamstream/classify/cell_curvature.hpp"
#include "seamstream/classify/curvature.hpp"
#include "seamstream/classify/neighbourhood.hpp"
#include "seamstream/classify/threshold.hpp"
#include "seamstream/core/lanes.hpp"
#include "seamstream/feature/feature_scan.hpp"
#include "seamstream/reduce/random_sampler.hpp"
#include "seamstream/reduce/rate_control.hpp"
#include "seamstream/reduce/stratified_sampler.hpp"
#include "seamstream/reduce/subcube_reducer.hpp"
#include "seamstream/window/cell_window.hpp"
#include "seamstream/window/octree.hpp"

namespace seamstream {

const char* mode_name(Mode m) noexcept {
  switch (m) {
    case Mode::kOctreeCurvature: return "octree";
    case Mode::kBoundingBox: return "bbox";
    case Mode::kRandom: return "random";
    case Mode::kGravity: return "gravity";
    case Mode::kCurvatureSampling: return "curvature";
    case Mode::kFeature: return "feature";
  }
  return "unknown";
}

bool parse_mode(const char* s, Mode* out) noexcept {
  if (s == nullptr || out == nullptr) return false;
  for (Mode m : {Mode::kOctreeCurvature, Mode::kBoundingBox, Mode::kRandom, Mode::kGravity,
                 Mode::kCurvatureSampling, Mode::kFeature}) {
    if (std::strcmp(s, mode_name(m)) == 0) {
      *out = m;
      return true;
    }
  }
  return false;
}

namespace {

using window::kNone;
// Config::flat_stream's thinning built (CMake SEAMSTREAM_FLAT_STREAM; window/cell_window.cpp reads it too).
#ifndef SEAMSTREAM_FLAT_STREAM
#define SEAMSTREAM_FLAT_STREAM 1
#endif
constexpr bool kThinBuilt = SEAMSTREAM_FLAT_STREAM != 0;
constexpr std::int64_t kQuotaPerPoint = 3;  // finishing work per pushed point: classify + reduce + slack

bool is_pow2(std::uint32_t v) { return v != 0 && (v & (v - 1)) == 0; }

// A backwards pass runs mirrored: the travel coordinate negated in, and back out.
inline void negate_travel(Point& p, unsigned axis) noexcept {
  float& v = axis == 0 ? p.x_mm : (axis == 1 ? p.y_mm : p.z_mm);
  v = -v;
}

// The stages that own arena memory. required_bytes() lays out a scratch copy, create() the
// instance's own (Impl derives from it): one layout function for both.
// Thinning hints (Config::flat_stream): one a cross cell of the scan's section, direct-mapped,
// twice the live cells rounded up to a power of two (a section holds far fewer cells than the
// window's slabs together); none without the switch or in another mode.
std::uint32_t hint_slots(const Config& cfg, const Budget& b) {
  if (!kThinBuilt || !cfg.flat_stream || cfg.mode != Mode::kOctreeCurvature) return 0;
  std::uint32_t s = 64;
  while (s < 2u * b.live_cells && s < (1u << 28)) s <<= 1;
  return s;
}

struct Stages {
  window::CellWindow win;
  calibrate::Calibrator cal;
  reduce::RandomSampler rnd;
  reduce::StratifiedSampler strat;
  reduce::SubCubeReducer sub;
  feature::FeatureScan feat;  // Mode::kFeature only
  Point* scratch = nullptr;
  Point* out = nullptr;
  Point* mirrored = nullptr;  // a scanline of a backwards pass, its travel coordinate negated
  FitPatch* patch = nullptr;  // the curvature fit's points (off the stack)

  void lay(ArenaLayout& a, const Config& cfg, const Budget& b) {
    win.layout(a, window::WindowBudget{b.live_cells, b.points_per_cell, b.window_points, b.travel_slabs,
                                       cfg.max_cell_age_points != 0, hint_slots(cfg, b)});
    cal.layout(a, b.calib_points);
    scratch = a.take<Point>(b.points_per_cell);
    out = a.take<Point>(b.points_per_cell);
    mirrored = a.take<Point>(b.max_scanline);
    patch = a.take<FitPatch>(1);
    rnd.layout(a, b.points_per_cell);
    strat.layout(a, b.points_per_cell);
    sub.layout(a, b.points_per_cell);
    if (cfg.mode == Mode::kFeature)
      feat.layout(a, b.max_scanline, b.feature_rings, b.feature_line_stride,
                  cfg.feature_grid ? feature::Source::kGrid : feature::Source::kScanlines);
  }
};

}  // namespace

struct Simplifier::Impl : Stages {
  Config cfg;
  Budget bud;
  Stats st;
  Derived dv;
  EmitFn emit = nullptr;
  void* emit_ctx = nullptr;
  std::size_t bytes_in_use = 0;

  classify::CurvatureThreshold thr;
  reduce::RateController rate;

  std::int64_t margin_cells = 1;
  std::uint32_t cls_cursor = kNone;   // last classified cell of slab closed()
  std::uint64_t held = 0;             // calibration points not yet placed in the window
  std::uint64_t classified_cells = 0, classified_points = 0;  // how dense the scan's cells are
  bool busy = false;                  // inside push() or flush(): re-entry is refused
  // The pass's direction along the travel axis: 0 undecided (placed as +1), +1 or -1 (a backwards
  // pass runs mirrored: its travel coordinate negated on the way in and back on the way out), from
  // the lines of the pass's first sensor (ref_sensor): where its last line was, the furthest it got.
  float dir = 0.0f;
  // The area a point stands for at the scan's nominal density (calibration's line spacing x travel
  // step): under a target the octree method's flat cells keep points by area too
  // (StratifiedSampler::set_point_area; docs/algorithm.md, "never empty").
  float point_area = 0.0f;
  std::uint32_t ref_sensor = 0;
  bool has_ref = false;
  double ref_last = 0.0, ref_furthest = 0.0;

  bool features() const { return cfg.mode == Mode::kFeature; }

  void sync() {
    st.live_points = win.live_points() + held + (features() ? feat.held() : 0u);
    st.peak_live_points = std::max(st.peak_live_points, st.live_points);
    st.peak_live_cells = win.peak_live();
    st.floor_cells = strat.floor_cells();
    if (features()) {
      const feature::Counts& fc = feat.counts();
      st.features_edge = fc.edge;
      st.features_ridge = fc.ridge;
      st.features_potential = fc.potential;
      dv.feature_edge_threshold = feat.edge_threshold();
      dv.feature_ridge_threshold = feat.ridge_threshold();
    }
  }

  // The feature scan's reach and stride, from what calibration measured (or the given cell).
  void set_feature_scale() {
    if (!features()) return;
    float reach = cfg.feature_reach_mm;
    if (!(reach > 0.0f)) {
      // The octree rule's noise floor for the scan neighbourhood's fit: its |k| on a noisy plane
      // reads about feature::kNoiseCurvature sigma / reach^2, a third of the feature curvature at
      // this reach (FeatureScan.AtTheDerivedReachNoiseReadsAThirdOfTheFeatureCurvature).
      const float noise_reach = cfg.feature_curvature > 0.0f && dv.noise_mm > 0.0f
                                    ? std::sqrt(3.0f * feature::kNoiseCurvature * dv.noise_mm / cfg.feature_curvature)
                                    : 0.0f;
      reach = cfg.feature_grid ? 0.25f * dv.cell_mm : std::max(2.0f * dv.line_spacing_mm, noise_reach);
      if (!(reach > 0.0f)) reach = 0.25f * dv.cell_mm;
      reach = std::min(reach, 4.0f * dv.cell_mm);
    }
    feat.set_scale(reach, cfg.feature_grid ? 0.0f : dv.line_spacing_mm, dv.travel_step_mm);
    dv.feature_source = static_cast<std::uint8_t>(feat.source());
    dv.feature_reach_mm = feat.reach_mm();
    dv.feature_stride = feat.stride();
  }

  // A line into the stage: through the feature scan first in Mode::kFeature (which hands back an
  // older line, its feature points first), straight into the window otherwise.
  void ingest(std::uint32_t sensor, const Point* pts, std::size_t n) {
    if (!features()) {
      place_line(pts, n);
      return;
    }
    place_released(feat.push(sensor, pts, n, &st.rejected_nonfinite));
  }

  void place_released(const feature::Released& r) {
    if (r.n == 0) {
      sync();
      return;
    }
    // The front from the whole line: its feature points' trailing edge alone would run ahead of the
    // rest and close slabs the rest still falls in.
    advance_to(r.pts, r.n);
    win.set_feature_cells(true);
    place_points(r.pts, r.features);
    win.set_feature_cells(false);
    place_points(r.pts + r.features, r.n - r.features);
  }

  // -- Geometry -----------------------------------------------------------------------------------
  void set_cell(float cell) {
    win.set_cell(cell, cfg.travel_axis);
    const float margin = cfg.margin_mm > 0.0f ? cfg.margin_mm : cell;
    const double mc = std::ceil(static_cast<double>(margin) / static_cast<double>(cell));
    const std::uint32_t quarter = bud.travel_slabs / 4;  // a margin beyond a quarter of the window is nonsense
    margin_cells = static_cast<std::int64_t>(std::clamp(mc, 1.0, static_cast<double>(quarter)));
    dv.cell_mm = cell;
    dv.calibrated = true;
  }

  void set_volume(const Point* pts, std::size_t n) {
    const unsigned ab = win.cross_axis(0), ac = win.cross_axis(1);
    double sb = 0, sc = 0;
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!is_finite(pts[i])) continue;
      sb += static_cast<double>(coord(pts[i], ab));
      sc += static_cast<double>(coord(pts[i], ac));
      ++k;
    }
    if (k == 0) return;
    const double half = std::ldexp(static_cast<double>(win.cell_mm()), octree::kLevels - 1);
    double lo[2], hi[2];
    for (int a = 0; a < 2; ++a) {
      if (cfg.cross_min_mm[a] <= cfg.cross_max_mm[a]) {
        lo[a] = static_cast<double>(cfg.cross_min_mm[a]);
        hi[a] = static_cast<double>(cfg.cross_max_mm[a]);
      } else {
        const double c = (a == 0 ? sb : sc) / static_cast<double>(k);
        lo[a] = c - half;
        hi[a] = c + half;
      }
    }
    win.set_cross_volume(lo, hi);
  }

  // -- Placing ------------------------------------------------------------------------------------
  void place_line(const Point* pts, std::size_t n) {
    advance_to(pts, n);
    place_points(pts, n);
  }

  // The least coordinate A of pts[0, n) that is not NaN (float max when none). Four independent
  // minima (a single one waits on each select's latency, point after point); the least value does
  // not depend on the order.
  template <float Point::*A>
  [[gnu::always_inline]] static float least_steps(const Point* pts, std::size_t n) {
    if constexpr (!kVectorUnit) {  // an in-order core gains nothing from the extra minima
      float t = std::numeric_limits<float>::max();
      for (std::size_t i = 0; i < n; ++i) t = pts[i].*A < t ? pts[i].*A : t;
      return t;
    }
    float m[4];
    for (float& v : m) v = std::numeric_limits<float>::max();
    std::size_t i = 0;
    // Eight points a step, two prefetches (their 160 bytes ahead) behind one test: the test and the
    // loop's step cost half of what they did four points a step.
    for (; i + 8 <= n; i += 8) {
      if (i + 72 < n) {  // the first pass over a new line: ask ahead
        __builtin_prefetch(pts + i + 64);
        __builtin_prefetch(pts + i + 68);
      }
      for (std::size_t j = 0; j < 8; ++j) m[j & 3] = pts[i + j].*A < m[j & 3] ? pts[i + j].*A : m[j & 3];
    }
    for (; i < n; ++i) m[i & 3] = pts[i].*A < m[i & 3] ? pts[i].*A : m[i & 3];
    const float a = m[1] < m[0] ? m[1] : m[0], b = m[3] < m[2] ? m[3] : m[2];
    return b < a ? b : a;
  }
#if SEAMSTREAM_AVX2_KERNELS
  // Built for AVX2 (core/lanes.hpp): eight points (160 bytes) a step as five 32-byte loads, each
  // into a running lane-wise minimum of its own (a < m ? a : m lane by lane, as least_steps: NaN
  // is passed over); the lanes that hold coordinate A (float 5 j + A's offset of the step) are
  // the minima's candidates, the other lanes are never read. The rest of the line as least_steps.
  template <float Point::*A>
  [[gnu::target("avx2")]] static float least_avx2(const Point* pts, std::size_t n) {
    typedef float F8 __attribute__((vector_size(32)));  // NOLINT(modernize-use-using): attribute syntax
    static_assert(sizeof(Point) == 20, "eight points are five 32-byte blocks");
    constexpr float kMax = std::numeric_limits<float>::max();
    F8 acc[5];
    for (F8& a : acc) a = F8{kMax, kMax, kMax, kMax, kMax, kMax, kMax, kMax};
    const std::size_t steps = n / 8;
    const auto* base = reinterpret_cast<const unsigned char*>(pts);
    const auto step = [&acc](const unsigned char* b) {
      for (int v = 0; v < 5; ++v) {
        F8 x{};  // filled by the memcpy (cppcheck cannot see it)
        std::memcpy(&x, b + std::size_t{32} * static_cast<std::size_t>(v), sizeof x);
        acc[v] = x < acc[v] ? x : acc[v];
      }
    };
    // Two steps a turn (the loop's test and count once for sixteen points); each minimum takes
    // the same values in the same order as one step a turn.
    std::size_t s = 0;
    for (; s + 2 <= steps; s += 2) {
      const unsigned char* b = base + s * 8 * sizeof(Point);
      if ((s + 10) * 8 < n) {  // the first pass over a new line: ask ahead
        __builtin_prefetch(b + 64 * sizeof(Point));
        __builtin_prefetch(b + 68 * sizeof(Point));
        __builtin_prefetch(b + 72 * sizeof(Point));
        __builtin_prefetch(b + 76 * sizeof(Point));
      }
      step(b);
      step(b + 8 * sizeof(Point));
    }
    if (s < steps) step(base + s * 8 * sizeof(Point));
    Point probe{};
    const std::size_t off = static_cast<std::size_t>(reinterpret_cast<const unsigned char*>(&(probe.*A)) -
                                                     reinterpret_cast<const unsigned char*>(&probe)) / sizeof(float);
    float m = kMax;
    for (std::size_t j = 0; j < 8; ++j) {
      const std::size_t f = 5 * j + off;
      const float a = acc[f / 8][f % 8];
      m = a < m ? a : m;
    }
    const float rest = least_steps<A>(pts + steps * 8, n - steps * 8);
    return rest < m ? rest : m;
  }
#endif
  template <float Point::*A>
  static float least(const Point* pts, std::size_t n) {
#if SEAMSTREAM_AVX2_KERNELS
    if (has_avx2()) return least_avx2<A>(pts, n);
#endif
    return least_steps<A>(pts, n);
  }

  // Moves the scan front to the trailing edge of a line (and sets the cross volume on the first).
  void advance_to(const Point* pts, std::size_t n) {
    if (!win.has_volume()) set_volume(pts, n);
    // Trailing edge of this scanline along the travel axis. NaN compares false and is skipped.
    float tmin;
    switch (win.travel_axis()) {
      case 0: tmin = least<&Point::x_mm>(pts, n); break;
      case 1: tmin = least<&Point::y_mm>(pts, n); break;
      default: tmin = least<&Point::z_mm>(pts, n); break;
    }
    if (tmin == -std::numeric_limits<float>::infinity()) {  // rare: skip -inf coordinates
      tmin = std::numeric_limits<float>::max();
      for (std::size_t i = 0; i < n; ++i) {
        const float t = coord(pts[i], win.travel_axis());
        if (t < tmin && t > -std::numeric_limits<float>::max()) tmin = t;
      }
    }
    if (tmin != std::numeric_limits<float>::max() && win.advance_front(win.travel_index(tmin), margin_cells)) {
      // The scan front left the window behind (a gap in the scan, or finishing fell behind):
      // finish everything now and move the window.
      finish_all();
      win.rebase(win.front() - margin_cells);
      ++st.front_jumps;
    }
  }

  void place_points(const Point* pts, std::size_t n) {
    window::PlaceCounters k;
    for (std::size_t i = 0; i < n;) {
      const window::PlaceResult r = win.place(pts + i, n - i, st.points_in, k);
      i += r.done;
      if (!r.pool_full) break;
      if (force_finish_oldest(r.protect)) continue;
      if (r.protect == kNone) ++st.rejected_budget;  // no cell could be had
      else win.squeeze(pts[i], k);                     // no chunk: the full cell's reservoir
      ++i;
    }
    st.rejected_nonfinite += k.nonfinite;
    st.rejected_outside += k.outside;
    st.rejected_late += k.late;
    st.represented += k.subsampled + k.thinned;
    st.cell_overflow_points += k.subsampled;
    st.thinned_points += k.thinned;
    sync();
  }

  // -- Finishing ----------------------------------------------------------------------------------
  bool needs_curvature() const {
    return cfg.mode == Mode::kOctreeCurvature || cfg.mode == Mode::kCurvatureSampling;
  }

  void classify_cell(std::uint32_t id) {
    window::Cell& c = win.cell(id);
    c.marks.classified = 1;
    c.marks.own_steep = (c.key & octree::kFeatureBit) != 0 ? 1 : 0;  // Mode::kFeature's feature cells
    if (!needs_curvature()) return;
    classify::CellCurvature r;
    ++classified_cells;
    classified_points += c.thin_q != 0 ? c.seen : c.count;  // a thinned cell's density is what it received
    // A sparse scan (cells of a dozen points or fewer on average, as at the paper's density): a cell
    // too sparse for a fit of its own is fitted over its neighbourhood (paper 000's k neighbours).
    // On a dense scan the few sparse cells are edges and slivers, and stay unfitted (flat).
    const bool sparse_scan = classified_points < std::uint64_t{2} * classify::kOwnFitPoints * classified_cells;
    window::Hint* hint = nullptr;  // Config::flat_stream: the column's hint (screen, weights)
    bool stands_for_passed = false;
    float off_plane = -1.0f;  // the screen's measure of the cell, when it was screened
    if (c.count < classify::kOwnFitPoints && sparse_scan) {
      // The reduction scratch holds the neighbourhood (no reduction runs during a classification).
      const std::uint32_t n = classify::gather_neighbourhood(
          win, id, scratch, std::min<std::uint32_t>(bud.points_per_cell, static_cast<std::uint32_t>(kFitPoints)));
      r = classify::points_curvature(scratch, n, *patch);
      st.cells_neighbourhood += r.valid ? 1u : 0u;
    } else {
      if (kThinBuilt && cfg.flat_stream_screen && win.thinning() && screen(c, id, &hint, &stands_for_passed, &off_plane)) return;
      r = classify::cell_curvature(win.points(id), *patch);
    }
    float h = 0.0f;
    if (r.valid) {
      h = r.mean_curvature;
      // The column's cell fitted in full, when the screen would have passed it too, stands for
      // the cells of its column the screen passed since the last such one (their own curvature
      // was not measured): the threshold's histogram stays one of all cells. Any other fit stands
      // for itself (a screen's failure, or a full fit the screen would fail, is not a draw from
      // the cells it passed: weighting it would raise the threshold).
      if (kThinBuilt && stands_for_passed) {
        thr.add(h, 1u + hint->passed);
        hint->passed = 0;
      } else {
        thr.add(h);
      }
      dv.threshold = thr.threshold();
      dv.curvature_mean = thr.mean();
      dv.curvature_median = thr.median();
    } else {
      ++st.cells_sparse;
    }
    const float t = thr.threshold();
    c.marks.curvature = h;
    c.marks.threshold = t;
    // Over the threshold, or over its follow fraction beside a steep cell of the slab behind
    // (classify::kFollowThreshold). Either marks the cells it touches in the slab ahead.
    const bool over = h > t;
    const bool follows = c.marks.follows == window::kFollows && h > classify::kFollowThreshold * t;
    c.marks.own_steep = (cfg.mode == Mode::kOctreeCurvature && h > 0.0f && t > 0.0f && (over || follows)) ? 1 : 0;
    if (kThinBuilt && hint != nullptr && r.valid && !c.marks.own_steep) hint->ref = off_plane >= 0.0f ? off_plane : patch_off_plane(*patch);  // the screen's reference
    if (!c.marks.own_steep) return;
    // Under a target a cell lone so far (it continues no steep cell of the slab behind, and no
    // neighbour classified before it in its slab was steep) and far over the threshold (kLineStart)
    // starts no line: it marks no followers, and its neighbours' dilation is not a line's
    // (2026-12-25, issue #38 section 1; lone()). One near the threshold starts one.
    const bool line = !lone(c.marks);
    if (line) mark_followers(c);
    if (cfg.dilate != Dilate::kNone) flag_neighbours(c, line);
  }

  // Config::flat_stream's re-check without a fit. A cell predicted flat that is not its column's
  // turn for the full fit (Cell::thin_fit), not beside a steep cell of the slab behind (follows)
  // and whose column has a reference (the off-plane variance of the last cell of the column
  // fitted flat) is screened: its stored points' mean squared distance from their own plane
  // against kScreenFactor x the reference. A plate's is its noise (and its bending over a cell),
  // alike from cell to cell; a crease, a step or a groove entering the cell is far over it, and
  // the cell is then fitted and classified as any cell.
  static constexpr float kScreenFactor = 2.0f;
  // With Config::flat_stream_screen: *hint the column's hint (or nullptr); true when the screen
  // passed the cell (classified flat, no fit). The column's cell fitted in full (thin_fit) is
  // screened too, to know whether it stands for the cells the screen passed (*stands). Out of
  // line: classify_cell's code without the screen stays as it was.
  [[gnu::noinline]] bool screen(window::Cell& c, std::uint32_t id, window::Hint** hint, bool* stands, float* v) {
    *hint = win.hint_at(c.cj, c.ck);
    if (!screenable(c, *hint)) return false;
    *v = classify::cell_off_plane(win.points(id));
    const bool pass = *v >= 0.0f && *v <= kScreenFactor * (*hint)->ref;
    if (pass && c.thin_fit == 0) {
      screened(c.marks, **hint);
      return true;
    }
    *stands = pass;  // the column's cell fitted in full that the screen would pass
    return false;
  }
  static bool screenable(const window::Cell& c, const window::Hint* hint) {
    return c.thin_q != 0 && c.marks.follows != window::kFollows && hint != nullptr && hint->ref > 0.0f;
  }
  void screened(window::CellMarks& m, window::Hint& hint) {
    m.curvature = 0.0f;  // not measured
    m.threshold = thr.threshold();
    m.own_steep = 0;
    if (hint.passed < 255u) ++hint.passed;
    ++st.cells_screened;
  }

  // Calls f on each live cell (ti + di, cj + dj, ck + dk), di in [di0, di1], dj and dk in [-1, 1],
  // but the cell itself.
  template <class F>
  void each_neighbour(const window::Cell& c, int di0, int di1, F f) {
    for (int di = di0; di <= di1; ++di)
      for (int dj = -1; dj <= 1; ++dj)
        for (int dk = -1; dk <= 1; ++dk) {
          if (di == 0 && dj == 0 && dk == 0) continue;
          const std::int64_t nj = c.cj + dj, nk = c.ck + dk;
          if (nj < 0 || nk < 0 || nj >= win.cross_cells(0) || nk >= win.cross_cells(1)) continue;
          const std::uint32_t n = win.find(c.ti + di, nj, nk);
          if (n != kNone) f(win.cell(n).marks);
        }
  }

  // Marks the live neighbours of a steep cell: the 8 around it in its own cross-section slab, or
  // all 26 (paper 000, Section 3: (i +- 1, j +- 1, k +- 1)).
  void flag_neighbours(const window::Cell& c, bool line) {
    const int span = cfg.dilate == Dilate::kFull ? 1 : 0;
    const std::uint8_t f = line ? window::kFlagged | window::kByLine : window::kFlagged;
    each_neighbour(c, -span, span, [f](window::CellMarks& m) { m.flagged |= f; });
  }

  // Marks the live cells of the next slab that touch a steep cell (the 9 of (ti + 1, j +- 1,
  // k +- 1)): the seam goes on there.
  void mark_followers(const window::Cell& c) {
    each_neighbour(c, 1, 1, [](window::CellMarks& m) {
      if (m.follows == 0) m.follows = window::kFollows;
    });
  }

  // Under a target, a cell steep by its own curvature that neither continues a steep cell of the
  // slab behind (follows) nor touches one in its own slab (flagged) is a lone cell, sampled as the
  // plate is at kLoneRate x its rate (2026-12-25, issue #38 section 1): a seam is a line of steep
  // cells along the travel and across the section (a fillet's root, toes and face side by side),
  // range noise over the threshold a scatter of single ones. A lone cell starts no line
  // (classify_cell): the cell ahead of it must pass the threshold itself, so a line one cell wide
  // (a plate's or a web's free edge) stays lone along its length, and the cells it flags keep the
  // flat rate (kByLine unset). Only a cell at kLineStart x the threshold or over is lone: at 0.05 mm
  // range noise a seam's cells are just over the threshold (1.0-2.1x on gen_tprofile's one-sensor
  // tilt-7 scan) and one in their slab in most slabs, and taken as lone its weld went to the plate
  // (1.66x -> 1.11x VoxelGrid's); the flange end's and web top's cells are far over it (median 7x). Not without
  // dilation (flagged is then never set).
  bool lone_rule() const { return rate.active() && cfg.dilate != Dilate::kNone; }
  bool lone(const window::CellMarks& m) const {
    return lone_rule() && m.own_steep != 0 && m.flagged == 0 && m.follows == 0 && m.curvature >= kLineStart * m.threshold;
  }
  // A cell steep by dilation: flagged, and under the lone rule by a line's cell.
  bool dilated(const window::CellMarks& m) const {
    return lone_rule() ? (m.flagged & window::kByLine) != 0 : m.flagged != 0;
  }
  // A lone cell's points, sampled as the plate's, at this times the flat rate: at the flat rate a
  // plate's edge seen one cell wide kept holes over 2x VoxelGrid's (bench_holes.sh, 2026-12-25).
  // The extra is the next flat cells' (RateController::flat_finished counts it over the flat rate).
  static constexpr float kLoneRate = 2.0f;
  // A steep cell under this times the threshold starts a line though it touches no steep cell
  // (lone()): bench_holes.sh, 2026-12-25 (docs/performance.md).
  static constexpr float kLineStart = 2.0f;

  // A steep cell keeps the steep rate when its own curvature is over the threshold (or the follow
  // threshold); steep by dilation only, RateController::dilated_mix of the way from the flat rate.
  static bool at_steep_rate(const window::CellMarks& m) { return m.own_steep != 0; }
  // Under a target the floor kDilatedMix is off: a cell steep by its neighbour's mark alone keeps
  // the share its own curvature earns, down to the flat rate (2026-12-25, bench_holes.sh).
  static float dilated_mix(const window::CellMarks& m, bool target) {
    return reduce::RateController::dilated_mix(m.curvature, m.threshold, target);
  }
  // A cell's curvature over the threshold in force (1 when there is none).
  static float over(const window::CellMarks& m) { return m.threshold > 0.0f ? m.curvature / m.threshold : 1.0f; }

  void reduce_cell(std::uint32_t id) {
    if (cls_cursor == id) cls_cursor = kNone;
    const window::Cell c = win.cell(id);  // a copy: release() recycles the cell
    double corner[3];
    win.corner(c, corner);
    const std::uint32_t n = win.release(id, scratch);
    CellInfo info{window::CellWindow::code(c) & ~octree::kFeatureBit, c.ti, c.marks.curvature, c.marks.threshold, PointClass::kFlat, c.seen, c.born};
    const std::uint32_t kept = reduce(c, corner, n, &info);
    const bool steep = info.cls == PointClass::kSteep;
    if (steep) {
      st.kept_steep += kept;
      ++st.cells_steep;
    } else {
      st.kept_flat += kept;
      ++st.cells_flat;
    }
    st.represented += n - kept;
    if (c.thin_q != 0) {
      ++st.cells_thinned;
      st.thinned_steep += steep ? 1u : 0u;
    }
    if (kThinBuilt && win.thinning()) set_hint(c, steep, kept);
    // The rate control's own-steep share: the cells reduced at the steep rate.
    const bool full = steep && at_steep_rate(c.marks);
    rate.finished(c.seen, kept, full, steep && !full, dilated_mix(c.marks, rate.active()), over(c.marks));
    sync();
    if (dir < 0.0f) {  // a backwards pass: the points and the cell back where they were
      for (std::uint32_t i = 0; i < kept; ++i) negate_travel(out[i], cfg.travel_axis);
      info.travel_index = -info.travel_index - 1;
    }
    if (kept != 0 && emit != nullptr) emit(emit_ctx, out, kept, info);
  }

  // Config::flat_stream: what the cells born next at this cell's cross indices store. A steep one
  // (own curvature, dilation or follow) asks them to store all; a flat one a share of slack x what
  // it kept a point (its kept share as the rate control and the area rule made it), at least
  // kScreenStore points for a cell re-checked by the plane screen and kFitPoints + a quarter for
  // the column's cell fitted in full, and all when that is most of them anyway. The screen needs
  // no more than 16 points, but the strata of a cell that stored 16 leave holes (2026-12-25,
  // bench_holes.sh: worst maximum 2.66x VoxelGrid's against 2.42x): the screened cells store the
  // fit's share too.
  static constexpr float kScreenStore = 1.25f * static_cast<float>(kFitPoints);
  void set_hint(const window::Cell& c, bool steep, std::uint32_t kept) {
    std::uint32_t q = 0, q_fit = 0;
    if (!steep && c.seen != 0 && (c.key & octree::kFeatureBit) == 0) {
      const float seen = static_cast<float>(c.seen);
      const float sampled = cfg.flat_stream_slack * static_cast<float>(kept) / seen;
      const auto share = [](float f) {
        return f < 0.75f ? static_cast<std::uint32_t>(f * static_cast<float>(window::kThinOne)) : 0u;
      };
      q = share(std::max(sampled, kScreenStore / seen));
      q_fit = share(std::max(sampled, 1.25f * static_cast<float>(kFitPoints) / seen));
    }
    win.set_hint(c.ti, c.cj, c.ck, q, q_fit);
  }

  // Out of order (budget, age): classify if not yet done, then reduce.
  void finish_now(std::uint32_t id) {
    if (!win.cell(id).marks.classified) classify_cell(id);
    reduce_cell(id);
  }

  static constexpr float kStratifiedUnder = 4.0f;
  // Kept points of scratch[0, n) go to out[]; returns their number.
  std::uint32_t reduce(const window::Cell& c, const double corner[3], std::uint32_t n, CellInfo* info) {
    if (n == 0) return 0;
    const bool target = rate.active();
    const float base = target ? rate.corrected() : cfg.flat_keep;
    const float d0 = win.cell_mm();
    // A thinned cell (Config::flat_stream) stored n of the c.seen points it received: its rates,
    // shares of what it received, are asked of what it stored (all of them at most).
    const float thin_scale = kThinBuilt && c.thin_q != 0 && n != 0 ? static_cast<float>(c.seen) / static_cast<float>(n) : 1.0f;
    auto of_stored = [thin_scale](float r) { return thin_scale == 1.0f ? r : std::min(1.0f, r * thin_scale); };
    auto grid = [&](float r) {
      return (!target && cfg.sub_mm > 0.0f) ? reduce::SubCubeReducer::grid_of_side(corner, d0, cfg.sub_mm)
                                            : sub.choose(scratch, n, corner, d0, r);
    };
    switch (cfg.mode) {
      case Mode::kRandom:
        return rnd.sample(scratch, n, base, out);
      case Mode::kBoundingBox:
      case Mode::kGravity: {
        const auto pick = cfg.mode == Mode::kBoundingBox ? reduce::SubPick::kBoxCentre : reduce::SubPick::kGravity;
        return sub.reduce(scratch, n, grid(base), pick, out);
      }
      case Mode::kCurvatureSampling: {
        const float h = c.marks.curvature;
        const float mean = thr.count() != 0 ? thr.running_mean() : h;
        info->cls = (h > c.marks.threshold && c.marks.threshold > 0.0f) ? PointClass::kSteep : PointClass::kFlat;
        return rnd.sample(scratch, n, mean > 0.0f ? base * h / mean : base, out);
      }
      case Mode::kFeature: {
        // Paper 002, Step 4: feature cells keep every point (unless a target leaves no room: then
        // what it leaves, stratified); the other points are sampled evenly over their cells.
        const bool feat_cell = c.marks.own_steep != 0;
        info->cls = feat_cell ? PointClass::kSteep : PointClass::kFlat;
        reduce::Rates r{cfg.flat_keep, 1.0f};
        if (target) r = rate.octree_rates(1.0f);
        dv.flat_rate = std::clamp(r.flat, 0.0f, 1.0f);
        dv.steep_rate = r.steep;
        if (!feat_cell) return strat.sample(scratch, n, r.flat, out);
        if (r.steep >= 1.0f) {
          std::memcpy(out, scratch, sizeof(Point) * n);
          return n;
        }
        return strat.sample(scratch, n, r.steep, out);
      }
      case Mode::kOctreeCurvature:
      default: {
        const bool steep = (c.marks.own_steep && !lone(c.marks)) || dilated(c.marks);
        info->cls = steep ? PointClass::kSteep : PointClass::kFlat;
        reduce::Rates r{cfg.flat_keep, cfg.steep_keep};
        if (target) r = rate.octree_rates(cfg.steep_keep);
        dv.flat_rate = std::clamp(r.flat, 0.0f, 1.0f);
        dv.steep_rate = r.steep;
        const float by_count = r.flat_count >= 0.0f ? r.flat_count : r.flat;
        if (!steep) {
          // A rate asked for alone is kept as asked. A thinned cell's rate is scaled to what it
          // stored, and the area a point stands for with it: by area and by length it is asked what
          // the cell would be asked with every point stored.
          strat.set_point_area(target ? point_area * thin_scale : 0.0f);
          const float k = c.marks.own_steep != 0 ? kLoneRate : 1.0f;  // a lone cell (steep otherwise)
          const std::uint32_t kept = strat.sample(scratch, n, of_stored(k * by_count), out, of_stored(k * r.flat));
          if (target) rate.flat_finished(c.seen, kept, r.flat);
          return kept;
        }
        // A cell steep only by dilation (a bead's flat face, or the plate beside an edge) keeps the
        // share of the way from the flat to the steep rate its own curvature earns: the budget goes
        // first to the cells whose own curvature is over the threshold, then to those near it.
        const float r1 = reduce::RateController::steep_rate(r, cfg.steep_keep, 1.0f);
        const float rs = at_steep_rate(c.marks) ? reduce::RateController::steep_rate(r, cfg.steep_keep, over(c.marks))
                                                : r.flat + dilated_mix(c.marks, target) * (r1 - r.flat);
        // Under a target, a cell steep by dilation only, or steep at a rate under kStratifiedUnder
        // times the flat rate (the budget shared by curvature leaves a cell near the threshold
        // little more than the plate's rate), is sampled as the plate is: stratified, by area and
        // length at the flat rate at least. The sub-cubes' gravity centres, chosen by occupancy,
        // kept one point of a 16-point strip of an end face seen edge-on (2026-12-25).
        if (target && (!at_steep_rate(c.marks) || rs < kStratifiedUnder * r.flat)) {
          strat.set_point_area(point_area * thin_scale);
          return strat.sample(scratch, n, of_stored(rs), out, of_stored(r.flat));
        }
        return sub.reduce(scratch, n, grid(of_stored(rs)), reduce::SubPick::kGravity, out);
      }
    }
  }

  // Finishes the oldest live cell other than `protect`; false when there is none.
  bool force_finish_oldest(std::uint32_t protect) {
    for (std::uint32_t s = 0; s < win.slabs(); ++s) {
      for (std::uint32_t id = win.first(win.base() + s); id != kNone; id = win.next(id)) {
        if (id == protect) continue;
        finish_now(id);
        ++st.forced_finishes;
        return true;
      }
    }
    return false;
  }

  // Cells whose first point is older than max_cell_age_points.
  void finish_aged() {
    const std::uint64_t age = cfg.max_cell_age_points;
    if (age == 0 || st.points_in < age) return;
    for (std::uint32_t id; (id = win.pop_aged(st.points_in - age + 1)) != kNone;) {
      finish_now(id);
      ++st.aged_finishes;
    }
  }

  // Classifies due slabs (behind front - margin) and reduces the slabs whose neighbours are
  // classified, until `quota` stored points have been processed.
  void finish_due(std::int64_t quota) {
    const std::int64_t due_end = win.front() - margin_cells;
    const std::int64_t lag = cfg.dilate == Dilate::kFull ? 1 : 0;  // the next slab can mark this one
    for (;;) {
      const std::int64_t t_red = win.base(), t_cls = win.closed();
      if (t_red < t_cls - lag) {
        const std::uint32_t h = win.first(t_red);
        if (h == kNone) {
          win.set_base(t_red + 1);
          continue;
        }
        if (quota <= 0) return;
        quota -= static_cast<std::int64_t>(win.cell(h).count) + 1;
        reduce_cell(h);
        continue;
      }
      if (t_cls < due_end) {
        std::uint32_t id = cls_cursor == kNone ? win.first(t_cls) : win.next(cls_cursor);
        while (id != kNone && win.cell(id).marks.classified) id = win.next(id);
        if (id == kNone) {
          win.set_closed(t_cls + 1);
          cls_cursor = kNone;
          continue;
        }
        if (quota <= 0) return;
        quota -= static_cast<std::int64_t>(win.cell(id).count) + 1;
        classify_cell(id);
        cls_cursor = id;
        continue;
      }
      return;
    }
  }

  // Everything live: classify slab by slab, then reduce.
  void finish_all() {
    for (std::uint32_t s = 0; s < win.slabs(); ++s)
      for (std::uint32_t id = win.first(win.base() + s); id != kNone; id = win.next(id))
        if (!win.cell(id).marks.classified) classify_cell(id);
    for (std::uint32_t s = 0; s < win.slabs(); ++s)
      for (std::uint32_t id; (id = win.first(win.base() + s)) != kNone;) reduce_cell(id);
    cls_cursor = kNone;
  }

  // -- Calibration --------------------------------------------------------------------------------
  void calibrate() {
    const calibrate::CalibResult r = cal.derive({cfg.points_per_cell, cfg.feature_curvature});
    dv.line_spacing_mm = r.line_spacing_mm;
    dv.travel_step_mm = r.travel_step_mm;
    dv.noise_mm = r.noise_mm;
    dv.noise_cell_mm = r.noise_cell_mm;
    strat.set_travel(cfg.travel_axis, std::min(r.travel_step_mm, r.cell_mm));
    point_area = r.line_spacing_mm * std::min(r.travel_step_mm, r.cell_mm);
    set_cell(r.cell_mm);
    set_feature_scale();
    // Replay what was held, line by line, through the normal path.
    for (std::uint32_t l = 0; l < cal.held_lines(); ++l) {
      const std::uint32_t n = cal.line_count(l);
      held -= n;
      ingest(cal.line_sensor(l), cal.line_points(l), n);
      finish_aged();
      finish_due(kQuotaPerPoint * static_cast<std::int64_t>(n) + 1);
    }
    cal.clear();
    held = 0;
    sync();
  }

  // Ends the pass: everything held or live finished (flush() without its reset of the direction).
  void end_pass() {
    if (!dv.calibrated && cal.held_lines() != 0) calibrate();
    if (features()) {
      for (feature::Released r; (r = feat.drain()).n != 0;) place_released(r);
    }
    if (dv.calibrated) finish_all();
    win.reset_front();
    win.clear_ages();
    sync();
  }

  // Where a line lies along the travel: the median of up to 15 of its finite points, evenly spread
  // (a few stray points far off do not move it); false when it has none.
  bool line_travel(const Point* pts, std::size_t n, double* m) const {
    constexpr std::size_t kProbe = 15;
    float v[kProbe];
    std::size_t k = 0;
    const std::size_t stride = n > kProbe ? n / kProbe : 1;
    for (std::size_t i = 0; i < n && k < kProbe; i += stride) {
      if (!is_finite(pts[i])) continue;
      float t = coord(pts[i], cfg.travel_axis);
      std::size_t j = k++;
      for (; j > 0 && v[j - 1] > t; --j) v[j] = v[j - 1];  // insertion: at most 15
      v[j] = t;
    }
    if (k == 0) return false;
    *m = static_cast<double>(v[k / 2]);
    return true;
  }

  // The direction of the scan from the pass's first sensor: its second line at another place
  // decides it (backwards: the lines held for calibration are mirrored in place, or the first
  // line's cells finished, a pass of one line); a line of it behind the furthest it got by more
  // than half a cell is a reversal: the pass ends, the next runs the other way (counted). Before
  // the cell is known (the calibration's first lines) a reversal is not looked for.
  void follow_direction(const Scanline& line, std::size_t n) {
    double m;
    if (!line_travel(line.points, n, &m)) return;
    if (!has_ref) {
      has_ref = true;
      ref_sensor = line.header.sensor_id;
      ref_last = ref_furthest = m;
      return;
    }
    if (line.header.sensor_id != ref_sensor) return;
    if (dir == 0.0f) {
      if (m == ref_last) return;
      dir = m > ref_last ? 1.0f : -1.0f;
      if (dir < 0.0f) {
        if (!dv.calibrated) {
          cal.mirror_travel();
        } else {
          dir = 0.0f;  // the first line's cells were placed as +1: finished as such
          end_pass();
          dir = -1.0f;
        }
      }
      ref_last = ref_furthest = m;
      return;
    }
    const double u = static_cast<double>(dir) * m;
    // Half a cell: a line of the same sensor does not jitter that much, and a return pass's first
    // lines within it still fall in the open slabs (the margin), so none of them is late.
    const double tol = dv.calibrated ? 0.5 * static_cast<double>(dv.cell_mm) : -1.0;
    if (tol > 0.0 && u < static_cast<double>(dir) * ref_furthest - tol) {
      end_pass();
      dir = -dir;
      ++st.reversals;
      ref_furthest = m;
    } else if (u > static_cast<double>(dir) * ref_furthest) {
      ref_furthest = m;
    }
    ref_last = m;
  }

  // A line of a backwards pass into the stage mirrored (a copy: the caller's points are const).
  void push_directed(const Scanline& line, std::size_t n) {
    follow_direction(line, n);
    if (!(dir < 0.0f)) return push_line(line, n);
    for (std::size_t i = 0; i < n; ++i) {
      mirrored[i] = line.points[i];
      negate_travel(mirrored[i], cfg.travel_axis);
    }
    Scanline copy = line;
    copy.points = mirrored;
    push_line(copy, n);
  }

  void push_line(const Scanline& line, std::size_t n) {
    if (!dv.calibrated) {
      const std::size_t used = cal.take(line, n, &st.rejected_nonfinite);
      held = cal.held_points();
      sync();
      if (!cal.ready(cfg.calib_scanlines)) return;
      calibrate();
      if (used < n) ingest(line.header.sensor_id, line.points + used, n - used);  // the rest of the line that did not fit
      return;
    }
    ingest(line.header.sensor_id, line.points, n);
    finish_aged();
    finish_due(kQuotaPerPoint * static_cast<std::int64_t>(n) + 1);
  }
};

// -----------------------------------------------------------------------------------------------

std::size_t Simplifier::required_bytes(const Config& cfg, const Budget& b) noexcept {
  if (b.live_cells == 0 || b.points_per_cell == 0 || b.window_points < b.points_per_cell ||
      !is_pow2(b.travel_slabs) || b.travel_slabs < 4 || b.travel_slabs > window::kMaxSlabs ||
      b.live_cells > (1u << 28) || b.window_points > (1u << 30) || b.max_scanline == 0)
    return 0;
  if (cfg.cell_mm <= 0.0f && b.calib_points == 0) return 0;
  if (cfg.flat_stream && !kThinBuilt) return 0;  // compiled out (SEAMSTREAM_FLAT_STREAM=OFF): refused, not ignored
  if (cfg.mode == Mode::kFeature && (b.feature_rings == 0 || b.feature_rings > 64 || b.max_scanline > (1u << 20) ||
                                    b.feature_line_stride == 0 || b.feature_line_stride > 16))
    return 0;
  Stages scratch_copy;
  ArenaLayout a;
  (void)a.take<Simplifier>(1);
  (void)a.take<Impl>(1);
  scratch_copy.lay(a, cfg, b);
  return a.bytes();
}

bool Simplifier::flat_stream_built() noexcept { return kThinBuilt; }

Simplifier* Simplifier::create(const Config& cfg, const Budget& b, void* arena, std::size_t bytes,
                               EmitFn emit, void* emit_ctx, Status* status) noexcept {
  Status dummy;
  if (status == nullptr) status = &dummy;
  const std::size_t need = required_bytes(cfg, b);
  const bool bad_cfg = !(cfg.cell_mm >= 0.0f && cfg.cell_mm <= 1e9f) || !(cfg.sub_mm >= 0.0f && cfg.sub_mm <= 1e9f) ||
                       !(cfg.flat_keep >= 0.0f) || cfg.flat_keep > 1.0f || !(cfg.target_keep >= 0.0f) ||
                       cfg.target_keep > 1.0f || !(cfg.steep_keep > 0.0f) || cfg.steep_keep > 1.0f ||
                       cfg.travel_axis > 2 || !(cfg.points_per_cell >= 1.0f) || !(cfg.threshold >= 0.0f) ||
                       !(cfg.margin_mm >= 0.0f) || cfg.calib_scanlines == 0 ||
                       !(cfg.flat_share >= 0.0f && cfg.flat_share <= 1.0f) ||
                       (cfg.cell_mm > 0.0f && cfg.cell_mm < 1e-6f) ||
                       !(cfg.feature_reach_mm >= 0.0f && cfg.feature_reach_mm <= 1e9f) ||
                       !(cfg.feature_edge_sigma >= 0.0f && cfg.feature_edge_sigma <= 100.0f) ||
                       !(cfg.feature_ridge >= 0.0f && cfg.feature_ridge <= 1000.0f) ||
                       !(cfg.feature_potential >= 0.0f && cfg.feature_potential <= 1.0f) ||
                       !(cfg.feature_flat_share >= 0.0f && cfg.feature_flat_share <= 1.0f) ||
                       !(cfg.flat_stream_slack >= 1.0f && cfg.flat_stream_slack <= 1000.0f);
  if (need == 0 || bad_cfg || arena == nullptr) {
    *status = Status::kBadArgument;
    return nullptr;
  }
  if (!arena_aligned(arena)) {
    *status = Status::kMisaligned;
    return nullptr;
  }
  if (bytes < need) {
    *status = Status::kBufferTooSmall;
    return nullptr;
  }
  ArenaLayout a(arena);
  auto* self = new (a.take<Simplifier>(1)) Simplifier();
  Impl* im = new (a.take<Impl>(1)) Impl();
  self->impl_ = im;
  im->cfg = cfg;
  im->bud = b;
  im->emit = emit;
  im->emit_ctx = emit_ctx;
  im->bytes_in_use = need;
  im->lay(a, cfg, b);
  im->win.init(cfg.seed);
  im->win.set_cell(1.0f, cfg.travel_axis);
  im->cal.set_travel_axis(cfg.travel_axis);
  im->thr.configure(cfg.threshold_mode == ThresholdMode::kMean ? classify::ThresholdRule::kMean
                                                               : classify::ThresholdRule::kMedian,
                    cfg.threshold);
  im->rnd.seed(cfg.seed);
  im->strat.seed(cfg.seed);
  im->strat.set_floor(cfg.cell_floor);
  im->rate.set_flat_share(cfg.mode == Mode::kFeature ? cfg.feature_flat_share : cfg.flat_share);
  im->sub.init();
  im->rate.set_target(cfg.target_keep);
  if (cfg.mode == Mode::kFeature)
    im->feat.init(feature::Rule{cfg.feature_edge_sigma, cfg.feature_ridge, cfg.feature_potential},
                  cfg.feature_grid ? feature::Source::kGrid : feature::Source::kScanlines);
  if (cfg.cell_mm > 0.0f) {
    im->set_cell(cfg.cell_mm);
    im->set_feature_scale();
  }
  *status = Status::kOk;
  return self;
}

namespace {
// Marks the stage busy for the length of a call; a call from inside its own emit callback sees it.
struct Busy {
  bool& flag;
  explicit Busy(bool& f) : flag(f) { flag = true; }
  ~Busy() { flag = false; }
  Busy(const Busy&) = delete;
  Busy& operator=(const Busy&) = delete;
};
}  // namespace

Status Simplifier::push(const Scanline& line) noexcept {
  Impl& m = *impl_;
  if (m.busy) return Status::kBadState;
  if (line.count != 0 && line.points == nullptr) return Status::kBadArgument;
  Busy guard(m.busy);
  ++m.st.scanlines;
  m.st.points_in += line.count;
  std::size_t n = line.count;
  if (n > m.bud.max_scanline) {
    ++m.st.scanlines_oversize;
    m.st.rejected_budget += n - m.bud.max_scanline;
    n = m.bud.max_scanline;
  }
  m.push_directed(line, n);
  return Status::kOk;
}

void Simplifier::set_target_keep(float target) noexcept {
  Impl& m = *impl_;
  if (!(target >= 0.0f)) target = 0.0f;
  if (target > 1.0f) target = 1.0f;
  // A new target starts the controller's error integral afresh, so the kept rate follows the new
  // value instead of the old debt.
  m.rate.set_target(target);
  m.cfg.target_keep = target;
}

Status Simplifier::flush() noexcept {
  Impl& m = *impl_;
  if (m.busy) return Status::kBadState;
  Busy guard(m.busy);
  m.end_pass();
  m.dir = 0.0f;  // a new scan decides its own direction
  m.has_ref = false;
  return Status::kOk;
}

const Stats& Simplifier::stats() const noexcept { return impl_->st; }
const Derived& Simplifier::derived() const noexcept { return impl_->dv; }
const Config& Simplifier::config() const noexcept { return impl_->cfg; }
std::size_t Simplifier::state_bytes() const noexcept { return impl_->bytes_in_use; }

bool Simplifier::self_check() const noexcept {
  const Impl& m = *impl_;
  return m.st.balanced() && m.win.self_check() &&
         m.st.live_points == m.win.live_points() + m.held + (m.features() ? m.feat.held() : 0u) &&
         m.held == (m.dv.calibrated ? 0u : m.cal.held_points());
}

}  // namespace seamstream
