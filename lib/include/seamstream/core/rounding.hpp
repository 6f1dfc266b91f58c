// Rounding to the nearest whole number, halves away from zero, for the core's small non-negative
// counts and divisions: exactly std::round's (and std::lround's) result, without the libm call GCC
// emits for them on x86-64 before SSE4.1 (measured: 0.7% of the 15% benchmark in the calls alone).
#pragma once

#include <cstdint>

namespace seamstream {

/// round(x) for 0 <= x < 2^24 (a float that large is whole already). The truncation is exact and
/// so is x - trunc(x) (both lie within a factor of two of each other, or trunc(x) is 0), so the
/// comparison with one half decides exactly as std::round does.
inline std::uint32_t round_count(float x) noexcept {
  if (!(x > 0.0f)) return 0;
  const auto t = static_cast<std::uint32_t>(x);
  return x - static_cast<float>(t) >= 0.5f ? t + 1 : t;
}

}  // namespace seamstream
