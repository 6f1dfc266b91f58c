// Which way a scan travels, from its first scanlines: the axis along which successive scanlines'
// centroids advance. A scan's lines advance steadily and mostly one way along one axis; the rows
// of a camera frame (stereo, time of flight) do not, and such input is better cut into slices.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/types.hpp"

namespace seamstream::calibrate {

struct TravelVerdict {
  bool decided = false;    ///< enough scanlines with finite points were seen
  bool advances = false;   ///< the centroids advance along `axis` like a scan's
  std::uint8_t axis = 0;   ///< 0 x, 1 y, 2 z: the axis of the largest median advance
  float step_mm = 0.0f;    ///< median advance per scanline along it (signed)
  float monotone = 0.0f;   ///< share of steps that go the majority way along it
};

/// Fixed memory (kMaxLines centroids); no allocation.
class TravelAxisDetector {
 public:
  static constexpr std::uint32_t kMaxLines = 64;
  /// Adds one scanline (its finite points' centroid; lines with none are skipped). O(n).
  void add(const Point* pts, std::size_t n) noexcept;
  std::uint32_t lines() const noexcept { return n_; }
  bool full() const noexcept { return n_ == kMaxLines; }
  /// The verdict from what was added; decided once at least 8 lines were seen. O(kMaxLines log).
  TravelVerdict verdict() const noexcept;

 private:
  float c_[kMaxLines][3] = {};
  std::uint32_t n_ = 0;
};

}  // namespace seamstream::calibrate
