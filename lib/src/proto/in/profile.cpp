#include <cmath>
#include <cstring>
#include <limits>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/proto/in/profile.hpp"

namespace seamstream::proto {

const char* parse_result_name(ParseResult r) noexcept {
  switch (r) {
    case ParseResult::kOk: return "ok";
    case ParseResult::kTooShort: return "too short";
    case ParseResult::kBadMagic: return "bad magic";
    case ParseResult::kBadVersion: return "bad version";
    case ParseResult::kBadCrc: return "bad crc";
    case ParseResult::kBadEncoding: return "bad encoding";
    case ParseResult::kBadCount: return "bad count";
    case ParseResult::kBadLength: return "bad length";
  }
  return "unknown";
}

std::size_t point_bytes(Encoding e, std::uint16_t flags) noexcept {
  const std::size_t base = e == Encoding::kXyzMicrometre ? 12u : e == Encoding::kProfileInt16 ? 4u : 0u;
  return base + ((flags & kFlagIntensity) ? 2u : 0u);
}

std::size_t points_per_datagram(Encoding e, std::uint16_t flags, std::size_t max_datagram) noexcept {
  const std::size_t pb = point_bytes(e, flags);
  if (pb == 0 || max_datagram <= kHeaderBytes + kCrcBytes) return 0;
  return (max_datagram - kHeaderBytes - kCrcBytes) / pb;
}

ParseResult parse_packet(const std::uint8_t* d, std::size_t len, PacketView* out) noexcept {
  if (d == nullptr || len < kHeaderBytes + kCrcBytes) return ParseResult::kTooShort;
  if (std::memcmp(d, kMagic, 4) != 0) return ParseResult::kBadMagic;
  if (d[off::kVersion] != kVersion) return ParseResult::kBadVersion;
  if (crc32c(d, len - kCrcBytes) != le::u32(d + len - kCrcBytes)) return ParseResult::kBadCrc;
  ProfileHeader h;
  const std::uint8_t enc = d[off::kEncoding];
  if (enc != 1 && enc != 2) return ParseResult::kBadEncoding;
  h.encoding = static_cast<Encoding>(enc);
  h.sensor_id = le::u16(d + off::kSensor);
  h.sequence = le::u32(d + off::kSequence);
  h.timestamp_ns = le::u64(d + off::kTimestamp);
  h.travel_um = le::i64(d + off::kTravel);
  h.point_count = le::u32(d + off::kPointCount);
  h.frag_index = le::u16(d + off::kFragIndex);
  h.frag_count = le::u16(d + off::kFragCount);
  h.first_point = le::u32(d + off::kFirstPoint);
  h.frag_points = le::u16(d + off::kFragPoints);
  h.flags = le::u16(d + off::kFlags);
  h.scale_nm = le::u32(d + off::kScale);
  if (h.encoding == Encoding::kProfileInt16 && h.scale_nm == 0) return ParseResult::kBadEncoding;
  if (h.frag_count == 0 || h.frag_count > kMaxFragments || h.frag_index >= h.frag_count ||
      h.point_count > kMaxProfilePoints || h.first_point > h.point_count ||
      h.frag_points > h.point_count - h.first_point)
    return ParseResult::kBadCount;
  const std::size_t payload = len - kHeaderBytes - kCrcBytes;
  if (payload != static_cast<std::size_t>(h.frag_points) * point_bytes(h.encoding, h.flags))
    return ParseResult::kBadLength;
  out->h = h;
  out->payload = d + kHeaderBytes;
  out->payload_len = payload;
  return ParseResult::kOk;
}

std::size_t decode_points(const PacketView& v, Point* out) noexcept {
  const ProfileHeader& h = v.h;
  const std::size_t pb = point_bytes(h.encoding, h.flags);
  const bool inten = (h.flags & kFlagIntensity) != 0;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::uint8_t* p = v.payload;
  const float x_travel = static_cast<float>(static_cast<double>(h.travel_um) * 1e-3);
  const float q = static_cast<float>(static_cast<double>(h.scale_nm) * 1e-6);  // mm per LSB
  for (std::size_t i = 0; i < h.frag_points; ++i, p += pb) {
    Point& o = out[i];
    o.tag = (static_cast<std::uint32_t>(h.sensor_id) << 16) | ((h.first_point + static_cast<std::uint32_t>(i)) & 0xFFFFu);
    if (h.encoding == Encoding::kXyzMicrometre) {
      const std::int32_t x = le::i32(p), y = le::i32(p + 4), z = le::i32(p + 8);
      if (y == std::numeric_limits<std::int32_t>::min()) {
        o.x_mm = o.y_mm = o.z_mm = nan;
      } else {
        o.x_mm = static_cast<float>(x) * 1e-3f;
        o.y_mm = static_cast<float>(y) * 1e-3f;
        o.z_mm = static_cast<float>(z) * 1e-3f;
      }
      o.intensity = inten ? static_cast<float>(le::u16(p + 12)) : 0.0f;
    } else {
      const std::int16_t y = le::i16(p), z = le::i16(p + 2);
      if (y == kNoData) {
        o.x_mm = o.y_mm = o.z_mm = nan;
      } else {
        o.x_mm = x_travel;
        o.y_mm = static_cast<float>(y) * q;
        o.z_mm = static_cast<float>(z) * q;
      }
      o.intensity = inten ? static_cast<float>(le::u16(p + 4)) : 0.0f;
    }
  }
  return h.frag_points;
}

namespace {
// Rounds v / q to the target integer type; false when NaN or out of range.
template <class T>
bool quantize(float v, double q, T* out) {
  if (!std::isfinite(v)) return false;
  const double r = std::nearbyint(static_cast<double>(v) / q);
  if (r <= static_cast<double>(std::numeric_limits<T>::min()) || r > static_cast<double>(std::numeric_limits<T>::max()))
    return false;
  *out = static_cast<T>(r);
  return true;
}
}  // namespace

std::size_t encode_packet(const ProfileHeader& h, const Point* pts, std::uint8_t* out, std::size_t cap) noexcept {
  const std::size_t pb = point_bytes(h.encoding, h.flags);
  if (pb == 0) return 0;
  const std::size_t len = kHeaderBytes + static_cast<std::size_t>(h.frag_points) * pb + kCrcBytes;
  if (len > cap) return 0;
  std::memcpy(out, kMagic, 4);
  out[off::kVersion] = kVersion;
  out[off::kEncoding] = static_cast<std::uint8_t>(h.encoding);
  le::put16(out + off::kSensor, h.sensor_id);
  le::put32(out + off::kSequence, h.sequence);
  le::put64(out + off::kTimestamp, h.timestamp_ns);
  le::put64(out + off::kTravel, static_cast<std::uint64_t>(h.travel_um));
  le::put32(out + off::kPointCount, h.point_count);
  le::put16(out + off::kFragIndex, h.frag_index);
  le::put16(out + off::kFragCount, h.frag_count);
  le::put32(out + off::kFirstPoint, h.first_point);
  le::put16(out + off::kFragPoints, h.frag_points);
  le::put16(out + off::kFlags, h.flags);
  le::put32(out + off::kScale, h.scale_nm);
  std::uint8_t* p = out + kHeaderBytes;
  const bool inten = (h.flags & kFlagIntensity) != 0;
  for (std::size_t i = 0; i < h.frag_points; ++i, p += pb) {
    const Point& s = pts[i];
    if (h.encoding == Encoding::kXyzMicrometre) {
      std::int32_t x, y, z;
      if (!quantize(s.x_mm, 1e-3, &x) || !quantize(s.y_mm, 1e-3, &y) || !quantize(s.z_mm, 1e-3, &z)) {
        x = z = 0;
        y = std::numeric_limits<std::int32_t>::min();
      }
      le::put32(p, static_cast<std::uint32_t>(x));
      le::put32(p + 4, static_cast<std::uint32_t>(y));
      le::put32(p + 8, static_cast<std::uint32_t>(z));
    } else {
      const double q = static_cast<double>(h.scale_nm) * 1e-6;
      std::int16_t y, z;
      if (!quantize(s.y_mm, q, &y) || !quantize(s.z_mm, q, &z)) {
        y = kNoData;
        z = 0;
      }
      le::put16(p, static_cast<std::uint16_t>(y));
      le::put16(p + 2, static_cast<std::uint16_t>(z));
    }
    if (inten) {
      const float iv = std::isfinite(s.intensity) ? s.intensity : 0.0f;
      const float c = iv < 0.0f ? 0.0f : (iv > 65535.0f ? 65535.0f : iv);
      le::put16(p + pb - 2, static_cast<std::uint16_t>(c));
    }
  }
  le::put32(out + len - kCrcBytes, crc32c(out, len - kCrcBytes));
  return len;
}

void restamp_packet(std::uint8_t* d, std::size_t len, std::uint32_t sequence, std::int64_t travel_um,
                    std::uint64_t timestamp_ns) noexcept {
  if (d == nullptr || len < kHeaderBytes + kCrcBytes) return;
  le::put32(d + off::kSequence, sequence);
  le::put64(d + off::kTravel, static_cast<std::uint64_t>(travel_um));
  le::put64(d + off::kTimestamp, timestamp_ns);
  le::put32(d + len - kCrcBytes, crc32c(d, len - kCrcBytes));
}

}  // namespace seamstream::proto
