// Camera frames to scanlines: the laser stripe's row per column (LineExtractor), each valid column
// triangulated through the calibration's geometry (LaserGeometry), the frame's travel added. What
// `run --source frames:` and `v4l2:` share (through drivers/camera's owning wrapper), so both give
// the same scanlines for the same frames. Fixed memory from the caller's arena (the widest frame).
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/types.hpp"
#include "seamstream/optics/camera.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace seamstream::optics {

/// Where a frame lies along the travel: its sequence number times the step (so a frame the
/// camera dropped leaves its gap instead of pulling the rest of the scan back), or its timestamp
/// times the speed (when not 0). The first frame is at 0. Sequence numbers may wrap.
class FrameTravel {
 public:
  FrameTravel(double mm_per_frame, double speed_mm_s) noexcept : step_(mm_per_frame), speed_(speed_mm_s) {}
  bool needs_timestamps() const noexcept { return speed_ != 0.0; }
  double at(std::uint32_t sequence, std::uint64_t timestamp_ns) noexcept {
    if (!started_) {
      started_ = true;
      seq0_ = sequence;
      ts0_ = timestamp_ns;
    }
    frames_ += static_cast<std::uint32_t>(sequence - seq0_);  // modulo 2^32: a wrap is one step
    seq0_ = sequence;
    if (speed_ != 0.0) return speed_ * static_cast<double>(static_cast<std::int64_t>(timestamp_ns - ts0_)) * 1e-9;
    return step_ * static_cast<double>(frames_);
  }

 private:
  double step_, speed_;
  bool started_ = false;
  std::uint32_t seq0_ = 0;
  std::uint64_t ts0_ = 0, frames_ = 0;
};

class FrameProfiler {
 public:
  /// Bytes create() needs for frames up to max_width columns (0 when max_width is 0).
  [[nodiscard]] static std::size_t required_bytes(std::uint32_t max_width) noexcept;
  /// The profiler in `arena` (kArenaAlignment-aligned, required_bytes() long); null with *status.
  [[nodiscard]] static FrameProfiler* create(const LaserGeometry& geometry, std::uint32_t max_width, void* arena,
                                             std::size_t bytes, Status* status) noexcept;
  /// The frame's scanline (valid until the next call): tag = column, intensity = stripe peak, x +=
  /// travel_mm. max_value: the format's largest sample (the saturation level). Frames wider than
  /// max_width give an empty scanline (counted in frames_refused()).
  const Scanline& profile(const Image& img, std::uint32_t sequence, std::uint64_t timestamp_ns, double travel_mm,
                          std::uint32_t max_value) noexcept;
  /// Where the frames' first pixel sits on the sensor (a crop, a region of interest): pixel (c, r)
  /// of a frame is the calibration's (c + x, r + y). Default (0, 0).
  void set_origin(std::uint32_t x, std::uint32_t y) noexcept {
    origin_x_ = x;
    origin_y_ = static_cast<double>(y);
  }
  /// The extraction's method and gates (default: line_config_for() of each frame's depth).
  void set_line_choice(const LineChoice& ch) noexcept { choice_ = ch; }
  const LineChoice& line_choice() const noexcept { return choice_; }
  const LineStats& lines() const noexcept { return x_->stats(); }
  std::uint64_t triangulation_failed() const noexcept { return failed_; }
  std::uint64_t frames_refused() const noexcept { return refused_; }
  const LaserGeometry& geometry() const noexcept { return geo_; }

 private:
  FrameProfiler() = default;
  LaserGeometry geo_{};
  LineChoice choice_{};
  LineExtractor* x_ = nullptr;
  LinePoint* line_ = nullptr;  // max_width of them
  Point* pts_ = nullptr;       // max_width of them
  Scanline l_{};
  std::uint64_t failed_ = 0, refused_ = 0;
  std::uint32_t origin_x_ = 0;
  double origin_y_ = 0.0;
};

}  // namespace seamstream::optics
