// Camera frames to scanlines, from a calibration file's contents: lib's optics::FrameProfiler and
// optics::FrameTravel (optics/frame_profiler.hpp) in memory of their own. Shared by
// `run --source frames:` and `v4l2:`, so both give the same scanlines for the same frames.
#pragma once

#include <cstdint>
#include <vector>

#include "seamstream/core/types.hpp"
#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/optics/frame_profiler.hpp"

namespace seamstream::drivers {

/// optics::FrameTravel from the calibration's step or speed.
class FrameTravel : public optics::FrameTravel {
 public:
  explicit FrameTravel(const Calibration& c) : optics::FrameTravel(c.travel_mm_per_frame, c.travel_speed_mm_s) {}
};

/// The extraction's method and gates a user chose (optics::LineChoice, optics::line_config()).
using LineChoice = optics::LineChoice;
using optics::line_config;

class FrameProfiler {
 public:
  FrameProfiler(const Calibration& cal, std::uint32_t max_width);
  /// optics::FrameProfiler::profile (an empty scanline, counted as refused, when max_width was 0).
  const Scanline& profile(const optics::Image& img, std::uint32_t sequence, std::uint64_t timestamp_ns, double travel_mm,
                          std::uint32_t max_value) noexcept;
  void set_origin(std::uint32_t x, std::uint32_t y) noexcept {
    if (p_) p_->set_origin(x, y);
  }
  void set_line_choice(const LineChoice& ch) noexcept {
    choice_ = ch;
    if (p_) p_->set_line_choice(ch);
  }
  const LineChoice& line_choice() const noexcept { return choice_; }
  const optics::LineStats& lines() const noexcept { return p_ ? p_->lines() : none_; }
  std::uint64_t triangulation_failed() const noexcept { return p_ ? p_->triangulation_failed() : 0; }
  std::uint64_t frames_refused() const noexcept { return p_ ? p_->frames_refused() : refused_; }
  const Calibration& calibration() const noexcept { return cal_; }

 private:
  Calibration cal_;
  LineChoice choice_{};
  std::vector<unsigned char> mem_;
  optics::FrameProfiler* p_ = nullptr;
  optics::LineStats none_{};
  Scanline empty_{};
  std::uint64_t refused_ = 0;
};

}  // namespace seamstream::drivers
