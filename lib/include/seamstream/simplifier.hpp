// The streaming simplification stage: octree-coded cell window, curvature classification and
// reduction (paper 000), in caller-provided memory.
//
// Lifetime and memory: Simplifier::create() places the instance and all of its tables inside the
// arena the caller hands in (at least required_bytes(), aligned to kArenaAlignment). Nothing is
// allocated afterwards; the arena must outlive the instance. There is nothing to destroy: the
// instance holds no other resource, so the caller simply stops using the arena.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream {

/// The reduction method. kOctreeCurvature is the paper's method; the others are its Table 2
/// comparison methods, run through the same cell window so they can be compared in one binary.
enum class Mode : std::uint8_t {
  kOctreeCurvature = 0,  ///< curvature-classified: random sampling in flat cells, gravity centres in steep
  kBoundingBox,          ///< every cell: the point nearest the centre of each sub-box
  kRandom,               ///< every cell: random sampling
  kGravity,              ///< every cell: the point nearest the mean of each sub-cube (regional gravity)
  kCurvatureSampling,    ///< every cell: random sampling at a rate proportional to its curvature
  kFeature,              ///< paper 002: every edge, valley-ridge and potential feature point, the rest sampled
};
const char* mode_name(Mode m) noexcept;
/// Parses "octree", "bbox", "random", "gravity", "curvature", "feature"; false when unknown.
bool parse_mode(const char* s, Mode* out) noexcept;

/// Which neighbours of a steep cell are treated as steep too.
enum class Dilate : std::uint8_t { kNone = 0, kCrossSection, kFull };

/// How the curvature threshold is derived.
enum class ThresholdMode : std::uint8_t {
  kAuto = 0,  ///< factor x (4.5 x running median of finished cells' curvature): robust to sensor noise
  kMean,      ///< factor x running mean of finished cells' curvature (paper Eq. 11, streaming)
};

