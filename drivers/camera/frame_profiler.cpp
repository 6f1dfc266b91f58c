// Camera frames to scanlines. See frame_profiler.hpp.
#include "seamstream/drivers/frame_profiler.hpp"

#include <algorithm>

#include "seamstream/core/arena.hpp"

namespace seamstream::drivers {

optics::LineConfig line_config(const LineChoice& ch, std::uint32_t max_value) noexcept {
  optics::LineConfig lc = optics::line_config_for(max_value);
  lc.method = ch.method;
  if (ch.min_peak != 0) lc.min_peak = static_cast<std::uint16_t>(ch.min_peak < 65535u ? ch.min_peak : 65535u);
  if (ch.k_sigma >= 0.0f) lc.k_sigma = ch.k_sigma;
  if (ch.cog_threshold >= 0.0f) lc.cog_threshold = ch.cog_threshold;
  return lc;
}

FrameProfiler::FrameProfiler(const Calibration& cal, std::uint32_t max_width)
    : cal_(cal), mem_(optics::LineExtractor::required_bytes(max_width) + kArenaAlignment), line_(max_width), pts_(max_width) {
  x_ = optics::LineExtractor::create(max_width, align_up(mem_.data(), kArenaAlignment), mem_.size() - kArenaAlignment);
}

const Scanline& FrameProfiler::profile(const optics::Image& img, std::uint32_t sequence, std::uint64_t timestamp_ns,
                                       double travel_mm, std::uint32_t max_value) noexcept {
  const optics::LineConfig lc = line_config(choice_, max_value);
  std::size_t n = 0;
  if (x_ != nullptr && x_->extract(img, lc, line_.data())) {
    for (std::uint32_t c = 0; c < img.width; ++c) {
      if (!line_[c].valid) continue;
      Point p;
      const std::uint32_t col = c + origin_x_;  // the sensor's column: the calibration's pixel frame
      if (!cal_.geometry.triangulate(static_cast<double>(col), static_cast<double>(line_[c].row) + origin_y_, &p)) {
        ++failed_;
        continue;
      }
      p.x_mm = static_cast<float>(static_cast<double>(p.x_mm) + travel_mm);
      p.intensity = static_cast<float>(line_[c].peak);
      p.tag = col;
      pts_[n++] = p;
    }
  } else {
    ++refused_;
  }
  l_ = Scanline{};
  l_.header.sequence = sequence;
  l_.header.timestamp_ns = timestamp_ns;
  l_.header.travel_mm = travel_mm;
  l_.points = pts_.data();
  l_.count = n;
  return l_;
}

}  // namespace seamstream::drivers
