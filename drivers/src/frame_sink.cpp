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
    : t_(t), cap_(queue_frames ? queue_frames : 1), max_(max_frame_bytes), buf_(cap_ * max_frame_bytes), len_(cap_), lim_(budget) {}

void FrameSink::offer(const std::uint8_t* frame, std::size_t len, std::uint64_t now) {
  ++st_.frames_offered;
  if (len > max_) {
    ++st_.dropped;
    return;
  }
  if (count_ == cap_) {  // full: the oldest goes
    head_ = (head_ + 1) % cap_;
    --count_;
    ++st_.dropped;
  }
  const std::size_t i = (head_ + count_) % cap_;
  std::memcpy(buf_.data() + i * max_, frame, len);
  len_[i] = len;
  ++count_;
  if (count_ > st_.queue_peak) st_.queue_peak = count_;
  pump(now);
}

void FrameSink::pump(std::uint64_t now) {
  t_->service();
  while (count_ != 0) {
    const std::size_t n = len_[head_];
    if (!lim_.allows(now, n)) return;
    if (!t_->send(buf_.data() + head_ * max_, n)) {
      ++st_.retried;
      return;
    }
    lim_.sent(now, n);
    ++st_.frames_sent;
    st_.bytes_sent += n;
    head_ = (head_ + 1) % cap_;
    --count_;
  }
}

}  // namespace seamstream::drivers
