// Carving fixed tables out of a caller-provided arena: the one copy of the alignment arithmetic.
//
// Every stage that lives in caller memory computes its layout twice, once to answer how many bytes
// it needs and once to place its tables; ArenaLayout does both with the same code, so the two can
// never disagree. All offsets are multiples of kArenaAlignment.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream {

/// Alignment of every arena handed to a seamstream stage, and of every table carved from it.
inline constexpr std::size_t kArenaAlignment = 16;

/// v rounded up to a multiple of a (a power of two).
constexpr std::size_t align_up(std::size_t v, std::size_t a = kArenaAlignment) noexcept {
  return (v + a - 1) & ~(a - 1);
}

/// The first address at or after p that is a multiple of `alignment` (a power of two): for carving
/// an aligned arena out of a larger buffer (allocate alignment - 1 bytes more).
inline void* align_up(void* p, std::size_t alignment) noexcept {
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const std::size_t pad = static_cast<std::size_t>((alignment - (a & (alignment - 1))) & (alignment - 1));
  return static_cast<unsigned char*>(p) + pad;  // pointer arithmetic, not an integer-to-pointer cast
}

/// True when p is aligned for an arena.
inline bool arena_aligned(const void* p) noexcept {
  return reinterpret_cast<std::uintptr_t>(p) % kArenaAlignment == 0;
}

/// Lays tables out one after another at aligned offsets. With a null base it only counts (the
/// required_bytes pass); with a base it also returns the addresses (the create pass).
class ArenaLayout {
 public:
  explicit ArenaLayout(void* base = nullptr) noexcept : base_(static_cast<unsigned char*>(base)) {}

  /// Reserves `count` objects of T; returns their address (null in the counting pass).
  /// Tables are 16-aligned; going through void* says so to -Wcast-align (ARM), which cannot see it.
  template <class T>
  T* take(std::size_t count) noexcept {
    const std::size_t at = used_;
    used_ = align_up(used_ + sizeof(T) * count);
    return base_ == nullptr ? nullptr : static_cast<T*>(static_cast<void*>(base_ + at));
  }

  /// Bytes laid out so far (a multiple of kArenaAlignment).
  std::size_t bytes() const noexcept { return used_; }

 private:
  unsigned char* base_;
  std::size_t used_ = 0;
};

}  // namespace seamstream
