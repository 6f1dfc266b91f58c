#include "seamstream/drivers/frame_sink.hpp"

#include <cstring>

namespace seamstream::drivers {

namespace {
constexpr std::uint64_t kSecond = 1000000000ull;
}

void WindowLimiter::expire(std::uint64_t now) {
  for (const Entry* e = sent_.peek(); e != nullptr && now - e->t >= kSecond; e = sent_.peek()) {
    in_window_ -= e->bytes;
    (void)sent_.pop();
  }
}

bool WindowLimiter::allows(std::uint64_t now, std::size_t bytes) {
  if (!enabled()) return true;
  expire(now);
  if (sent_.full()) return false;
  return static_cast<double>(in_window_ + bytes) <= budget_;
}

void WindowLimiter::sent(std::uint64_t now, std::size_t bytes) {
  expire(now);
  (void)sent_.push(Entry{now, bytes});  // allows() refused a send with the ring full
  in_window_ += bytes;
  if (in_window_ > peak_) peak_ = in_window_;
}

FrameSink::FrameSink(FrameTransport* t, std::size_t queue_frames, std::size_t max_frame_bytes, double budget)
    : t_(t), max_(max_frame_bytes), lim_(budget) {
  const std::size_t caps[2] = {kUrgentFrames, queue_frames ? queue_frames : 1};
  for (int i = 0; i < 2; ++i) {
    Queue& q = q_[i];
    q.buf.resize(caps[i] * max_frame_bytes);
    q.slots.resize(caps[i]);
    for (std::size_t k = 0; k < caps[i]; ++k) q.slots[k].bytes = q.buf.data() + k * max_frame_bytes;
    q.frames.reset(q.slots.data(), caps[i]);
  }
}

void FrameSink::offer(const std::uint8_t* frame, std::size_t len, std::uint64_t now, bool urgent) {
  ++st_.frames_offered;
  if (len > max_) {
    ++st_.dropped;
    return;
  }
  Queue& q = q_[urgent ? 0 : 1];
  if (q.frames.full()) {  // full: the oldest goes
    (void)q.frames.pop();
    ++st_.dropped;
  }
  Frame* f = q.frames.push_slot();
  std::memcpy(f->bytes, frame, len);
  f->len = len;
  q.frames.commit();
  if (queued() > st_.queue_peak) st_.queue_peak = queued();
  pump(now);
}

void FrameSink::pump(std::uint64_t now) {
  t_->service();
  for (int k = 0; k < 2; ++k) {
    Queue& q = q_[k];
    for (const Frame* f = q.frames.peek(); f != nullptr; f = q.frames.peek()) {
      const std::size_t n = f->len;
      if (!lim_.allows(now, n)) return;
      if (!t_->send(f->bytes, n)) {
        ++st_.retried;
        return;
      }
      lim_.sent(now, n);
      ++st_.frames_sent;
      st_.urgent_sent += k == 0 ? 1u : 0u;
      st_.bytes_sent += n;
      (void)q.frames.pop();
    }
  }
}

}  // namespace seamstream::drivers
