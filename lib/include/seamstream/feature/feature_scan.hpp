// Paper 002's feature points, found while the scan runs (Mode::kFeature).
//
// Each point gets a small neighbourhood from the scan itself, with no k-d tree and no allocation:
//   - scanlines (Source::kScanlines): the points s and 2s indices away on its own line and, on the
//     lines q before and after it from the same sensor, the point nearest it and the ones s indices
//     either side (up to 10; s and q from the derived reach, so the neighbourhood is about as long
//     along travel as across). They stand in for the paper's Delaunay neighbourhood: on a scan the
//     neighbours around a point are its line's and the next lines'.
//   - a grid (Source::kGrid), for clouds with no scanline structure cut into slices: the up to 10
//     nearest points within the reach among the slice and the slices either side, found in a
//     fixed-memory hash grid of side reach rebuilt over those three slices.
// Over that neighbourhood (the point included) the classify/ quadric fit gives the normal and the
// principal curvatures, and the paper's three tests mark the feature points:
//   1. edge points (Eqs. 1-2): F_p = |mean of the unit vectors from p to its first ring (on
//      scanlines: the two line neighbours and the nearest point of each adjacent line; on a grid:
//      the neighbourhood)|, an edge when F_p - m_F > edge_sigma sigma_F (running mean and deviation
//      of F over the scan);
//   2. valley-ridge points: the larger principal curvature |k| = |H| + sqrt(H^2 - K) over
//      ridge_factor (C_T) times the running mean of |k|;
//   3. potential feature points (Eqs. 4-9): the bending operator f_p = mean |cos theta| between the
//      normal and the vectors to the neighbours; around every valley-ridge point v the discrete
//      gradient G_i = |f_v - f_i| / |v - p_i| to each neighbour; a neighbour counts U_i each time it
//      is one, g_i each time its G_i is over the mean of v's; a potential point when g_i > T_g U_i.
// A line is released (its marks final) 3q lines after it arrived on its ring: its own features
// need line + q, its valley-ridge points' gradients need line + q's operator, and its counts come
// from the valley-ridge points of the lines q either side. Rings are per sensor (sensor_id modulo
// the ring count), so interleaved sensors never mix their neighbourhoods; a ring of 3 q_max + 1
// lines bounds q. On a grid q is 1.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::feature {

inline constexpr std::uint32_t kNeighbours = 10;
/// The median |k| of the fit over a scanline neighbourhood of reach R on a plane with range noise
/// sigma is about kNoiseCurvature sigma / R^2 (measured on the simulator's plates).
inline constexpr float kNoiseCurvature = 9.0f;
/// Lines a ring holds for a line stride of q.
constexpr std::uint32_t ring_lines(std::uint32_t q) noexcept { return 3 * q + 1; }

enum class Source : std::uint8_t { kScanlines = 0, kGrid };
const char* source_name(Source s) noexcept;

/// What marked a point (one byte a point; 0: not a feature).
enum Mark : std::uint8_t { kMarkEdge = 1, kMarkRidge = 2, kMarkPotential = 4 };

/// The paper's three thresholds.
struct Rule {
  float edge_sigma = 2.0f;       ///< Eq. 2's 2
  float ridge_factor = 3.0f;     ///< C_T (the paper: between 1.1 and 5)
  float potential_share = 0.5f;  ///< T_g (the paper: in (0, 1))
};

/// Points marked by each test (a point counts under its first test only), and how many were scored.
struct Counts {
  std::uint64_t edge = 0, ridge = 0, potential = 0;
  std::uint64_t scored = 0;   ///< points that had at least one neighbour
  std::uint64_t no_fit = 0;   ///< under 5 neighbours: no curvature (never a valley-ridge point)
};

/// A line whose marks are final: its feature points first (features of them), then the rest.
/// Valid until the next push() or drain().
struct Released {
  const Point* pts = nullptr;
  std::uint32_t n = 0;
  std::uint32_t features = 0;
};

class FeatureScan {
 public:
  /// Bytes for `rings` rings of ring_lines(max_q) lines of up to line_points points (and the
  /// grid's table when src is kGrid).
  void layout(ArenaLayout& a, std::uint32_t line_points, std::uint32_t rings, std::uint32_t max_q, Source src) noexcept;
  void init(const Rule& rule, Source src) noexcept;
  /// Neighbourhood reach and, for scanlines, the point spacing along a line and the travel step
  /// between a sensor's lines: the stride s is reach / (2 spacing), the line stride q is
  /// 0.75 reach / step (each at least 1, 1 when unknown; q at most max_q). Neighbours are gated at
  /// max(2 reach, 1.5 q step); on a grid at the reach. Before the first push.
  void set_scale(float reach_mm, float line_spacing_mm, float travel_step_mm) noexcept;
  float reach_mm() const noexcept { return reach_; }
  std::uint32_t stride() const noexcept { return stride_; }
  std::uint32_t line_stride() const noexcept { return q_; }
  Source source() const noexcept { return src_; }

