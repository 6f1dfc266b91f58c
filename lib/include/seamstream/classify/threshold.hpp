// The adaptive curvature threshold: a running distribution of finished cells' mean curvature
// (sum for the mean, a log2 histogram for the median), and the threshold derived from it.
#pragma once

#include <cstdint>

namespace seamstream::classify {

enum class ThresholdRule : std::uint8_t {
  kMedian = 0,  ///< factor x (4.5 x running median): robust to sensor noise
  kMean,        ///< factor x running mean (paper 000, Eq. 11, streaming)
};

/// Hysteresis along the travel axis: a weld seam or an edge runs along the travel, and a cell on
/// it whose curvature falls just under the threshold (where the seam's kink lies near a cell
/// boundary, or noise) would leave a slab-long gap in it. A cell beside one that was steep in the
/// slab behind is steep from this fraction of the threshold (Canny's low threshold, one-sided
/// because the stream classifies slab after slab). 0.8 until 25bea86 (2026-12-22): with the exact cells and
/// aarch64's simulator noise the small noisy plate's seam had two slabs with no steep cell at 0.8.
inline constexpr float kFollowThreshold = 0.7f;

class CurvatureThreshold {
 public:
  /// The rule and its factor (0 means 1).
  void configure(ThresholdRule rule, float factor) noexcept {
    rule_ = rule;
    factor_ = factor > 0.0f ? factor : 1.0f;
  }

  /// Adds one cell's |H|; recomputes the threshold for the first 64 cells, then every 16th.
  /// O(1), O(histogram bins) when it recomputes.
  void add(float h) noexcept;
  /// Adds |H| for `weight` cells at once (a fitted cell standing for cells not fitted:
  /// Config::flat_stream's screened cells); weight 1 is add(h).
  void add(float h, std::uint32_t weight) noexcept;
  float threshold() const noexcept { return threshold_; }
  float mean() const noexcept { return mean_; }
  float median() const noexcept { return median_; }
  std::uint64_t count() const noexcept { return n_; }
  /// Running mean before the next recompute (for curvature sampling).
  float running_mean() const noexcept { return n_ != 0 ? static_cast<float>(sum_ / static_cast<double>(n_)) : 0.0f; }

 private:
  void update() noexcept;
  static constexpr int kBins = 128;      // log2 curvature, 4 bins per octave
  static constexpr float kLo = -24.0f;   // 2^-24 .. 2^8
  ThresholdRule rule_ = ThresholdRule::kMedian;
  float factor_ = 1.0f;
  double sum_ = 0.0;
  std::uint64_t n_ = 0;
  std::uint32_t hist_[kBins] = {};
  float threshold_ = 0.0f, mean_ = 0.0f, median_ = 0.0f;
};

}  // namespace seamstream::classify
