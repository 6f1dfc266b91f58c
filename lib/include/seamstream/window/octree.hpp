// Octree coding of sub-cubes (paper 000, Eqs. 1-5).
//
// A cell index (i, j, k) is floor((p - origin) / d0) on each axis; floor, not truncation, so the cell
// at the origin is as wide as every other. The octree code Q = q(n-1)...q1 q0 interleaves the bits of
// i, j, k with q_m = i_m + 2 j_m + 4 k_m (Eq. 5): 21 bits per axis, n = 21 levels, 63 bits in all.
#pragma once

#include <cmath>
#include <cstdint>

namespace seamstream::octree {

inline constexpr int kLevels = 21;                      ///< bits per axis in a code
inline constexpr std::uint32_t kAxisMask = (1u << kLevels) - 1u;

/// Spread the low 21 bits of v so that bit m lands on bit 3m.
constexpr std::uint64_t spread3(std::uint32_t v) noexcept {
  std::uint64_t x = v & kAxisMask;
  x = (x | (x << 32)) & 0x1F00000000FFFFull;
  x = (x | (x << 16)) & 0x1F0000FF0000FFull;
  x = (x | (x << 8)) & 0x100F00F00F00F00Full;
  x = (x | (x << 4)) & 0x10C30C30C30C30C3ull;
  x = (x | (x << 2)) & 0x1249249249249249ull;
  return x;
}

/// Inverse of spread3.
constexpr std::uint32_t compact3(std::uint64_t x) noexcept {
  x &= 0x1249249249249249ull;
  x = (x | (x >> 2)) & 0x10C30C30C30C30C3ull;
  x = (x | (x >> 4)) & 0x100F00F00F00F00Full;
  x = (x | (x >> 8)) & 0x1F0000FF0000FFull;
  x = (x | (x >> 16)) & 0x1F00000000FFFFull;
  x = (x | (x >> 32)) & 0x1FFFFFull;
  return static_cast<std::uint32_t>(x);
}

/// Octree code of cell (i, j, k); each index uses its low 21 bits. Eq. 5: q_m = i_m + 2 j_m + 4 k_m.
constexpr std::uint64_t encode(std::uint32_t i, std::uint32_t j, std::uint32_t k) noexcept {
  return spread3(i) | (spread3(j) << 1) | (spread3(k) << 2);
}

/// The bit above the 63 of a code: set on the cells that hold feature points only (Mode::kFeature),
/// so a feature point and a plain point of the same cube live in cells of their own.
inline constexpr std::uint64_t kFeatureBit = std::uint64_t{1} << 63;

struct Index3 {
  std::uint32_t i, j, k;
};

constexpr Index3 decode(std::uint64_t q) noexcept {
  return {compact3(q), compact3(q >> 1), compact3(q >> 2)};
}

/// Octal digit q_m of a code (m = 0 is the finest level).
constexpr unsigned digit(std::uint64_t q, int m) noexcept {
  return static_cast<unsigned>((q >> (3 * m)) & 7u);
}

/// Eq. 2: the smallest n with d0 * 2^n >= d_max.
inline int levels_for(double d0, double d_max) noexcept {
  int n = 0;
  while (d0 * std::ldexp(1.0, n) < d_max && n < 62) ++n;
  return n;
}

/// Cell index along one axis: floor((v - origin) * inv_d0), as a signed 64-bit integer. Floor, not
/// truncation toward zero; values beyond +-2^62 cells saturate (no undefined conversion). Written
/// without std::floor, which is a library call on baseline x86-64.
inline std::int64_t cell_index(float v, float origin, float inv_d0) noexcept {
  double x = (static_cast<double>(v) - static_cast<double>(origin)) * static_cast<double>(inv_d0);
  constexpr double kLim = 4611686018427387904.0;  // 2^62
  if (!(x > -kLim)) x = -kLim;  // also catches NaN
  if (x > kLim) x = kLim;
  std::int64_t i = static_cast<std::int64_t>(x);
  if (x < static_cast<double>(i)) --i;
  return i;
}

}  // namespace seamstream::octree
