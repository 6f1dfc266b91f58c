// Camera frames to scanlines. See frame_profiler.hpp.
#include "seamstream/drivers/frame_profiler.hpp"

#include "seamstream/core/arena.hpp"

namespace seamstream::drivers {

FrameProfiler::FrameProfiler(const Calibration& cal, std::uint32_t max_width)
    : cal_(cal), mem_(optics::FrameProfiler::required_bytes(max_width) + kArenaAlignment) {
  Status st;
  p_ = optics::FrameProfiler::create(cal.geometry, max_width, align_up(mem_.data(), kArenaAlignment), mem_.size() - kArenaAlignment,
                                     &st);
}

const Scanline& FrameProfiler::profile(const optics::Image& img, std::uint32_t sequence, std::uint64_t timestamp_ns,
                                       double travel_mm, std::uint32_t max_value) noexcept {
  if (p_) return p_->profile(img, sequence, timestamp_ns, travel_mm, max_value);
  ++refused_;
  empty_ = Scanline{};
  empty_.header.sequence = sequence;
  empty_.header.timestamp_ns = timestamp_ns;
  empty_.header.travel_mm = travel_mm;
  return empty_;
}

}  // namespace seamstream::drivers
