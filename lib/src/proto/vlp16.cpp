#include "seamstream/proto/vlp16.hpp"

#include <cmath>
#include <limits>

#include "seamstream/core/bytes.hpp"

namespace seamstream::proto::vlp16 {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kFiringUs = 2.304;      // between two lasers of one sequence
constexpr double kSequenceUs = 55.296;   // between two firing sequences
}  // namespace

Result decode(const std::uint8_t* p, std::size_t len, std::uint32_t* sequence, PacketInfo* info, SequenceFn fn,
              void* ctx) noexcept {
  if (p == nullptr || len != kPacketBytes) return Result::kBadLength;
  std::uint16_t az[kBlocks];
  for (int b = 0; b < kBlocks; ++b) {
    const std::uint8_t* blk = p + std::ptrdiff_t{100} * b;
    if (blk[0] != 0xFF || blk[1] != 0xEE) return Result::kBadFlag;
    az[b] = le::u16(blk + 2);
    if (az[b] >= 36000) return Result::kBadAzimuth;
  }
  PacketInfo pi;
  pi.timestamp_us = le::u32(p + 1200);
  pi.return_mode = p[1204];
  pi.product_id = p[1205];
  pi.first_azimuth_cdeg = az[0];
  if (info) *info = pi;
  double cos_el[kLasers], sin_el[kLasers];
  for (int i = 0; i < kLasers; ++i) {
    const double e = kElevationDeg[i] * kPi / 180.0;
    cos_el[i] = std::cos(e);
    sin_el[i] = std::sin(e);
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Point pts[kLasers];
  for (int b = 0; b < kBlocks; ++b) {
    // Azimuth advance over this block (two firing sequences), wrapped into [0, 360).
    const int nb = b + 1 < kBlocks ? b + 1 : b;
    const int pb = b + 1 < kBlocks ? b : b - 1;
    int gap = static_cast<int>(az[nb]) - static_cast<int>(az[pb]);
    if (gap < 0) gap += 36000;
    const std::uint8_t* blk = p + std::ptrdiff_t{100} * b;
    for (int s = 0; s < 2; ++s) {
      double seq_az = 0;
      for (int i = 0; i < kLasers; ++i) {
        const double t = s * kSequenceUs + i * kFiringUs;
        double a = static_cast<double>(az[b]) + static_cast<double>(gap) * t / (2.0 * kSequenceUs);
        if (a >= 36000.0) a -= 36000.0;
        if (i == 0) seq_az = a / 100.0;
        const std::uint8_t* r = blk + 4 + std::ptrdiff_t{3} * (s * kLasers + i);
        const std::uint16_t dist = le::u16(r);
        Point& o = pts[i];
        o.tag = static_cast<std::uint32_t>(i);
        o.intensity = static_cast<float>(r[2]);
        if (dist == 0) {
          o.x_mm = o.y_mm = o.z_mm = nan;
          continue;
        }
        const double range_mm = 2.0 * dist;
        const double alpha = a / 100.0 * kPi / 180.0;
        o.x_mm = static_cast<float>(range_mm * cos_el[i] * std::sin(alpha));
        o.y_mm = static_cast<float>(range_mm * cos_el[i] * std::cos(alpha));
        o.z_mm = static_cast<float>(range_mm * sin_el[i]);
      }
      Scanline l;
      l.header.sensor_id = 0;
      l.header.sequence = (*sequence)++;
      l.header.timestamp_ns = (static_cast<std::uint64_t>(pi.timestamp_us) * 1000u) +
                              static_cast<std::uint64_t>((b * 2 + s) * kSequenceUs * 1000.0);
      l.header.travel_mm = seq_az;
      l.points = pts;
      l.count = kLasers;
      if (fn) fn(ctx, l);
    }
  }
  return Result::kOk;
}

}  // namespace seamstream::proto::vlp16
