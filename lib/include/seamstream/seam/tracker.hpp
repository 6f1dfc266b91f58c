// The seam along the scan: per-profile joints smoothed into seam vertices, one every step_mm of
// travel and side.
//
// Each side keeps its newest joints in a ring (fixed capacity, laid out in the arena). Vertex k
// stands at travel k * step_mm; it is emitted as soon as a joint arrives at or beyond
// k * step_mm + window_mm / 2, so the latency is half a window of travel. Over the joints in its
// window (quality at least min_quality) each coordinate is fitted by a line in travel, the
// joints whose root lies farther than max(outlier_mm, 3 x 1.4826 x MAD) from the fit are dropped
// (spatter, reflections, a tack's bump in the toes) and the line refitted: the vertex is the fit's
// value at k * step_mm, the travel tangent its slope. The torch direction is the bisector of the
// two plates' normals.
//
// Events (bits of SeamVertex::events): the first vertex of a side starts its seam; flush() ends
// it; a vertex whose mean leg is tack_leg_mm over the seam's running leg is in a tack weld (for at
// most max_tack_mm: a leg over it for longer is the bead's, and the running leg takes it); an
// open joint's root gap over gap_limit_mm is a gap; where a vertex finds too few joints and the hole
// in the usable joints is over lost_mm of travel, the side emits one vertex flagged lost (with no
// geometry) and starts again when joints return.
//
// Works whichever way the scan travels (the sign is taken from the first joints half a step
// apart; up to 32 joints wait for it). Bounded work:
// O(capacity) a vertex, O(1) a joint; no allocation.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/ring.hpp"
#include "seamstream/core/types.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/vertex.hpp"

namespace seamstream::seam {

struct TrackerConfig {
  std::uint8_t travel_axis = 0;   ///< as JointConfig::travel_axis: where travel goes in a vertex's (x, y, z)
  float step_mm = 1.0f;           ///< a vertex every step_mm of travel and side
  float window_mm = 6.0f;         ///< joints within window_mm / 2 of a vertex smooth it
  float min_quality = 0.3f;       ///< joints below this quality are not used
  float outlier_mm = 0.25f;       ///< a root at most this far off the fit is never an outlier
  float tack_leg_mm = 1.0f;       ///< a leg this much over the seam's running leg: a tack weld
  float max_tack_mm = 30.0f;      ///< over the running leg for longer than this: the bead's size, the running leg takes it
  float gap_limit_mm = 1.0f;      ///< an open joint's root gap over this: a gap event
  float lost_mm = 5.0f;           ///< no usable joint over this much travel: tracking lost
  std::uint32_t capacity = 128;   ///< joints held per side (the window's count at the densest spacing, and more)
};

struct TrackerStats {
  std::uint64_t joints = 0;          ///< joints added
  std::uint64_t joints_low_quality = 0;
  std::uint64_t joints_outliers = 0;  ///< dropped by a vertex's robust fit
  std::uint64_t joints_overwritten = 0;  ///< pushed out of a full ring before their vertices were due
  std::uint64_t vertices = 0;        ///< with geometry
  std::uint64_t lost = 0;            ///< lost-tracking vertices
  std::uint64_t tacks = 0, gaps = 0;  ///< vertices with those events
};

class SeamTracker {
 public:
  using EmitFn = void (*)(void* ctx, const SeamVertex& v);

  void layout(ArenaLayout& a, std::uint32_t capacity) noexcept;
  /// kBadArgument when a value is out of range or capacity exceeds the laid-out one.
  [[nodiscard]] Status configure(const TrackerConfig& c, EmitFn emit, void* ctx) noexcept;
  /// A 4 x 4 row-major rigid transform applied to every vertex on output (the scanner-to-robot
  /// hand-eye result); null: none.
  void set_transform(const float* m16) noexcept;

  /// One profile's joint; emits the vertices it completes. O(capacity) per vertex emitted.
  void add(const Joint& j, std::uint64_t timestamp_ns) noexcept;
  /// The rest of every side's vertices (the last one flagged end); the tracker starts afresh.
  void flush() noexcept;

  const TrackerStats& stats() const noexcept { return st_; }
  const TrackerConfig& config() const noexcept { return cfg_; }

 private:
  struct Meas {
    float t;  // travel, signed so it grows along the scan
    std::uint64_t ts;
    float root[2], toe_f[2], toe_w[2], nf[2], nw[2];
    float leg_f, leg_w, conv, gap, quality;
  };
  struct Side {
    Meas* store = nullptr;  // layout()'s room for `capacity` joints
    Ring<Meas> meas;        // the joints a vertex may still need, oldest first
    std::int64_t next_k = 0;
    bool have_k = false, started = false, lost = false;
    float last_good = 0;   // travel of the newest usable joint
    float leg_base = 0;    // running leg (outside tacks)
    bool have_base = false;
    bool in_tack = false;  // the vertices since tack_from stood over the running leg
    float tack_from = 0;
    /// Empty, as before the first joint, over `capacity` of the store.
    void restart(std::uint32_t capacity) noexcept {
      meas.reset(store, capacity);
      next_k = 0;
      have_k = started = lost = have_base = in_tack = false;
      last_good = leg_base = tack_from = 0;
    }
  };
  void place(const Joint& j, std::uint64_t timestamp_ns) noexcept;
  void release_held() noexcept;
  void emit_due(Side& s, int side, float newest) noexcept;
  bool vertex(Side& s, int side, std::int64_t k, SeamVertex& out) noexcept;
  // vertex()'s steps.
  struct RootLine {
    float au = 0, bu = 0, av = 0, bv = 0;  // root = (au + bu dt, av + bv dt) at dt along travel
  };
  struct VertexSums;
  std::uint32_t select(const Side& s, float tk) noexcept;
  float median(std::uint32_t r) noexcept;
  RootLine fit_root(const Side& s, float tk) const noexcept;
  template <class Resid>
  std::uint32_t reject(const Side& s, Resid resid) noexcept;
  bool robust_root(const Side& s, float tk, std::uint32_t n, RootLine* line, std::uint32_t* kept) noexcept;
  void leg_regime(const Side& s, float* leg_med, float* leg_lim) noexcept;
  void accumulate(Side& s, float tk, float leg_med, float leg_lim, VertexSums& sums) const noexcept;
  void compose(const VertexSums& sums, const RootLine& rl, int side, float tk, std::uint32_t kept, std::uint32_t n,
               SeamVertex& out) const noexcept;
  void flag_events(Side& s, SeamVertex& out) noexcept;
  void output(SeamVertex& v) noexcept;
  float to_travel(float t) const noexcept { return sign_ < 0 ? -t : t; }

  Side sides_[2];
  std::uint32_t cap_ = 0;
  TrackerConfig cfg_{};
  EmitFn emit_ = nullptr;
  void* ctx_ = nullptr;
  float xf_[16] = {};
  bool have_xf_ = false;
  int sign_ = 0;             // +1 / -1 once the scan's direction is known
  float first_t_ = 0;
  bool have_first_ = false;
  // Joints held until the direction is known: until one is half a step from the first.
  static constexpr std::uint32_t kHold = 32;
  Joint* hold_ = nullptr;            // in the arena: the object stays small (stack of a counting pass)
  std::uint64_t* hold_ts_ = nullptr;
  std::uint32_t held_ = 0;
  float* scratch_ = nullptr;  // residuals for the median (capacity)
  std::uint8_t* use_ = nullptr;
  TrackerStats st_{};
};

}  // namespace seamstream::seam