/// Algorithm options. Lengths in the unit of the points (mm by convention).
struct Config {
  Mode mode = Mode::kOctreeCurvature;
  /// Cell side d0. 0: derived from the first scanlines so that a cell holds about
  /// points_per_cell points (paper: 4 mm at 0.6 mm spacing).
  float cell_mm = 0.0f;
  float points_per_cell = 90.0f;
  /// Smallest mean curvature (1/length) the classification must resolve above sensor noise: the
  /// derived cell grows with the measured range noise so noise reads below a third of it.
  /// Default 0.05/mm: a weld bead of 10 mm radius. 0: spacing alone decides.
  float feature_curvature = 0.05f;
  /// Sub-cube side s of the gravity-centre reduction. 0: chosen per cell so that a steep cell keeps
  /// about steep_keep of its points (paper: 3 mm).
  float sub_mm = 0.0f;
  float steep_keep = 0.9f;
  /// A steep cell makes its neighbours steep too, so the whole weld zone (the flat faces of a bead
  /// between its creased toes included) is reduced as steep: the 8 neighbours in its cross-section
  /// slab (default), all 26 (paper 000, Section 3's neighbourhood), or none (per-cell, as the paper).
  Dilate dilate = Dilate::kCrossSection;
  /// Keep rate of random sampling in flat cells (paper: 0.5). Ignored when target_keep > 0.
  float flat_keep = 0.5f;
  /// Curvature threshold factor (paper: 1.0 x the mean). 0 means 1.0.
  float threshold = 1.0f;
  ThresholdMode threshold_mode = ThresholdMode::kAuto;
  /// Overall kept fraction to converge on (0: off). Adapts the flat keep rate and, where needed,
  /// the steep sub-cube side (and for the comparison modes their one rate).
  float target_keep = 0.0f;
  /// With a target: the share of it flat cells are guaranteed (the rest goes to steep cells first).
  /// 0.4 keeps the flat plate within 2x the uniform grid's surface error; a link budget that must
  /// carry the weld above all uses a small share.
  float flat_share = 0.4f;
  /// Every finished cell that received points keeps at least one (no holes). false: a flat cell
  /// asked for no point keeps none, for a hard budget (a link) below one point per cell.
  bool cell_floor = true;
  /// Mode::kOctreeCurvature: flat cells sampled on the fly (docs/algorithm.md, "Flat cells on the
  /// fly"). A new cell whose cross cell (same cross indices) finished flat within the last few slabs
  /// stores only about flat_stream_slack x the share of points that cell kept (at least a fit's
  /// worth), evenly along its scanlines; at its finish it is fitted and classified as any cell, and
  /// reduced from what it stored: stratified when flat, gravity centres when it proves steep
  /// (counted, Stats::thinned_steep). false (default): every point of every cell is stored.
  /// Built only with the CMake option SEAMSTREAM_FLAT_STREAM (ON by default; Simplifier::
  /// flat_stream_built()): without it, true is refused (required_bytes 0, create kBadArgument).
  /// flat_stream_slack: in [1, 1000], checked whether flat_stream is on or not.
  bool flat_stream = false;
  float flat_stream_slack = 4.0f;
  /// With flat_stream: a predicted-flat cell is re-checked by a plane screen instead of the fit
  /// (its stored points' off-plane variance against 2x that of its column's last cell fitted flat;
  /// a failure is fitted), except one thinned cell in four of a column, which is fitted in full and
  /// stands for the screened ones in the threshold (docs/algorithm.md, "Flat cells on the fly").
  /// false (default): every predicted-flat cell is fitted, flat_stream's output as before 2026-12-25.
  bool flat_stream_screen = false;
  std::uint64_t seed = 1;
  /// Axis the scanner travels along: 0 x, 1 y, 2 z.
  std::uint8_t travel_axis = 0;
  /// How far behind the scan front (the trailing edge of the newest scanline) a cell must lie before
  /// it is finished. 0: one cell side.
  float margin_mm = 0.0f;
  /// Working volume on the two cross axes, as [min, max). min > max (default): centred on the
  /// first scanlines, +-2^20 cells wide. Points outside are rejected (counted).
  float cross_min_mm[2] = {1.0f, 1.0f};
  float cross_max_mm[2] = {0.0f, 0.0f};
  /// Latency bound: a live cell is finished at the latest this many input points after its first
  /// point arrived (0: no bound). Counted as aged_finishes.
  std::uint32_t max_cell_age_points = 0;
  /// Scanlines inspected to derive cell_mm when it is 0.
  std::uint32_t calib_scanlines = 16;

  // -- Mode::kFeature (paper 002; feature/feature_scan.hpp) --
  /// Neighbourhoods from a hash grid over each slice and the slices either side, for clouds with
  /// no scanline structure that are pushed as slices; false: from the scanlines themselves.
  bool feature_grid = false;
  /// Neighbourhood reach. 0: derived, max(2 x line spacing, the noise cell) on scanlines (at most
  /// a cell), a quarter of the cell on a grid.
  float feature_reach_mm = 0.0f;
  float feature_edge_sigma = 2.0f;      ///< edge: F_p > mean + this x deviation (paper Eq. 2: 2)
  float feature_ridge = 3.0f;           ///< valley-ridge: |k| > this x mean |k| (paper's C_T, 1.1..5)
  float feature_potential = 0.5f;       ///< potential: g_i > this x U_i (paper's T_g, 0..1)
  /// With a target: the share of it the non-feature points are guaranteed (flat_share's role in
  /// this mode; 0.5 keeps the mean surface error at the octree mode's over the simulator's range).
  float feature_flat_share = 0.5f;
};

