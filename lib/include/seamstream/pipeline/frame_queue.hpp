// Sending the robot-link frames without ever blocking the pipeline: a bounded queue of frames (when
// it is full the oldest frame is dropped and counted), an urgent lane that goes first (seam frames,
// heartbeats), an optional link budget (never more than budget bytes in any one-second window), and
// a transport that either takes a frame now or says it is busy. Memory from the caller's arena.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/ring.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::pipeline {

/// Sliding one-second window of bytes sent, in the caller's clock (ns), over kEntries sends.
class WindowLimiter {
 public:
  struct Entry {
    std::uint64_t t;
    std::size_t bytes;
  };
  static constexpr std::size_t kEntries = 65536;
  static constexpr std::size_t required_bytes() noexcept { return Ring<Entry>::required_bytes(kEntries); }
  WindowLimiter() = default;
  /// `mem`: kEntries entries (required_bytes()). budget 0: no budget (the window is still measured).
  void init(double budget_bytes_per_s, Entry* mem) noexcept {
    budget_ = budget_bytes_per_s;
    sent_.reset(mem, mem ? kEntries : 0);
    in_window_ = peak_ = 0;
  }
  bool enabled() const noexcept { return budget_ > 0; }
  /// Whether `bytes` more may go at `now_ns` without the last second exceeding the budget.
  bool allows(std::uint64_t now_ns, std::size_t bytes) noexcept;
  void sent(std::uint64_t now_ns, std::size_t bytes) noexcept;
  /// Largest number of bytes seen in any one-second window so far.
  std::uint64_t peak_window_bytes() const noexcept { return peak_; }
  double budget() const noexcept { return budget_; }

 private:
  void expire(std::uint64_t now_ns) noexcept;
  double budget_ = 0;
  Ring<Entry> sent_;  // what went in the last second, oldest first
  std::uint64_t in_window_ = 0, peak_ = 0;
};

/// A transport: returns true when it took the frame, false when busy (retry later).
class FrameTransport {
 public:
  virtual ~FrameTransport() = default;
  virtual bool send(const std::uint8_t* frame, std::size_t len) = 0;
  /// Lets a stateful transport (ISO-TP) read its peer's frames and move on; called by pump().
  virtual void service() {}
};

struct SinkStats {
  std::uint64_t frames_offered = 0, frames_sent = 0, bytes_sent = 0;
  std::uint64_t dropped = 0;   ///< oldest frames dropped from a full queue (or frames over max_frame_bytes)
  std::uint64_t retried = 0;   ///< sends the transport refused and the queue kept for later
  std::uint64_t queue_peak = 0;
  std::uint64_t urgent_sent = 0;   ///< of frames_sent, urgent ones
};

class FrameQueue {
 public:
  /// Urgent frames wait in a queue of their own, this long.
  static constexpr std::size_t kUrgentFrames = 32;
  /// Bytes create() needs; 0 when max_frame_bytes is 0.
  [[nodiscard]] static std::size_t required_bytes(std::size_t queue_frames, std::size_t max_frame_bytes) noexcept;
  /// The queue in `arena` (kArenaAlignment-aligned, required_bytes() long); queue_frames 0 is taken
  /// as 1. Null with *status when not.
  [[nodiscard]] static FrameQueue* create(FrameTransport* t, std::size_t queue_frames, std::size_t max_frame_bytes,
                                          double budget_bytes_per_s, void* arena, std::size_t bytes, Status* status) noexcept;
  /// Queues a frame (dropping the oldest of its queue when full) and pumps. Never blocks. Urgent
  /// frames (seam frames, heartbeats) go before every queued ordinary one: under a tight budget
  /// the cloud waits, the seam does not (the receiver's window accepts the overtaken frames).
  void offer(const std::uint8_t* frame, std::size_t len, std::uint64_t now_ns, bool urgent = false) noexcept;
  /// Sends what the budget and the transport allow now.
  void pump(std::uint64_t now_ns) noexcept;
  std::size_t queued() const noexcept { return q_[0].size() + q_[1].size(); }
  const SinkStats& stats() const noexcept { return st_; }
  const WindowLimiter& limiter() const noexcept { return lim_; }

  /// A queue slot: its max_frame_bytes, fixed at create, and the frame's length.
  struct Frame {
    std::uint8_t* bytes;
    std::size_t len;
  };

 private:
  FrameQueue() = default;
  FrameTransport* t_ = nullptr;
  std::size_t max_ = 0;
  Ring<Frame> q_[2];  // 0: urgent, 1: ordinary
  WindowLimiter lim_;
  SinkStats st_;
};

}  // namespace seamstream::pipeline
