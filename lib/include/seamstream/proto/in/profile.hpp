// The seamstream profile protocol (SSPF v1): laser profiles over UDP. Specification in
// docs/profile_protocol.md. Pure code: parse and encode datagrams; no sockets here.
//
// Every field is little endian and read at its byte offset (seamstream/core/bytes.hpp).
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/types.hpp"

namespace seamstream::proto {

inline constexpr std::uint8_t kMagic[4] = {'S', 'S', 'P', 'F'};
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 48;
inline constexpr std::size_t kCrcBytes = 4;
inline constexpr std::size_t kMaxDatagram = 1472;       ///< one Ethernet MTU of UDP payload
inline constexpr std::uint32_t kMaxProfilePoints = 16384;
inline constexpr std::uint16_t kMaxFragments = 64;
inline constexpr std::int16_t kNoData = INT16_MIN;       ///< 'no data' value of the int16 encoding

/// Byte offsets of the header fields.
namespace off {
inline constexpr std::size_t kMagic = 0, kVersion = 4, kEncoding = 5, kSensor = 6, kSequence = 8,
                             kTimestamp = 12, kTravel = 20, kPointCount = 28, kFragIndex = 32,
                             kFragCount = 34, kFirstPoint = 36, kFragPoints = 40, kFlags = 42, kScale = 44;
}  // namespace off

enum class Encoding : std::uint8_t {
  kXyzMicrometre = 1,  ///< x, y, z as int32 micrometres (12 bytes a point)
  kProfileInt16 = 2,   ///< y, z as int16 times scale_nm; x is the travel position (4 bytes a point)
};

inline constexpr std::uint16_t kFlagIntensity = 1u << 0;  ///< a uint16 intensity follows each point

struct ProfileHeader {
  Encoding encoding = Encoding::kProfileInt16;
  std::uint16_t sensor_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp_ns = 0;
  std::int64_t travel_um = 0;      ///< encoder position along the travel axis
  std::uint32_t point_count = 0;   ///< points in the whole profile
  std::uint16_t frag_index = 0;
  std::uint16_t frag_count = 1;
  std::uint32_t first_point = 0;   ///< index in the profile of this fragment's first point
  std::uint16_t frag_points = 0;   ///< points in this fragment
  std::uint16_t flags = 0;
  std::uint32_t scale_nm = 0;      ///< quantum of the int16 encoding, nanometres per LSB
};

enum class ParseResult : std::uint8_t {
  kOk = 0,
  kTooShort,     ///< shorter than header + CRC
  kBadMagic,
  kBadVersion,
  kBadCrc,
  kBadEncoding,  ///< unknown encoding, or int16 encoding with scale 0
  kBadCount,     ///< impossible counts: fragment past the profile, index >= count, over the limits
  kBadLength,    ///< datagram length does not match the fragment's point count
};
const char* parse_result_name(ParseResult r) noexcept;

struct PacketView {
  ProfileHeader h;
  const std::uint8_t* payload = nullptr;
  std::size_t payload_len = 0;
};

/// Bytes a point takes on the wire.
std::size_t point_bytes(Encoding e, std::uint16_t flags) noexcept;

/// Validates and parses one datagram. O(len) (the CRC). Never reads outside [d, d + len).
[[nodiscard]] ParseResult parse_packet(const std::uint8_t* d, std::size_t len, PacketView* out) noexcept;

/// Decodes the fragment's points into out[0, h.frag_points): millimetres, NaN for 'no data',
/// tag = (sensor_id << 16) | point index in the profile. Returns the number written.
std::size_t decode_points(const PacketView& v, Point* out) noexcept;

/// Points one datagram of at most max_datagram bytes can carry.
std::size_t points_per_datagram(Encoding e, std::uint16_t flags, std::size_t max_datagram = kMaxDatagram) noexcept;

/// Encodes one fragment: header h (frag_points, first_point set by the caller) and its points
/// pts[0, h.frag_points), x taken from h.travel_um for the int16 encoding. Returns the datagram's
/// length, or 0 when it does not fit in cap or a value cannot be represented (it is then sent as
/// 'no data'; see the spec) -- 0 only for a too small buffer.
std::size_t encode_packet(const ProfileHeader& h, const Point* pts, std::uint8_t* out, std::size_t cap) noexcept;

/// Rewrites sequence, travel position and timestamp of an encoded datagram and its CRC (an
/// emulator re-sending a recorded pass). O(len).
void restamp_packet(std::uint8_t* d, std::size_t len, std::uint32_t sequence, std::int64_t travel_um,
                    std::uint64_t timestamp_ns) noexcept;

}  // namespace seamstream::proto