/// Capacities fixed at start-up. required_bytes() turns them into a byte count.
struct Budget {
  std::uint32_t live_cells = 4096;      ///< cells in the window at once
  std::uint32_t points_per_cell = 1024; ///< stored points per cell; more are reservoir-subsampled
  std::uint32_t window_points = 262144; ///< points stored in live cells, all cells together
  std::uint32_t calib_points = 16384;   ///< points held while cell_mm is derived (0 when cell_mm given)
  std::uint32_t travel_slabs = 1024;    ///< cells along the travel axis the window spans (power of 2)
  std::uint32_t max_scanline = 65536;   ///< points in one pushed scanline
  /// Mode::kFeature: line rings (sensor_id modulo this), each of (3 feature_line_stride + 1) x
  /// max_scanline points of 84 bytes (a point, its scores and neighbour list); the largest line
  /// stride q a neighbourhood may span along travel. Other modes: nothing.
  std::uint32_t feature_rings = 2;
  std::uint32_t feature_line_stride = 4;
};

/// Counters. points_in == kept_flat + kept_steep + represented + rejected_total() + live_points,
/// always; live_points is 0 after flush().
struct Stats {
  std::uint64_t points_in = 0;
  std::uint64_t kept_flat = 0;
  std::uint64_t kept_steep = 0;
  std::uint64_t represented = 0;          ///< merged into a kept point of the same cell
  std::uint64_t rejected_nonfinite = 0;   ///< NaN or inf coordinate
  std::uint64_t rejected_outside = 0;     ///< outside the cross volume, or too far ahead of the front
  std::uint64_t rejected_late = 0;        ///< behind the finished part of the window
  std::uint64_t rejected_budget = 0;      ///< no cell could be had even after finishing early
  std::uint64_t live_points = 0;          ///< stored in live cells or the calibration buffer
  std::uint64_t scanlines = 0;
  std::uint64_t scanlines_oversize = 0;   ///< scanlines longer than Budget::max_scanline (tail rejected as budget)
  std::uint64_t cells_flat = 0;
  std::uint64_t cells_steep = 0;
  std::uint64_t cells_sparse = 0;         ///< too few points for a fit, even with neighbours: treated as flat
  std::uint64_t cells_neighbourhood = 0;  ///< under 12 points: fitted over the cell and its live neighbours
  std::uint64_t floor_cells = 0;          ///< flat cells that kept one point only because none keeps none
  std::uint64_t forced_finishes = 0;      ///< cells finished early because the cell or point pool was full
  std::uint64_t aged_finishes = 0;        ///< cells finished by max_cell_age_points
  std::uint64_t cell_overflow_points = 0; ///< points subsampled away inside a full cell (in represented)
  std::uint64_t thinned_points = 0;       ///< Config::flat_stream: points of thinned cells not stored (in represented)
  std::uint64_t cells_thinned = 0;        ///< Config::flat_stream: cells predicted flat (stored a share of their points)
  std::uint64_t thinned_steep = 0;        ///< of cells_thinned: proved steep at their finish (reduced as steep)
  std::uint64_t cells_screened = 0;       ///< of cells_thinned: found flat by the plane screen, not fitted
  std::uint64_t front_jumps = 0;          ///< scan front moved past the whole window at once
  std::uint64_t reversals = 0;            ///< the travel turned back (a return pass): the pass was finished, the next runs the other way
  std::uint64_t peak_live_cells = 0;
  std::uint64_t peak_live_points = 0;
  /// Mode::kFeature: points found by each test (a point counts under its first: edge, valley-ridge,
  /// potential); all go to feature cells, which keep every one unless a target leaves no room.
  std::uint64_t features_edge = 0;
  std::uint64_t features_ridge = 0;
  std::uint64_t features_potential = 0;

  std::uint64_t rejected_total() const noexcept {
    return rejected_nonfinite + rejected_outside + rejected_late + rejected_budget;
  }
  std::uint64_t kept() const noexcept { return kept_flat + kept_steep; }
  bool balanced() const noexcept {
    return points_in == kept() + represented + rejected_total() + live_points;
  }
};

/// What the stage knows about one finished cell.
struct CellInfo {
  std::uint64_t code;      ///< octree code Q (travel index taken modulo 2^21)
  std::int64_t travel_index;
  float curvature;         ///< |H|, 0 when not computed
  float threshold;         ///< threshold in force when it was classified
  PointClass cls;
  std::uint32_t points;    ///< points the cell received (stored + subsampled away)
  std::uint64_t born;      ///< Stats::points_in when its first point arrived
};

