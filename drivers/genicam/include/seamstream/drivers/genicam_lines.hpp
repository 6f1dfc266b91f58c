// What the frames of a GenICam source become: 3-D profiler lines (each Coord3D_C16 or
// Coord3D_ABC32f row one profile, through the camera's Scan3dCoordinateScale / Offset) and the
// chunk data of a buffer (the encoder count a line carries). No Aravis here: these work on bytes,
// so the tests can hand them crafted buffers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "seamstream/core/types.hpp"
#include "seamstream/drivers/genicam_source.hpp"

namespace seamstream::drivers {

/// The chunk with this id in a GigE Vision / USB3 Vision chunk payload: the chunks are laid out
/// back to back, each its data followed by its id and data length (4 bytes each, big-endian for
/// GigE Vision, little-endian for USB3 Vision), read from the end of the buffer. False when the id
/// is absent or the layout is broken (a length that reaches before the buffer's start).
bool find_chunk(const std::uint8_t* buf, std::size_t n, std::uint32_t id, bool big_endian, const std::uint8_t** data,
                std::size_t* len) noexcept;
/// An unsigned integer chunk of 1..8 bytes in the payload's byte order.
bool chunk_integer(const std::uint8_t* data, std::size_t len, bool big_endian, std::uint64_t* out) noexcept;

struct Scan3dConfig {
  Scan3dAxis a, b, c;         ///< the camera's scale and offset per coordinate
  bool has_invalid = false;   ///< the camera flags invalid data
  double invalid_value = 0.0; ///< Scan3dInvalidDataValue (compared with the raw C16 value, or the ABC32f C)
  double step_mm = 0.0;       ///< travel per line, when no encoder count comes in the chunks
  std::uint32_t encoder_chunk = 0;  ///< chunk id of the line's encoder count; 0: none
  double encoder_mm = 0.0;    ///< travel per encoder count
  bool chunks_big_endian = true;
};

struct Scan3dStats {
  std::uint64_t lines = 0;            ///< profiles made
  std::uint64_t points = 0;           ///< finite points
  std::uint64_t invalid = 0;          ///< Scan3dInvalidDataValue (or a non-finite ABC32f C): non-finite points
  std::uint64_t encoder_lines = 0;    ///< lines whose travel came from the encoder chunk
  std::uint64_t encoder_missing = 0;  ///< frames with encoder_chunk set but no such chunk (travel from step_mm)
  std::uint64_t frames_refused = 0;   ///< frames too short for their width x height, or wider than max_width
};

/// A frame's rows to scanlines, in memory fixed at construction (the widest row it takes).
class Scan3dLines {
 public:
  Scan3dLines(const Scan3dConfig& cfg, std::uint32_t max_width);
  /// Calls fn(ctx, scanline) for each row of the frame. The line index is frame_index x height +
  /// row (lost frames keep their lines' place); travel = step_mm x line index, or the encoder
  /// count's (relative to the first frame's) x encoder_mm when the chunk is there.
  template <class Fn>
  void frame(const GenicamFrame& f, Fn&& fn) {
    if (!begin(f)) return;
    for (std::uint32_t r = 0; r < f.height; ++r) fn(row(f, r));
  }
  const Scan3dStats& stats() const noexcept { return st_; }

 private:
  bool begin(const GenicamFrame& f) noexcept;
  const Scanline& row(const GenicamFrame& f, std::uint32_t r) noexcept;
  Scan3dConfig cfg_;
  std::uint32_t max_width_;
  std::vector<Point> pts_;
  Scanline l_{};
  Scan3dStats st_{};
  bool have_count0_ = false, use_encoder_ = false;
  std::uint64_t count0_ = 0, count_ = 0;
};

}  // namespace seamstream::drivers
