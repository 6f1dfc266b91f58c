// A one-producer, one-consumer channel of records, each carrying a run of points, over storage the
// caller gives: the hand-over between two threads (or two cores) of the split simplifier. The
// records go through a Ring<Rec, ring::Spsc>; their points through a circular pool of points whose
// positions run over [0, 2 * capacity) as the ring's indices do, so full and empty differ and free
// room is one subtraction, in 32 bits: every atomic shared between the two sides is 32 bits wide
// (the ring's size_t indices are 32 bits on a 32-bit target), lock-free on a Cortex-M7 without
// libatomic (a 64-bit atomic there is a libatomic call). A run never wraps around the pool's end:
// when it would, the producer skips the tail (counted as used until the consumer passes it), so the
// consumer always reads one contiguous array.
//
// Ordering: the producer writes the points, then commits the record (release); the consumer sees
// the record (acquire) and so its points; after consuming it publishes how far the pool is free
// (release) and pops the record, so the producer reuses a point only after the consumer is done.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "seamstream/core/ring.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream {

/// Rec must have the fields `std::uint32_t start` and `std::uint32_t count` (set by the channel).
/// The pool holds at most 2^30 points.
template <class Rec>
class PointChannel {
  static_assert(std::atomic<std::uint32_t>::is_always_lock_free, "the channel needs lock-free 32-bit atomics");

 public:
  static constexpr std::size_t kMaxPoints = std::size_t{1} << 30;

  PointChannel() = default;
  PointChannel(const PointChannel&) = delete;
  PointChannel& operator=(const PointChannel&) = delete;

  /// Takes storage for `records` records and `points` points; empties the channel. Not concurrent
  /// with anything.
  void reset(Rec* recs, std::size_t records, Point* pool, std::size_t points) noexcept {
    recs_.reset(recs, records);
    pool_ = pool;
    cap_ = pool != nullptr && points <= kMaxPoints ? static_cast<std::uint32_t>(points) : 0;
    write_ = 0;
    slot_ = nullptr;
    read_.store(0, std::memory_order_relaxed);
  }
  std::size_t point_capacity() const noexcept { return cap_; }

  // ---- producer ----
  /// Room for a record with `n` points: where to write them (non-null even for n == 0), or null
  /// when the records or the pool are full (or n exceeds the pool). O(1).
  Point* reserve(std::size_t n) noexcept {
    slot_ = n > cap_ ? nullptr : recs_.push_slot();
    if (slot_ == nullptr) return nullptr;
    const std::uint32_t used = distance(read_.load(std::memory_order_acquire), write_);
    const std::uint32_t pos = slot(write_);
    const std::uint32_t skip = pos + n > cap_ ? cap_ - pos : 0;
    // Empty, any run up to the pool fits from the front (the skipped tail counts as used until the
    // consumer passes the run, so the next reserve waits for that).
    if (used + skip + n > cap_ && used != 0) {
      slot_ = nullptr;
      return nullptr;
    }
    start_ = advance(write_, skip);
    return cap_ ? pool_ + (skip ? 0 : pos) : empty_;
  }
  /// Publishes `r` with the `n` points written where reserve(n) said (the same n; nothing without
  /// a successful reserve). O(1).
  void commit(Rec r, std::size_t n) noexcept {
    if (slot_ == nullptr) return;
    r.start = start_;
    r.count = static_cast<std::uint32_t>(n);
    *slot_ = r;
    slot_ = nullptr;
    write_ = advance(start_, static_cast<std::uint32_t>(n));
    recs_.commit();
  }

  // ---- consumer ----
  /// The oldest record and its points (*pts), or null when none is published. O(1).
  const Rec* peek(const Point** pts) noexcept {
    const Rec* r = recs_.peek();
    if (r != nullptr) *pts = cap_ ? pool_ + slot(r->start) : empty_;
    return r;
  }
  /// Frees the oldest record and its points. O(1).
  void pop() noexcept {
    const Rec* r = recs_.peek();
    if (r == nullptr) return;
    read_.store(advance(r->start, r->count), std::memory_order_release);
    (void)recs_.pop();
  }

 private:
  // Positions in [0, 2 * cap_) (the ring's scheme): slot, step and distance without a division.
  std::uint32_t slot(std::uint32_t i) const noexcept { return i < cap_ ? i : i - cap_; }
  std::uint32_t advance(std::uint32_t i, std::uint32_t n) const noexcept {
    const std::uint32_t j = i + n;
    return j >= 2 * cap_ ? j - 2 * cap_ : j;
  }
  std::uint32_t distance(std::uint32_t r, std::uint32_t w) const noexcept { return w >= r ? w - r : w + 2 * cap_ - r; }

  Ring<Rec, ring::Spsc> recs_;
  Point* pool_ = nullptr;
  std::uint32_t cap_ = 0;
  Point empty_[1] = {};
  std::uint32_t write_ = 0;  // producer's: the position after the last committed run
  std::uint32_t start_ = 0;  // producer's: where the reserved run begins
  Rec* slot_ = nullptr;      // producer's: the record reserve() found room for
  alignas(64) std::atomic<std::uint32_t> read_{0};  // consumer's: every position before it is free
};

}  // namespace seamstream