  /// Takes the finite points of one line (n <= line_points) onto ring sensor % rings; non-finite
  /// points are counted in *nonfinite and not taken; a line with no finite point is skipped.
  /// Returns the line this push made final (n == 0: none yet). O(n x neighbourhood).
  Released push(std::uint32_t sensor, const Point* pts, std::size_t n, std::uint64_t* nonfinite) noexcept;
  /// End of scan: the held lines, one a call, until n == 0; the rings are then empty.
  Released drain() noexcept;

  /// Points taken and not yet released.
  std::uint64_t held() const noexcept { return held_; }
  const Counts& counts() const noexcept { return counts_; }
  /// Thresholds in force: m_F + edge_sigma sigma_F, and C_T mean |k|.
  float edge_threshold() const noexcept;
  float ridge_threshold() const noexcept;
  /// The running mean of |k| over the fitted points (the prior's clean samples included).
  float mean_curvature() const noexcept { return k_n_ > 0 ? static_cast<float>(k_sum_ / k_n_) : 0.0f; }

 private:
  struct Attr {
    float edge, bend, curv;  // F_p, f_p, |k|
    std::uint8_t marks, nn;  // marks so far, neighbours found
    std::uint8_t u, g;       // the potential test's counts
  };
  struct Ring {
    std::uint64_t lines = 0;  // lines taken so far (line l sits in slot l % ring_lines_)
  };
  std::uint32_t slot(std::uint32_t ring, std::uint64_t line) const noexcept {
    return ring * n_lines_ + static_cast<std::uint32_t>(line % n_lines_);
  }
  std::uint32_t slot_base(std::uint32_t ring, std::uint64_t line) const noexcept { return slot(ring, line) * cap_; }
  std::uint32_t& count(std::uint32_t ring, std::uint64_t line) noexcept { return counts_of_[slot(ring, line)]; }
  std::uint32_t count(std::uint32_t ring, std::uint64_t line) const noexcept { return counts_of_[slot(ring, line)]; }
  void score_line(std::uint32_t ring, std::uint64_t line) noexcept;
  void gradient_line(std::uint32_t ring, std::uint64_t line) noexcept;
  Released release_line(std::uint32_t ring, std::uint64_t line) noexcept;
  Released advance(std::uint32_t ring) noexcept;
  std::uint32_t nearest_on(std::uint32_t ring, std::uint64_t adj, const Point& p, std::uint32_t* cursor) const noexcept;
  std::uint32_t scan_neighbours(std::uint32_t ring, std::uint64_t line, std::uint32_t i, std::uint32_t* cursor,
                                std::uint32_t* out) const noexcept;
  float ring_edge(std::uint32_t ring, std::uint64_t line, std::uint32_t i, std::uint32_t* cursor) const noexcept;
  float unit_sum(const Point& p, const std::uint32_t* nb, std::uint32_t m) const noexcept;
  void grid_build(std::uint32_t ring, std::uint64_t line) noexcept;
  std::uint32_t grid_neighbours(std::uint32_t at, std::uint32_t* out) const noexcept;
  void score_point(std::uint32_t at, const std::uint32_t* nb, std::uint32_t m, float edge) noexcept;

  Point* pts_ = nullptr;       // rings x kRingLines x cap_
  Attr* attr_ = nullptr;
  std::uint32_t* nbr_ = nullptr;  // kNeighbours a point: global indices into pts_
  Point* spare_ = nullptr;     // cap_: a released line's features, in order
  Ring* rings_ = nullptr;
  std::uint32_t* counts_of_ = nullptr;  // points of each ring slot
  std::uint32_t cap_ = 0, n_rings_ = 0, n_lines_ = 4, max_q_ = 1;
  // The grid (kGrid only): open addressing on the cell key, chains through next_.
  std::uint64_t* keys_ = nullptr;
  std::uint32_t* heads_ = nullptr;
  std::uint32_t* next_ = nullptr;
  std::uint32_t* used_ = nullptr;  // slots filled by the last build, to clear them
  std::uint32_t table_mask_ = 0, n_used_ = 0;

  Rule rule_{};
  Source src_ = Source::kScanlines;
  float reach_ = 1.0f, inv_reach_ = 1.0f, gate2_ = 4.0f;
  std::uint32_t stride_ = 1, q_ = 1;
  std::uint64_t held_ = 0;
  std::uint32_t drain_ring_ = 0, drain_steps_ = 0;
  Counts counts_{};
  // Running statistics (Welford for F; a plain mean for |k|).
  double f_n_ = 0, f_mean_ = 0, f_m2_ = 0;
  double k_n_ = 0, k_sum_ = 0;
};

}  // namespace seamstream::feature
