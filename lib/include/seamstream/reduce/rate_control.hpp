// The keep-rate controller: turns a target kept fraction into per-cell rates, and pays back the
// error of what was already kept over the next few thousand points.
#pragma once

#include <cstdint>

#include <algorithm>

#include "seamstream/core/rounding.hpp"

namespace seamstream::reduce {

/// Rates for one cell of the octree-curvature method.
struct Rates {
  float flat;    ///< kept fraction of a flat cell
  float steep;   ///< kept fraction a steep cell aims at
  /// The rate a flat cell is asked by its count (flat less what the area rule has kept over it
  /// lately; flat keeps the area rule's density): see RateController::flat_finished.
  float flat_count = -1.0f;  ///< negative: flat
  /// A steep cell's rate above flat a unit of its curvature over the threshold earns (the budget
  /// shared by curvature when it is short: RateController::steep_rate); infinite: all at steep.
  float per_curvature = 1e30f;
};

class RateController {
 public:
  /// Points over which a rate error is paid back: a cloud much shorter than this ends before the
  /// kept fraction has settled on the target.
  static constexpr float kHorizonPoints = 8192.0f;
  /// A cell steep only by dilation keeps flat + mix (steep - flat), its mix the share of the
  /// threshold its own curvature reaches (dilated_mix), at least kDilatedMix: the plate beside an
  /// edge keeps little more than the plate, a bead's face that nearly made the threshold nearly
  /// the steep rate. The mean of the two rates (0.5 for every such cell) until cb89077 (2026-12-22).
  static constexpr float kDilatedMix = 0.25f;
  /// The mix of a cell steep by dilation only, of curvature h under threshold t. Under a target
  /// (2026-12-25) without the floor kDilatedMix: such a cell's share of the steep budget is what its
  /// own curvature earns, down to the flat rate. O(1).
  static float dilated_mix(float h, float t, bool target = false) noexcept {
    const float m = t > 0.0f && h > 0.0f ? h / t : 0.0f;
    const float floor = target ? 0.0f : kDilatedMix;
    return m < floor ? floor : (m > 1.0f ? 1.0f : m);
  }

  /// 0 turns the target off. A new target starts the error integral afresh.
  void set_target(float target) noexcept;
  /// The share of the target flat cells are guaranteed (0..1).
  void set_flat_share(float share) noexcept { flat_share_ = share; }
  float target() const noexcept { return target_; }
  bool active() const noexcept { return target_ > 0.0f; }

  /// Records one finished cell: the points it received, kept, and whether it was reduced as steep
  /// by its own curvature (own) or only because a neighbour marked it (dilated, at rate mix).
  void finished(std::uint32_t received, std::uint32_t kept, bool own, bool dilated, float mix, float over = 1.0f) noexcept {
    points_ += received;
    kept_ += kept;
    if (own) {
      steep_points_ += received;
      const unsigned b = over_bin(over);
      bin_points_[b] += received;
      bin_over_[b] += static_cast<std::uint64_t>(received) * round_count(std::min(over, kOverMax) * kMixOne);
    }
    if (dilated) {
      dilated_points_ += received;
      dilated_mix_ += static_cast<std::uint64_t>(received) * round_count(mix * kMixOne);
    }
  }

  /// Records one finished flat cell under a target: the points it received, kept, and the flat
  /// rate in force. What flat cells keep over that rate (the area rule's points in sparse cells)
  /// is taken back from the count of the next flat cells (Rates::flat_count, never below 0), so the
  /// flat cells as a whole keep about their rate, and the overshoot no longer comes off the steep
  /// cells. Bounded: at most flat x kHorizonPoints of debt is carried. O(1).
  void flat_finished(std::uint32_t received, std::uint32_t kept, float flat) noexcept;

  /// The target plus the correction that pays back the error so far. O(1).
  float corrected() const noexcept;
  /// Share of received points that went to steep cells (0.1 until 1000 points are in).
  float steep_share() const noexcept;
  /// Rates of the octree-curvature method: flat cells are guaranteed flat_share of the target,
  /// steep cells take the rest of the budget up to steep_keep (cells steep by dilation only keep
  /// their mix of the way between the two rates, and the split accounts for them); both carry the
  /// correction. O(1).
  Rates octree_rates(float steep_keep) const noexcept;
  /// A steep cell's rate by its curvature over the threshold (over = h / t): flat plus over x
  /// per_curvature, at most steep_keep (all of them r.steep when the budget suffices). O(1).
  static float steep_rate(const Rates& r, float steep_keep, float over) noexcept {
    if (r.per_curvature >= 1e29f || r.steep <= r.flat) return r.steep;
    return std::min(steep_keep, r.flat + std::min(over, kOverMax) * r.per_curvature);
  }
  static constexpr float kOverMax = 1024.0f;
  /// The budget goes by curvature only when one steep rate would be under this x the flat rate.
  static constexpr float kByCurvatureUnder = 4.0f;

 private:
  float per_curvature(const Rates& r, float steep_keep, float weight) const noexcept;
  float target_ = 0.0f;
  float flat_share_ = 0.4f;
  static constexpr float kMixOne = 256.0f;  // dilated_mix_ in 1/256 (integer sums: the same on every target)
  std::uint64_t points_ = 0, kept_ = 0, steep_points_ = 0, dilated_points_ = 0;
  // Flat cells' points kept over their rate, in 1/kMixOne points, within [0, flat x horizon].
  std::int64_t flat_over_ = 0;
  std::uint64_t dilated_mix_ = 0;  // sum of received x mix x kMixOne over the cells steep by dilation only
  // Own-steep cells' points by their curvature over the threshold, log2 bins from 1/2 to kOverMax:
  // points, and points x over in 1/kMixOne.
  static constexpr unsigned kOverBins = 12;
  static unsigned over_bin(float over) noexcept {
    unsigned b = 0;
    for (float e = 1.0f; b + 1 < kOverBins && over >= e; e *= 2.0f) ++b;
    return b;
  }
  std::uint64_t bin_points_[kOverBins] = {};
  std::uint64_t bin_over_[kOverBins] = {};
};

}  // namespace seamstream::reduce
