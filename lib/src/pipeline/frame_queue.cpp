// The robot link's frame queue, budget and transport hand-off (pipeline/frame_queue.hpp).
#include "seamstream/pipeline/frame_queue.hpp"

#include <cstring>
#include <new>

#include "seamstream/core/arena.hpp"

namespace seamstream::pipeline {

namespace {
constexpr std::uint64_t kSecond = 1000000000ull;

struct Layout {
  void* self;
  WindowLimiter::Entry* window;
  FrameQueue::Frame* slots[2];
  std::uint8_t* bytes[2];
  std::size_t total;
};
Layout lay(void* base, const std::size_t caps[2], std::size_t max_frame_bytes) noexcept {
  ArenaLayout a(base);
  Layout l{};
  l.self = a.take<FrameQueue>(1);
  l.window = a.take<WindowLimiter::Entry>(WindowLimiter::kEntries);
  for (int i = 0; i < 2; ++i) {
    l.slots[i] = a.take<FrameQueue::Frame>(caps[i]);
    l.bytes[i] = a.take<std::uint8_t>(caps[i] * max_frame_bytes);
  }
  l.total = a.bytes();
  return l;
}
}  // namespace

void WindowLimiter::expire(std::uint64_t now) noexcept {
  for (const Entry* e = sent_.peek(); e != nullptr && now - e->t >= kSecond; e = sent_.peek()) {
    in_window_ -= e->bytes;
    (void)sent_.pop();
  }
}

bool WindowLimiter::allows(std::uint64_t now, std::size_t bytes) noexcept {
  if (!enabled()) return true;
  expire(now);
  if (sent_.full()) return false;
  return static_cast<double>(in_window_ + bytes) <= budget_;
}

void WindowLimiter::sent(std::uint64_t now, std::size_t bytes) noexcept {
  expire(now);
  (void)sent_.push(Entry{now, bytes});  // allows() refused a send with the ring full
  in_window_ += bytes;
  if (in_window_ > peak_) peak_ = in_window_;
}

std::size_t FrameQueue::required_bytes(std::size_t queue_frames, std::size_t max_frame_bytes) noexcept {
  if (max_frame_bytes == 0) return 0;
  const std::size_t caps[2] = {kUrgentFrames, queue_frames ? queue_frames : 1};
  return lay(nullptr, caps, max_frame_bytes).total;
}

FrameQueue* FrameQueue::create(FrameTransport* t, std::size_t queue_frames, std::size_t max_frame_bytes, double budget,
                               void* arena, std::size_t bytes, Status* status) noexcept {
  Status dummy;
  Status& st = status ? *status : dummy;
  const std::size_t need = required_bytes(queue_frames, max_frame_bytes);
  if (t == nullptr || arena == nullptr || need == 0) return st = Status::kBadArgument, nullptr;
  if (!arena_aligned(arena)) return st = Status::kMisaligned, nullptr;
  if (bytes < need) return st = Status::kBufferTooSmall, nullptr;
  const std::size_t caps[2] = {kUrgentFrames, queue_frames ? queue_frames : 1};
  const Layout l = lay(arena, caps, max_frame_bytes);
  auto* q = new (l.self) FrameQueue();
  q->t_ = t;
  q->max_ = max_frame_bytes;
  q->lim_.init(budget, l.window);
  for (int i = 0; i < 2; ++i) {
    Frame* slots = l.slots[i];
    for (std::size_t k = 0; k < caps[i]; ++k) slots[k] = Frame{l.bytes[i] + k * max_frame_bytes, 0};
    q->q_[i].reset(slots, caps[i]);
  }
  st = Status::kOk;
  return q;
}

void FrameQueue::offer(const std::uint8_t* frame, std::size_t len, std::uint64_t now, bool urgent) noexcept {
  ++st_.frames_offered;
  if (len > max_) {
    ++st_.dropped;
    return;
  }
  Ring<Frame>& q = q_[urgent ? 0 : 1];
  if (q.full()) {  // full: the oldest goes
    (void)q.pop();
    ++st_.dropped;
  }
  Frame* f = q.push_slot();
  if (f == nullptr) return;  // never: a slot was just freed
  std::memcpy(f->bytes, frame, len);
  f->len = len;
  q.commit();
  if (queued() > st_.queue_peak) st_.queue_peak = queued();
  pump(now);
}

void FrameQueue::pump(std::uint64_t now) noexcept {
  t_->service();
  for (int k = 0; k < 2; ++k) {
    Ring<Frame>& q = q_[k];
    for (const Frame* f = q.peek(); f != nullptr; f = q.peek()) {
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
      (void)q.pop();
    }
  }
}

}  // namespace seamstream::pipeline
