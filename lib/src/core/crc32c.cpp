#include "seamstream/core/crc32c.hpp"

#include <array>
#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

namespace seamstream {

namespace {
constexpr std::uint32_t kPoly = 0x82F63B78u;

constexpr std::array<std::array<std::uint32_t, 256>, 8> make_tables() {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (kPoly & (0u - (c & 1u)));
    t[0][i] = c;
  }
  for (std::uint32_t i = 0; i < 256; ++i)
    for (std::size_t s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFu];
  return t;
}
constexpr auto kTables = make_tables();
}  // namespace

std::uint32_t crc32c_tables(const void* data, std::size_t len, std::uint32_t crc) noexcept {
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  while (len >= 8) {
    // Byte-wise loads: no alignment or endianness assumptions.
    const std::uint32_t lo = crc ^ (static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
                                    static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24);
    crc = kTables[7][lo & 0xFFu] ^ kTables[6][(lo >> 8) & 0xFFu] ^ kTables[5][(lo >> 16) & 0xFFu] ^
          kTables[4][lo >> 24] ^ kTables[3][p[4]] ^ kTables[2][p[5]] ^ kTables[1][p[6]] ^ kTables[0][p[7]];
    p += 8;
    len -= 8;
  }
  while (len--) crc = (crc >> 8) ^ kTables[0][(crc ^ *p++) & 0xFFu];
  return ~crc;
}

#if defined(__x86_64__)
namespace {
// SSE4.2's CRC32 computes CRC-32C (the same reflected polynomial), 8 bytes an instruction, the bytes in
// memory order (x86-64 is little-endian): 3.8x the tables' rate on a 1,280-point profile (6.5 -> 1.7 us,
// BM_Crc32c_Profile, 2026-12-25): the receiver's and the emulator's CRC of every datagram.
[[gnu::target("sse4.2")]] std::uint32_t crc32c_sse42(const unsigned char* p, std::size_t len, std::uint32_t crc) noexcept {
  std::uint64_t c = ~crc;
  for (; len >= 8; p += 8, len -= 8) {
    std::uint64_t v;
    std::memcpy(&v, p, 8);
    c = _mm_crc32_u64(c, v);
  }
  auto c32 = static_cast<std::uint32_t>(c);
  for (; len > 0; ++p, --len) c32 = _mm_crc32_u8(c32, *p);
  return ~c32;
}
}  // namespace
#endif

std::uint32_t crc32c(const void* data, std::size_t len, std::uint32_t crc) noexcept {
#if defined(__x86_64__)
  static const bool sse42 = __builtin_cpu_supports("sse4.2") != 0;
  if (sse42) return crc32c_sse42(static_cast<const unsigned char*>(data), len, crc);
#endif
  return crc32c_tables(data, len, crc);
}

}  // namespace seamstream
