// Velodyne VLP-16 data packets (the 1206-byte UDP payload on port 2368), decoded into scanlines:
// one per firing sequence, 16 points, elevation -15..+15 degrees in 2-degree steps, interleaved.
// Layout: 12 blocks of 100 bytes (flag 0xFFEE, azimuth uint16 in 0.01 degree, 32 returns of
// distance uint16 in 2 mm units + reflectivity uint8), then a uint32 timestamp (microseconds past
// the hour) and two factory bytes (return mode, product id). Pure code.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/types.hpp"

namespace seamstream::proto::vlp16 {

inline constexpr std::size_t kPacketBytes = 1206;
inline constexpr int kBlocks = 12;
inline constexpr int kLasers = 16;
inline constexpr std::uint16_t kDataPort = 2368;
inline constexpr std::uint16_t kPositionPort = 8308;

/// Elevation of laser i, degrees (the firing order).
inline constexpr int kElevationDeg[kLasers] = {-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15};

enum class Result : std::uint8_t {
  kOk = 0,
  kBadLength,
  kBadFlag,
  kBadAzimuth,
  kBadDualPair,  ///< dual-return packet whose paired blocks disagree on the azimuth
};

inline constexpr std::uint8_t kReturnStrongest = 0x37, kReturnLast = 0x38, kReturnDual = 0x39;

struct PacketInfo {
  std::uint32_t timestamp_us = 0;  ///< microseconds past the hour
  std::uint8_t return_mode = 0;    ///< 0x37 strongest, 0x38 last, 0x39 dual
  std::uint8_t product_id = 0;     ///< 0x22 for a VLP-16
  std::uint16_t first_azimuth_cdeg = 0;
};

/// Receives one firing sequence: 16 points (NaN for no return), tag = laser id, intensity =
/// reflectivity, header.travel_mm = the sequence's azimuth in degrees (the scanner's 'travel').
/// Dual-return packets (return mode 0x39): each sequence carries every laser's last return (tag =
/// laser id) and, where it differs, its strongest or second-strongest one (tag = 16 + laser id),
/// up to 32 points; a packet holds 12 sequences instead of 24.
using SequenceFn = void (*)(void* ctx, const Scanline& line);

/// Decodes one data packet into 24 firing sequences (12 in dual-return mode). `sequence` numbers them across packets.
/// Cost: O(1) (384 returns), no allocation.
Result decode(const std::uint8_t* payload, std::size_t len, std::uint32_t* sequence, PacketInfo* info,
              SequenceFn fn, void* ctx) noexcept;

}  // namespace seamstream::proto::vlp16
