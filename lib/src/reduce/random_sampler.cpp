// Random sampling. See random_sampler.hpp.
#include "seamstream/reduce/random_sampler.hpp"

#include <algorithm>
#include <cstring>

namespace seamstream::reduce {

void RandomSampler::layout(ArenaLayout& a, std::uint32_t max_points) noexcept {
  bits_ = a.take<std::uint64_t>((max_points + 63) / 64);
}

std::uint32_t RandomSampler::quota(std::uint32_t n, float r) noexcept {
  r = std::clamp(r, 0.0f, 1.0f);
  const float want = r * static_cast<float>(n) + carry_;
  std::uint32_t k = static_cast<std::uint32_t>(want);
  if (k > n) k = n;
  carry_ = std::clamp(want - static_cast<float>(k), 0.0f, 1.0f);
  return k;
}

std::uint32_t RandomSampler::pick(const Point* in, std::uint32_t n, std::uint32_t k, Point* out) noexcept {
  if (k >= n) {
    std::memcpy(out, in, sizeof(Point) * n);
    return n;
  }
  if (k == 0) return 0;
  // Floyd's algorithm draws a uniform k-subset with k random numbers; the subset is marked in a
  // bitmap and emitted in input order. For k > n/2 the complement is drawn instead.
  const bool invert = 2 * k > n;
  const std::uint32_t draw = invert ? n - k : k;
  const std::uint32_t words = (n + 63) / 64;
  for (std::uint32_t w = 0; w < words; ++w) bits_[w] = 0;
  for (std::uint32_t j = n - draw; j < n; ++j) {
    const std::uint32_t t = rng_.below(j + 1);
    const std::uint32_t b = (bits_[t >> 6] >> (t & 63u)) & 1u ? j : t;
    bits_[b >> 6] |= std::uint64_t{1} << (b & 63u);
  }
  std::uint32_t chosen = 0;
  for (std::uint32_t w = 0; w < words; ++w) {
    std::uint64_t bits = invert ? ~bits_[w] : bits_[w];
    if (w + 1 == words && (n & 63u) != 0) bits &= (std::uint64_t{1} << (n & 63u)) - 1u;
    while (bits != 0) {
      const unsigned i = static_cast<unsigned>(__builtin_ctzll(bits));
      out[chosen++] = in[w * 64 + i];
      bits &= bits - 1;
    }
  }
  return chosen;
}

}  // namespace seamstream::reduce
