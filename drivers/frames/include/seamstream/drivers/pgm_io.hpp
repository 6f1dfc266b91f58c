// Binary PGM (P5) frames, 8- or 16-bit: camera frames of a line-laser profiler on disk (`sim
// --frames`, `record --source v4l2:`, `run --source frames:`, `laser-line`, `calibrate-plane`).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace seamstream::drivers {

struct Pgm {
  std::uint32_t width = 0, height = 0;
  std::uint32_t maxval = 0;
  std::vector<std::uint8_t> data;  ///< 8-bit, or 16-bit little endian (the file is big endian)
  std::uint8_t bytes_per_pixel() const noexcept { return maxval > 255 ? 2 : 1; }
};

/// Reads a binary PGM, comments in the header allowed; false with *err naming the file and what is wrong
/// (not P5, no valid width / height / maxval, truncated pixels).
bool read_pgm(const std::string& path, Pgm* out, std::string* err);

/// Writes pixels (8-bit, or 16-bit little endian when maxval > 255) as a binary PGM, through a
/// temporary file renamed into place: nothing half-written. false with *err.
bool write_pgm(const std::string& path, std::uint32_t width, std::uint32_t height, std::uint32_t maxval,
               const std::uint8_t* pixels, std::string* err);

}  // namespace seamstream::drivers