/// Receives the kept points of each finished cell. Called from push() and flush(); pts is valid
/// only during the call. push() and flush() called from here return kBadState; reading stats() is fine.
using EmitFn = void (*)(void* ctx, const Point* pts, std::size_t n, const CellInfo& cell);

/// Derived parameters, readable after calibration.
struct Derived {
  bool calibrated = false;
  float cell_mm = 0.0f;
  float line_spacing_mm = 0.0f;    ///< median distance between neighbours along a scanline
  float travel_step_mm = 0.0f;     ///< median travel advance between scanlines of one sensor
  float noise_mm = 0.0f;           ///< range noise estimated from second differences along lines
  float noise_cell_mm = 0.0f;      ///< cell side the noise floor asks for
  float threshold = 0.0f;          ///< curvature threshold currently in force
  float curvature_mean = 0.0f;
  float curvature_median = 0.0f;
  float flat_rate = 0.0f;          ///< current flat keep rate
  float steep_rate = 0.0f;         ///< current steep keep target (Mode::kFeature: of feature cells)
  /// Mode::kFeature: the neighbourhood used (feature::Source: 0 scanlines, 1 grid), its reach and
  /// stride along a line, and the edge and valley-ridge thresholds in force.
  std::uint8_t feature_source = 0;
  float feature_reach_mm = 0.0f;
  std::uint32_t feature_stride = 0;
  float feature_edge_threshold = 0.0f;
  float feature_ridge_threshold = 0.0f;
};

class Simplifier {
 public:
  /// Bytes the arena must have for this config and budget; 0 when the budget is invalid
  /// (zero capacities, travel_slabs not a power of two or over 2^21 (the octree code's travel
  /// bits), points_per_cell > window_points), or Config::flat_stream asked for and not built.
  [[nodiscard]] static std::size_t required_bytes(const Config& cfg, const Budget& budget) noexcept;

  /// Whether Config::flat_stream was built (CMake SEAMSTREAM_FLAT_STREAM); false: asking for it is refused.
  [[nodiscard]] static bool flat_stream_built() noexcept;

  /// Places an instance in [arena, arena + bytes). Returns null and sets *status on a bad config,
  /// a too small or misaligned arena. emit is called for every finished cell. O(capacity) to clear
  /// the tables, once.
  [[nodiscard]] static Simplifier* create(const Config& cfg, const Budget& budget, void* arena,
                                          std::size_t bytes, EmitFn emit, void* emit_ctx,
                                          Status* status) noexcept;

  /// Feeds one scanline. Cost: O(line.count) to place the points plus finishing work (classifying
  /// and reducing) of about three times that many stored points (at least one cell), so the
  /// backlog drains and no push pays for a burst. The calibration push (when cell_mm is derived) also replays the held points once.
  /// Points beyond Budget::max_scanline are rejected as budget.
  /// kBadArgument: points is null with a count; kBadState: called from inside the emit callback.
  [[nodiscard]] Status push(const Scanline& line) noexcept;

  /// Changes the target keep rate from now on (link-budget control). 0 turns the target off and
  /// goes back to flat_keep. O(1).
  void set_target_keep(float target) noexcept;

  /// Finishes every live cell (end of scan). After it the stage accepts a new scan.
  /// kBadState: called from inside the emit callback.
  [[nodiscard]] Status flush() noexcept;

  const Stats& stats() const noexcept;
  const Derived& derived() const noexcept;
  const Config& config() const noexcept;
  /// Bytes of the arena actually in use.
  std::size_t state_bytes() const noexcept;
  /// Checks the internal invariants (counters, table consistency); for tests. O(capacity).
  bool self_check() const noexcept;

  Simplifier(const Simplifier&) = delete;
  Simplifier& operator=(const Simplifier&) = delete;

 private:
  Simplifier() = default;
  struct Impl;
  Impl* impl_ = nullptr;
};

}  // namespace seamstream
