// One fixed-capacity ring (FIFO) over storage the caller gives, for every queue of the library and
// its drivers (the ETL style: no allocation, no construction of the elements; a slot is assigned
// on push and left as it is on pop, so slots may carry fixed per-slot state such as a pointer into
// a byte pool).
//
// Two policies:
//   ring::SingleThread  plain indices; every operation, including the ones that touch both ends
//                 (push_overwrite, at, truncate), from one thread. What bare metal uses.
//   ring::Spsc          one producer thread (push, push_slot + commit) and one consumer thread (peek,
//                 pop); indices are atomics published with release and read with acquire, so a
//                 slot's contents written before commit are seen by the consumer after it sees
//                 the slot, and a slot is reused only after the consumer popped it.
//
// Indices run over [0, 2 * capacity): full and empty differ without a spare slot and without a
// division, for any capacity (not only powers of two), and they never overflow.
#pragma once

#include <atomic>
#include <cstddef>

namespace seamstream {

namespace ring {

/// One thread owns the ring.
struct SingleThread {
  static constexpr bool kConcurrent = false;
  using Index = std::size_t;
  static std::size_t acquire(const Index& i) noexcept { return i; }
  static std::size_t relaxed(const Index& i) noexcept { return i; }
  static void release(Index& i, std::size_t v) noexcept { i = v; }
};

/// One producer thread, one consumer thread.
struct Spsc {
  static constexpr bool kConcurrent = true;
  using Index = std::atomic<std::size_t>;
  static std::size_t acquire(const Index& i) noexcept { return i.load(std::memory_order_acquire); }
  static std::size_t relaxed(const Index& i) noexcept { return i.load(std::memory_order_relaxed); }
  static void release(Index& i, std::size_t v) noexcept { i.store(v, std::memory_order_release); }
};

}  // namespace ring

template <class T, class Policy = ring::SingleThread>
class Ring {
 public:
  Ring() = default;
  Ring(T* storage, std::size_t capacity) noexcept { reset(storage, capacity); }
  Ring(const Ring&) = delete;
  Ring& operator=(const Ring&) = delete;

  /// Bytes of storage a ring of `capacity` elements needs (the caller's arena gives them).
  static constexpr std::size_t required_bytes(std::size_t capacity) noexcept { return capacity * sizeof(T); }

  /// Takes `storage` (capacity elements, or nullptr with capacity 0) and empties the ring. Not
  /// concurrent with anything.
  void reset(T* storage, std::size_t capacity) noexcept {
    data_ = storage;
    cap_ = storage != nullptr ? capacity : 0;
    clear();
  }
  /// Empties the ring. Not concurrent with anything.
  void clear() noexcept {
    Policy::release(read_, 0);
    Policy::release(write_, 0);
  }

  std::size_t capacity() const noexcept { return cap_; }
  std::size_t size() const noexcept { return distance(Policy::acquire(read_), Policy::acquire(write_)); }
  bool empty() const noexcept { return size() == 0; }
  bool full() const noexcept { return size() == cap_; }

  // ---- producer ----
  /// Copies `v` in; false (nothing changed) when the ring is full.
  bool push(const T& v) noexcept {
    T* s = push_slot();
    if (s == nullptr) return false;
    *s = v;
    commit();
    return true;
  }
  /// The slot the next push fills, to be written in place and published with commit(); nullptr
  /// when full.
  T* push_slot() noexcept {
    const std::size_t w = Policy::relaxed(write_);
    if (distance(Policy::acquire(read_), w) == cap_) return nullptr;
    return &data_[slot(w)];
  }
  /// Publishes the slot push_slot() gave.
  void commit() noexcept { Policy::release(write_, next(Policy::relaxed(write_))); }

  // ---- consumer ----
  /// The oldest element, valid until pop(); nullptr when empty.
  T* peek() noexcept {
    const std::size_t r = Policy::relaxed(read_);
    return r == Policy::acquire(write_) ? nullptr : &data_[slot(r)];
  }
  const T* peek() const noexcept { return const_cast<Ring*>(this)->peek(); }
  /// Drops the oldest element; false when empty.
  bool pop() noexcept {
    const std::size_t r = Policy::relaxed(read_);
    if (r == Policy::acquire(write_)) return false;
    Policy::release(read_, next(r));
    return true;
  }
  /// Copies the oldest element out and drops it; false when empty.
  bool pop(T* out) noexcept {
    const T* p = peek();
    if (p == nullptr) return false;
    *out = *p;
    return pop();
  }

  // ---- single-thread only ----
  /// Pushes `v`, dropping the oldest element first when the ring is full (the drop-oldest queue).
  /// Returns true when an element was dropped. A ring of capacity 0 takes nothing (and says
  /// nothing was dropped: the caller counts refusals by capacity()).
  bool push_overwrite(const T& v) noexcept
    requires(!Policy::kConcurrent)
  {
    if (cap_ == 0) return false;
    const bool dropped = full();
    if (dropped) (void)pop();
    (void)push(v);
    return dropped;
  }
  /// The i-th element from the oldest (i < size()).
  T& at(std::size_t i) noexcept
    requires(!Policy::kConcurrent)
  {
    // NOLINTNEXTLINE(clang-analyzer-core.uninitialized.UndefReturn): i < size() is the precondition, and size() is 0 without storage
    return data_[slot(advance(read_, i))];
  }
  const T& at(std::size_t i) const noexcept
    requires(!Policy::kConcurrent)
  {
    return data_[slot(advance(read_, i))];
  }
  /// Keeps the oldest n elements (n <= size()), dropping the newer ones.
  void truncate(std::size_t n) noexcept
    requires(!Policy::kConcurrent)
  {
    if (n < size()) write_ = advance(read_, n);
  }

 private:
  std::size_t slot(std::size_t i) const noexcept { return i < cap_ ? i : i - cap_; }
  std::size_t next(std::size_t i) const noexcept { return i + 1 == 2 * cap_ ? 0 : i + 1; }
  std::size_t advance(std::size_t i, std::size_t n) const noexcept {
    const std::size_t j = i + n;
    return j >= 2 * cap_ ? j - 2 * cap_ : j;
  }
  std::size_t distance(std::size_t r, std::size_t w) const noexcept { return w >= r ? w - r : w + 2 * cap_ - r; }

  T* data_ = nullptr;
  std::size_t cap_ = 0;
  alignas(Policy::kConcurrent ? 64 : alignof(typename Policy::Index)) typename Policy::Index read_{0};
  alignas(Policy::kConcurrent ? 64 : alignof(typename Policy::Index)) typename Policy::Index write_{0};
};

}  // namespace seamstream
