// Sending reduced-cloud frames without ever blocking the pipeline: a bounded queue of frames
// (memory fixed at construction; when it is full the oldest frame is dropped and counted), an
// optional link budget (never more than budget bytes in any one-second window), and a
// transport that either takes a frame now or says it is busy.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "seamstream/core/ring.hpp"

namespace seamstream::drivers {

/// Sliding one-second window of bytes sent, in the caller's clock (ns).
class WindowLimiter {
 public:
  explicit WindowLimiter(double budget_bytes_per_s = 0) : budget_(budget_bytes_per_s) {}
  bool enabled() const { return budget_ > 0; }
  /// Whether `bytes` more may go at `now_ns` without the last second exceeding the budget.
  bool allows(std::uint64_t now_ns, std::size_t bytes);
  void sent(std::uint64_t now_ns, std::size_t bytes);
  /// Largest number of bytes seen in any one-second window so far.
  std::uint64_t peak_window_bytes() const { return peak_; }
  double budget() const { return budget_; }

 private:
  void expire(std::uint64_t now_ns);
  double budget_;
  struct Entry {
    std::uint64_t t;
    std::size_t bytes;
  };
  std::vector<Entry> mem_ = std::vector<Entry>(65536);
  Ring<Entry> sent_{mem_.data(), mem_.size()};  // what went in the last second, oldest first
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
  std::uint64_t dropped = 0;   ///< oldest frames dropped from a full queue
  std::uint64_t retried = 0;   ///< sends the transport refused and the queue kept for later
  std::uint64_t queue_peak = 0;
  std::uint64_t urgent_sent = 0;   ///< of frames_sent, urgent ones
};

class FrameSink {
 public:
  /// Urgent frames wait in a queue of their own, this long.
  static constexpr std::size_t kUrgentFrames = 32;
  FrameSink(FrameTransport* t, std::size_t queue_frames, std::size_t max_frame_bytes, double budget_bytes_per_s = 0);
  /// Queues a frame (dropping the oldest of its queue when full) and pumps. Never blocks. Urgent
  /// frames (seam frames, heartbeats) go before every queued ordinary one: under a tight budget
  /// the cloud waits, the seam does not (the receiver's window accepts the overtaken frames).
  void offer(const std::uint8_t* frame, std::size_t len, std::uint64_t now_ns, bool urgent = false);
  /// Sends what the budget and the transport allow now.
  void pump(std::uint64_t now_ns);
  std::size_t queued() const { return q_[0].frames.size() + q_[1].frames.size(); }
  const SinkStats& stats() const { return st_; }
  const WindowLimiter& limiter() const { return lim_; }

 private:
  struct Frame {
    std::uint8_t* bytes = nullptr;  // this slot's max_frame_bytes, fixed at construction
    std::size_t len = 0;
  };
  struct Queue {
    std::vector<std::uint8_t> buf;
    std::vector<Frame> slots;
    Ring<Frame> frames;
  };
  FrameTransport* t_;
  std::size_t max_;
  Queue q_[2];  // 0: urgent, 1: ordinary
  WindowLimiter lim_;
  SinkStats st_;
};

}  // namespace seamstream::drivers
