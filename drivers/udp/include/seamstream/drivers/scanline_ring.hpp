// Fixed-capacity single-producer single-consumer ring of scanlines, so a receiving thread and
// the simplifying thread can run on separate cores. Memory is allocated once, at construction;
// push and pop never allocate and never block. A full ring refuses the scanline (counted by the
// caller): the receive path must never wait on the core.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>

#include "seamstream/core/ring.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::drivers {

class ScanlineRing {
 public:
  /// `slots` must be a power of two; each slot holds up to `max_points` points.
  ScanlineRing(std::size_t slots, std::size_t max_points)
      : max_points_(max_points), slots_(new Slot[slots]), points_(new Point[slots * max_points]) {
    for (std::size_t i = 0; i < slots; ++i) slots_[i].points = points_.get() + i * max_points;
    ring_.reset(slots_.get(), slots);
  }

  /// Producer side. Copies the scanline in; false when the ring is full or the line too long.
  bool try_push(const Scanline& l) noexcept {
    if (l.count > max_points_) return false;
    Slot* s = ring_.push_slot();
    if (s == nullptr) return false;
    s->header = l.header;
    s->count = l.count;
    if (l.count) std::memcpy(s->points, l.points, sizeof(Point) * l.count);
    ring_.commit();
    return true;
  }

  /// Consumer side. A view of the oldest scanline, valid until pop(); false when empty.
  bool front(Scanline* out) const noexcept {
    const Slot* s = ring_.peek();
    if (s == nullptr) return false;
    out->header = s->header;
    out->points = s->points;
    out->count = s->count;
    return true;
  }
  void pop() noexcept { (void)ring_.pop(); }

  std::size_t size() const noexcept { return ring_.size(); }
  std::size_t capacity() const noexcept { return ring_.capacity(); }

 private:
  struct Slot {
    ScanlineHeader header;
    std::size_t count = 0;
    Point* points = nullptr;  // this slot's max_points points, fixed at construction
  };
  const std::size_t max_points_;
  std::unique_ptr<Slot[]> slots_;
  std::unique_ptr<Point[]> points_;
  Ring<Slot, ring::Spsc> ring_;
};

}  // namespace seamstream::drivers
