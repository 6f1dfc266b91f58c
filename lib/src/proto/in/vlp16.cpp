#include "seamstream/proto/in/vlp16.hpp"

#include <cmath>
#include <limits>

#include "seamstream/core/bytes.hpp"

namespace seamstream::proto::vlp16 {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kFiringUs = 2.304;      // between two lasers of one sequence
constexpr double kSequenceUs = 55.296;   // between two firing sequences
}  // namespace

namespace {
struct Trig {
  double cos_el[kLasers], sin_el[kLasers];
  Trig() noexcept {
    for (int i = 0; i < kLasers; ++i) {
      const double e = kElevationDeg[i] * kPi / 180.0;
      cos_el[i] = std::cos(e);
      sin_el[i] = std::sin(e);
    }
  }
};

// One return (3 bytes: distance in 2 mm units, reflectivity) of laser i at azimuth a (0.01 deg).
void to_point(const std::uint8_t* r, int i, double a_cdeg, const Trig& tr, std::uint32_t tag, Point* o) noexcept {
  const std::uint16_t dist = le::u16(r);
  o->tag = tag;
  o->intensity = static_cast<float>(r[2]);
  if (dist == 0) {
    o->x_mm = o->y_mm = o->z_mm = std::numeric_limits<float>::quiet_NaN();
    return;
  }
  const double range_mm = 2.0 * dist;
  const double alpha = a_cdeg / 100.0 * kPi / 180.0;
  o->x_mm = static_cast<float>(range_mm * tr.cos_el[i] * std::sin(alpha));
  o->y_mm = static_cast<float>(range_mm * tr.cos_el[i] * std::cos(alpha));
  o->z_mm = static_cast<float>(range_mm * tr.sin_el[i]);
}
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
  // Dual return: blocks come in pairs of the same firings (the same azimuth): the last return in
  // the even block, the strongest (or, when they coincide, the second strongest) in the odd one.
  const bool dual = pi.return_mode == kReturnDual;
  if (dual)
    for (int b = 0; b < kBlocks; b += 2)
      if (az[b] != az[b + 1]) return Result::kBadDualPair;
  if (info) *info = pi;
  static const Trig tr;
  const int step = dual ? 2 : 1;  // blocks a group of two firing sequences spans
  Point pts[2 * kLasers];
  for (int b = 0; b < kBlocks; b += step) {
    // Azimuth advance over this group (two firing sequences, 110.592 us), wrapped into [0, 360):
    // to the next group, or for the last group the one before it.
    const int nb = b + step < kBlocks ? b + step : b;
    const int pb = b + step < kBlocks ? b : b - step;
    int gap = static_cast<int>(az[nb]) - static_cast<int>(az[pb]);
    if (gap < 0) gap += 36000;
    const std::uint8_t* blk = p + std::ptrdiff_t{100} * b;
    const int group = b / step;  // the group's index: two firing sequences each
    for (int s = 0; s < 2; ++s) {
      double seq_az = 0;
      std::size_t n = 0;
      for (int i = 0; i < kLasers; ++i) {
        // The manual's timing: laser i of sequence s fires s x 55.296 + i x 2.304 us into the group.
        const double t = s * kSequenceUs + i * kFiringUs;
        double a = static_cast<double>(az[b]) + static_cast<double>(gap) * t / (2.0 * kSequenceUs);
        if (a >= 36000.0) a -= 36000.0;
        if (i == 0) seq_az = a / 100.0;
        const std::uint8_t* r = blk + 4 + std::ptrdiff_t{3} * (s * kLasers + i);
        to_point(r, i, a, tr, static_cast<std::uint32_t>(i), &pts[n++]);
        if (dual) {
          const std::uint8_t* r2 = r + 100;  // the same firing in the odd block
          if (r2[0] != r[0] || r2[1] != r[1] || r2[2] != r[2])  // identical: one return only
            to_point(r2, i, a, tr, static_cast<std::uint32_t>(i + kLasers), &pts[n++]);
        }
      }
      Scanline l;
      l.header.sensor_id = 0;
      l.header.sequence = (*sequence)++;
      l.header.timestamp_ns = (static_cast<std::uint64_t>(pi.timestamp_us) * 1000u) +
                              static_cast<std::uint64_t>(static_cast<double>(group * 2 + s) * kSequenceUs * 1000.0);
      l.header.travel_mm = seq_az;
      l.points = pts;
      l.count = n;
      if (fn) fn(ctx, l);
    }
  }
  return Result::kOk;
}

}  // namespace seamstream::proto::vlp16
