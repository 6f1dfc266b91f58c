// Fixed-capacity ring of scanlines from one producer thread to one or two consumer threads, so a
// receiving thread and the stage thread (and, with a second reader, the seam's thread) can run on
// separate cores. Every reader sees every scanline, in order; a slot is reused only once every
// reader popped it. Memory is allocated and touched once, at construction (no page faults at the
// first pass); push and pop never allocate and never block. A full ring refuses the scanline
// (counted by the caller): the receive path must never wait on the core.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>

#include "seamstream/core/types.hpp"

namespace seamstream::drivers {

class ScanlineRing {
 public:
  static constexpr std::size_t kMaxReaders = 2;

  /// `slots` must be a power of two; each slot holds up to `max_points` points; `readers` is 1 or 2.
  ScanlineRing(std::size_t slots, std::size_t max_points, std::size_t readers = 1)
      : max_points_(max_points), mask_(slots - 1), readers_(std::clamp<std::size_t>(readers, 1, kMaxReaders)),
        slots_(new Slot[slots]), points_(new Point[slots * max_points]()) {
    for (std::size_t i = 0; i < slots; ++i) slots_[i].points = points_.get() + i * max_points;
  }

  /// Producer side. Copies the scanline in; false when the ring is full (for the slowest reader)
  /// or the line too long.
  bool try_push(const Scanline& l) noexcept {
    if (l.count > max_points_) return false;
    const std::uint64_t w = write_.v.load(std::memory_order_relaxed);
    if (w - slowest() > mask_) return false;
    Slot& s = slots_[w & mask_];
    s.header = l.header;
    s.count = l.count;
    if (l.count) std::memcpy(s.points, l.points, sizeof(Point) * l.count);
    write_.v.store(w + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side (reader 0 or 1). A view of the oldest scanline that reader has not popped,
  /// valid until its pop(); false when it has seen everything pushed.
  bool front(Scanline* out, std::size_t reader = 0) const noexcept {
    const std::uint64_t r = read_[reader].v.load(std::memory_order_relaxed);
    if (r == write_.v.load(std::memory_order_acquire)) return false;
    const Slot& s = slots_[r & mask_];
    out->header = s.header;
    out->points = s.points;
    out->count = s.count;
    return true;
  }
  void pop(std::size_t reader = 0) noexcept {
    const std::uint64_t r = read_[reader].v.load(std::memory_order_relaxed);
    if (r != write_.v.load(std::memory_order_acquire)) read_[reader].v.store(r + 1, std::memory_order_release);
  }

  /// Scanlines held (pushed and not yet popped by every reader).
  std::size_t size() const noexcept {
    return static_cast<std::size_t>(write_.v.load(std::memory_order_acquire) - slowest());
  }
  /// Scanlines pushed that `reader` has not popped yet.
  std::size_t pending(std::size_t reader) const noexcept {
    return static_cast<std::size_t>(write_.v.load(std::memory_order_acquire) - read_[reader].v.load(std::memory_order_relaxed));
  }
  /// The reader furthest behind (0 with one reader): whom a full ring waits for.
  std::size_t slowest_reader() const noexcept {
    return readers_ > 1 && read_[1].v.load(std::memory_order_acquire) < read_[0].v.load(std::memory_order_acquire) ? 1 : 0;
  }
  std::size_t capacity() const noexcept { return mask_ + 1; }
  std::size_t readers() const noexcept { return readers_; }

 private:
  struct Slot {
    ScanlineHeader header;
    std::size_t count = 0;
    Point* points = nullptr;  // this slot's max_points points, fixed at construction
  };
  struct alignas(64) Index {
    std::atomic<std::uint64_t> v{0};  // scanlines pushed or popped so far (never wraps in practice)
  };
  std::uint64_t slowest() const noexcept {
    std::uint64_t r = read_[0].v.load(std::memory_order_acquire);
    for (std::size_t i = 1; i < readers_; ++i) r = std::min(r, read_[i].v.load(std::memory_order_acquire));
    return r;
  }
  const std::size_t max_points_;
  const std::size_t mask_;
  const std::size_t readers_;
  std::unique_ptr<Slot[]> slots_;
  std::unique_ptr<Point[]> points_;
  Index write_;
  Index read_[kMaxReaders];
};

}  // namespace seamstream::drivers
