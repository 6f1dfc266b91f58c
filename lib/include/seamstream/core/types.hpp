// seamstream core vocabulary: points, scanlines, status codes.
// Pure C++20, no OS calls, no heap. Safe to include from firmware.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream {

/// One measured point. Coordinates in millimetres (any unit works as long as every length in
/// Config uses the same one), intensity as delivered by the sensor, and a 32-bit tag that the core
/// carries through untouched (ground-truth labels, input ordinals, sensor ids...).
struct Point {
  float x_mm;
  float y_mm;
  float z_mm;
  float intensity;
  std::uint32_t tag;
};
static_assert(sizeof(Point) == 20, "Point is a 20-byte record");

/// A point's coordinate on axis 0 (x), 1 (y) or 2 (z), in mm.
constexpr float coord(const Point& p, unsigned axis) noexcept {
  return axis == 0 ? p.x_mm : (axis == 1 ? p.y_mm : p.z_mm);
}

/// Per-scanline header. One laser profile, one row of an organized cloud, or one lidar firing.
struct ScanlineHeader {
  std::uint32_t sensor_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp_ns = 0;
  double travel_mm = 0.0;  ///< encoder position along the travel axis (informational)
  std::uint32_t flags = 0;
};

/// A view of one scanline's points. The points are only read during the call they are passed to.
struct Scanline {
  ScanlineHeader header;
  const Point* points = nullptr;
  std::size_t count = 0;
};

/// True when no coordinate is NaN or inf: x * 0 is 0 for finite x and NaN otherwise (IEEE 754; the
/// core is never built with -ffast-math). Branch-free.
inline bool is_finite(const Point& p) noexcept {
  return p.x_mm * 0.0f + p.y_mm * 0.0f + p.z_mm * 0.0f == 0.0f;
}

/// Class of the cell that kept a point.
enum class PointClass : std::uint8_t { kFlat = 0, kSteep = 1 };

/// Status codes of the core. Nothing in the core throws.
enum class Status : std::uint8_t {
  kOk = 0,
  kBadArgument,      ///< a null pointer, a count over the budget, a nonsensical option
  kBufferTooSmall,   ///< the memory handed in is smaller than required_bytes()
  kMisaligned,       ///< the memory handed in is not aligned to kArenaAlignment
  kBadState,         ///< call out of order (push after finish, ...)
  kOutputFull,       ///< an output queue lacks the room the call may fill: poll first
  kEmpty,            ///< nothing to poll
};

/// Human-readable name of a status code (static storage).
const char* status_name(Status s) noexcept;

}  // namespace seamstream
