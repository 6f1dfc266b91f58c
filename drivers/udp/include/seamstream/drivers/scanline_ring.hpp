// Fixed-capacity single-producer single-consumer ring of scanlines, so a receiving thread and
// the simplifying thread can run on separate cores. Memory is allocated once, at construction;
// push and pop never allocate and never block. A full ring refuses the scanline (counted by the
// caller): the receive path must never wait on the core.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>

#include "seamstream/core/types.hpp"

namespace seamstream::drivers {

class ScanlineRing {
 public:
  /// `slots` must be a power of two; each slot holds up to `max_points` points.
  ScanlineRing(std::size_t slots, std::size_t max_points)
      : slots_(slots), max_points_(max_points), headers_(new ScanlineHeader[slots]), counts_(new std::size_t[slots]),
        points_(new Point[slots * max_points]) {}

  /// Producer side. Copies the scanline in; false when the ring is full or the line too long.
  bool try_push(const Scanline& l) noexcept {
    if (l.count > max_points_) return false;
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= slots_) return false;
    const std::size_t i = head & (slots_ - 1);
    headers_[i] = l.header;
    counts_[i] = l.count;
    if (l.count) std::memcpy(points_.get() + i * max_points_, l.points, sizeof(Point) * l.count);
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side. A view of the oldest scanline, valid until pop(); false when empty.
  bool front(Scanline* out) const noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    const std::size_t i = tail & (slots_ - 1);
    out->header = headers_[i];
    out->points = points_.get() + i * max_points_;
    out->count = counts_[i];
    return true;
  }
  void pop() noexcept { tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release); }

  std::size_t size() const noexcept { return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire); }
  std::size_t capacity() const noexcept { return slots_; }

 private:
  const std::size_t slots_, max_points_;
  std::unique_ptr<ScanlineHeader[]> headers_;
  std::unique_ptr<std::size_t[]> counts_;
  std::unique_ptr<Point[]> points_;
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

}  // namespace seamstream::drivers
