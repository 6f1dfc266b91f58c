// Hashing for the fixed open-addressing tables (the cell table, the sub-cube table).
#pragma once

#include <cstdint>

namespace seamstream {

/// Slots of an open-addressing table for n entries: a power of two, at least 2n and 16, so probes
/// stay short and a slot index is a mask.
inline std::uint32_t open_slots_for(std::uint32_t n) noexcept {
  std::uint32_t s = 16;
  while (s < 2u * n) s <<= 1;
  return s;
}

/// The finaliser of MurmurHash3 (64-bit): every input bit reaches every output bit, so octree codes
/// of mirrored indices do not collide the way XOR hashes do.
inline std::uint64_t mix64(std::uint64_t x) noexcept {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdull;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ull;
  x ^= x >> 33;
  return x;
}

}  // namespace seamstream
