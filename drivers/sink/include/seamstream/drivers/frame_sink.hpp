// The robot link's frame queue, budget and transport interface: lib's (pipeline/frame_queue.hpp)
// in memory of their own, for the host's sinks (UDP, ISO-TP on CAN).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/pipeline/frame_queue.hpp"

namespace seamstream::drivers {

using pipeline::FrameTransport;
using pipeline::SinkStats;

/// pipeline::WindowLimiter with its window's memory.
class WindowLimiter : public pipeline::WindowLimiter {
 public:
  explicit WindowLimiter(double budget_bytes_per_s = 0) : mem_(kEntries) { init(budget_bytes_per_s, mem_.data()); }

 private:
  std::vector<Entry> mem_;
};

/// pipeline::FrameQueue with its memory.
class FrameSink {
 public:
  static constexpr std::size_t kUrgentFrames = pipeline::FrameQueue::kUrgentFrames;
  FrameSink(FrameTransport* t, std::size_t queue_frames, std::size_t max_frame_bytes, double budget_bytes_per_s = 0)
      : mem_(pipeline::FrameQueue::required_bytes(queue_frames, max_frame_bytes) + kArenaAlignment) {
    Status st;
    q_ = pipeline::FrameQueue::create(t, queue_frames, max_frame_bytes, budget_bytes_per_s, align_up(mem_.data(), kArenaAlignment),
                                      mem_.size() - kArenaAlignment, &st);
  }
  /// pipeline::FrameQueue::offer; a sink that could not be made (no transport, max_frame_bytes 0)
  /// counts every frame as dropped.
  void offer(const std::uint8_t* frame, std::size_t len, std::uint64_t now_ns, bool urgent = false) {
    if (q_) return q_->offer(frame, len, now_ns, urgent);
    ++none_.frames_offered;
    ++none_.dropped;
  }
  void pump(std::uint64_t now_ns) {
    if (q_) q_->pump(now_ns);
  }
  std::size_t queued() const { return q_ ? q_->queued() : 0; }
  const SinkStats& stats() const { return q_ ? q_->stats() : none_; }
  const pipeline::WindowLimiter& limiter() const { return q_ ? q_->limiter() : no_limit_; }

 private:
  std::vector<unsigned char> mem_;
  pipeline::FrameQueue* q_ = nullptr;
  SinkStats none_;
  pipeline::WindowLimiter no_limit_;
};

}  // namespace seamstream::drivers
