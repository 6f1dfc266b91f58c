// The keep-rate controller: turns a target kept fraction into per-cell rates, and pays back the
// error of what was already kept over the next few thousand points.
#pragma once

#include <cstdint>

namespace seamstream::reduce {

/// Rates for one cell of the octree-curvature method.
struct Rates {
  float flat;    ///< kept fraction of a flat cell
  float steep;   ///< kept fraction a steep cell aims at
};

class RateController {
 public:
  /// 0 turns the target off. A new target starts the error integral afresh.
  void set_target(float target) noexcept;
  float target() const noexcept { return target_; }
  bool active() const noexcept { return target_ > 0.0f; }

  /// Records one finished cell: the points it received, kept, and whether it was reduced as steep.
  void finished(std::uint32_t received, std::uint32_t kept, bool steep) noexcept {
    points_ += received;
    kept_ += kept;
    if (steep) steep_points_ += received;
  }

  /// The target plus the correction that pays back the error so far. O(1).
  float corrected() const noexcept;
  /// Share of received points that went to steep cells (0.1 until 1000 points are in).
  float steep_share() const noexcept;
  /// Rates of the octree-curvature method: flat cells are guaranteed half the target rate, steep
  /// cells take the rest of the budget up to steep_keep; both carry the correction. O(1).
  Rates octree_rates(float steep_keep) const noexcept;

 private:
  float target_ = 0.0f;
  std::uint64_t points_ = 0, kept_ = 0, steep_points_ = 0;
};

}  // namespace seamstream::reduce
