// Random sampling of a cell (paper 000's flat-cell method and the Table 2 random method): exactly
// floor(r n + carry) points, a uniform subset, emitted in input order. The fractional part carries
// over to the next cell, so the kept count tracks r over many small cells.
#pragma once

#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::reduce {

class RandomSampler {
 public:
  void layout(ArenaLayout& a, std::uint32_t max_points) noexcept;
  void seed(std::uint64_t s) noexcept { rng_ = Rng(s); }
  /// How many of n points rate r keeps, with the carry (and updates the carry). O(1).
  std::uint32_t quota(std::uint32_t n, float r) noexcept;
  /// Keeps k uniformly chosen of in[0, n) into out, in input order. O(n / 64 + k) (Floyd's algorithm).
  std::uint32_t pick(const Point* in, std::uint32_t n, std::uint32_t k, Point* out) noexcept;
  /// quota() then pick().
  std::uint32_t sample(const Point* in, std::uint32_t n, float r, Point* out) noexcept { return pick(in, n, quota(n, r), out); }
  Rng& rng() noexcept { return rng_; }

 private:
  std::uint64_t* bits_ = nullptr;
  float carry_ = 0.0f;
  Rng rng_{1};
};

}  // namespace seamstream::reduce
