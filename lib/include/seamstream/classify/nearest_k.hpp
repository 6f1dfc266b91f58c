// The k nearest candidates seen so far, in a fixed array: a new candidate replaces the farthest
// kept one. Slots, not order: the caller stores its payload at the slot offer() returns.
#pragma once

#include <cstdint>

namespace seamstream::classify {

template <std::uint32_t Cap>
class NearestK {
 public:
  static constexpr std::uint32_t kRejected = Cap;

  explicit NearestK(std::uint32_t k) noexcept : k_(k < Cap ? k : Cap) {}

  /// A candidate at (squared) distance d: the slot it takes, or kRejected. O(1), or O(k) when it
  /// replaces the farthest.
  std::uint32_t offer(float d) noexcept {
    if (k_ == 0) return kRejected;
    if (n_ < k_) {
      dist_[n_] = d;
      if (d > dist_[far_]) far_ = n_;
      return n_++;
    }
    if (!(d < dist_[far_])) return kRejected;
    const std::uint32_t slot = far_;
    dist_[slot] = d;
    for (std::uint32_t i = 0; i < n_; ++i) far_ = dist_[i] > dist_[far_] ? i : far_;
    return slot;
  }

  std::uint32_t size() const noexcept { return n_; }
  float distance(std::uint32_t slot) const noexcept { return dist_[slot]; }

 private:
  float dist_[Cap] = {};
  std::uint32_t n_ = 0, far_ = 0, k_;
};

}  // namespace seamstream::classify
