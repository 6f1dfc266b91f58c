#include "seamstream/drivers/frame_sink.hpp"

#include <cstring>

namespace seamstream::drivers {

namespace {
constexpr std::uint64_t kSecond = 1000000000ull;
}

void WindowLimiter::expire(std::uint64_t now) {
  while (count_ != 0) {
    const Entry& e = ring_[head_];
    if (now - e.t < kSecond) break;
    in_window_ -= e.bytes;
    head_ = (head_ + 1) % ring_.size();
    --count_;
  }
}

bool WindowLimiter::allows(std::uint64_t now, std::size_t bytes) {
  if (!enabled()) return true;
  expire(now);
  if (count_ == ring_.size()) return false;
  return static_cast<double>(in_window_ + bytes) <= budget_;
}

void WindowLimiter::sent(std::uint64_t now, std::size_t bytes) {
  expire(now);
  if (count_ < ring_.size()) {
    ring_[(head_ + count_) % ring_.size()] = Entry{now, bytes};
    ++count_;
  }
  in_window_ += bytes;
  if (in_window_ > peak_) peak_ = in_window_;
}

FrameSink::FrameSink(FrameTransport* t, std::size_t queue_frames, std::size_t max_frame_bytes, double budget)
    : t_(t), max_(max_frame_bytes), lim_(budget) {
  const std::size_t caps[2] = {kUrgentFrames, queue_frames ? queue_frames : 1};
  for (int i = 0; i < 2; ++i) {
    q_[i].cap = caps[i];
    q_[i].buf.resize(caps[i] * max_frame_bytes);
    q_[i].len.resize(caps[i]);
  }
}

void FrameSink::offer(const std::uint8_t* frame, std::size_t len, std::uint64_t now, bool urgent) {
  ++st_.frames_offered;
  if (len > max_) {
    ++st_.dropped;
    return;
  }
  Queue& q = q_[urgent ? 0 : 1];
  if (q.count == q.cap) {  // full: the oldest goes
    q.head = (q.head + 1) % q.cap;
    --q.count;
    ++st_.dropped;
  }
  const std::size_t i = (q.head + q.count) % q.cap;
  std::memcpy(q.buf.data() + i * max_, frame, len);
  q.len[i] = len;
  ++q.count;
  if (queued() > st_.queue_peak) st_.queue_peak = queued();
  pump(now);
}

void FrameSink::pump(std::uint64_t now) {
  t_->service();
  for (int k = 0; k < 2; ++k) {
    Queue& q = q_[k];
    while (q.count != 0) {
      const std::size_t n = q.len[q.head];
      if (!lim_.allows(now, n)) return;
      if (!t_->send(q.buf.data() + q.head * max_, n)) {
        ++st_.retried;
        return;
      }
      lim_.sent(now, n);
      ++st_.frames_sent;
      st_.urgent_sent += k == 0 ? 1u : 0u;
      st_.bytes_sent += n;
      q.head = (q.head + 1) % q.cap;
      --q.count;
    }
  }
}

}  // namespace seamstream::drivers
