// Camera frames to scanlines: the laser stripe's row per column (optics::LineExtractor), each valid
// column triangulated through the calibration (optics::LaserGeometry), the frame's travel added.
// Shared by `run --source frames:` and `v4l2:`, so both give the same scanlines for the same
// frames. Its memory is fixed at construction (the widest frame it takes).
#pragma once

#include <cstdint>
#include <vector>

#include "seamstream/core/types.hpp"
#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace seamstream::drivers {

/// Where a frame lies along the travel, from the calibration: its sequence number times the step
/// (so a frame the camera dropped leaves its gap instead of pulling the rest of the scan back), or
/// its timestamp times the speed. The first frame is at 0. Sequence numbers may wrap.
class FrameTravel {
 public:
  explicit FrameTravel(const Calibration& c) : step_(c.travel_mm_per_frame), speed_(c.travel_speed_mm_s) {}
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

/// What a user chose of the laser-line extraction (`run --source frames:DIR?method=..&min_peak=..`,
/// `laser-line --method ..`); the rest, and whatever is left unset, from optics::line_config_for()
/// of the frames' depth.
struct LineChoice {
  optics::LineMethod method = optics::LineMethod::kCentreOfGravity;
  std::uint32_t min_peak = 0;   ///< DN over the background; 0: 40/255 of full scale
  float k_sigma = -1.0f;        ///< < 0: the default (6)
  float cog_threshold = -1.0f;  ///< < 0: the default (0.1)
};
/// The configuration for samples up to max_value with the choice applied.
optics::LineConfig line_config(const LineChoice& ch, std::uint32_t max_value) noexcept;

class FrameProfiler {
 public:
  FrameProfiler(const Calibration& cal, std::uint32_t max_width);
  /// The frame's scanline (valid until the next call): tag = column, intensity = stripe peak, x +=
  /// travel_mm. max_value: the format's largest sample (the saturation level). Frames wider than
  /// max_width give an empty scanline.
  const Scanline& profile(const optics::Image& img, std::uint32_t sequence, std::uint64_t timestamp_ns, double travel_mm,
                          std::uint32_t max_value) noexcept;
  /// Where the frames' first pixel sits on the sensor (a crop, a region of interest): pixel (c, r)
  /// of a frame is the calibration's (c + x, r + y). Default (0, 0).
  void set_origin(std::uint32_t x, std::uint32_t y) noexcept {
    origin_x_ = x;
    origin_y_ = static_cast<double>(y);
  }
  void set_line_choice(const LineChoice& ch) noexcept { choice_ = ch; }
  const LineChoice& line_choice() const noexcept { return choice_; }
  const optics::LineStats& lines() const noexcept { return x_->stats(); }
  std::uint64_t triangulation_failed() const noexcept { return failed_; }
  std::uint64_t frames_refused() const noexcept { return refused_; }
  const Calibration& calibration() const noexcept { return cal_; }

 private:
  Calibration cal_;
  LineChoice choice_{};
  std::vector<unsigned char> mem_;
  optics::LineExtractor* x_ = nullptr;
  std::vector<optics::LinePoint> line_;
  std::vector<Point> pts_;
  Scanline l_{};
  std::uint64_t failed_ = 0, refused_ = 0;
  std::uint32_t origin_x_ = 0;
  double origin_y_ = 0.0;
};

}  // namespace seamstream::drivers
