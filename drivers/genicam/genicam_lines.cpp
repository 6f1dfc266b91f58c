// 3-D profiler lines and chunk data. See genicam_lines.hpp.
#include "seamstream/drivers/genicam_lines.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace seamstream::drivers {

namespace {
std::uint32_t load32(const std::uint8_t* p, bool big) noexcept {
  return big ? (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3]
             : (std::uint32_t{p[3]} << 24) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[1]} << 8) | p[0];
}
}  // namespace

bool find_chunk(const std::uint8_t* buf, std::size_t n, std::uint32_t id, bool big_endian, const std::uint8_t** data,
                std::size_t* len) noexcept {
  if (buf == nullptr) return false;
  std::size_t end = n;
  while (end >= 8) {
    const std::uint32_t cid = load32(buf + end - 8, big_endian);
    const std::uint32_t size = load32(buf + end - 4, big_endian);
    if (size > end - 8) return false;  // reaches before the buffer: not a chunk layout
    const std::size_t start = end - 8 - size;
    if (cid == id) {
      *data = buf + start;
      *len = size;
      return true;
    }
    end = start;
  }
  return false;
}

bool chunk_integer(const std::uint8_t* data, std::size_t len, bool big_endian, std::uint64_t* out) noexcept {
  if (data == nullptr || len == 0 || len > 8) return false;
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < len; ++i) {
    const std::uint8_t b = big_endian ? data[i] : data[len - 1 - i];
    v = (v << 8) | b;
  }
  *out = v;
  return true;
}

Scan3dLines::Scan3dLines(const Scan3dConfig& cfg, std::uint32_t max_width) : cfg_(cfg), max_width_(max_width), pts_(max_width) {}

bool Scan3dLines::begin(const GenicamFrame& f) noexcept {
  const std::size_t bpp = f.pixel_format == kPixelCoord3dAbc32f ? 12 : 2;
  if ((f.pixel_format != kPixelCoord3dC16 && f.pixel_format != kPixelCoord3dAbc32f) || f.width > max_width_ ||
      f.bytes < std::size_t{f.width} * f.height * bpp) {
    ++st_.frames_refused;
    return false;
  }
  use_encoder_ = false;
  if (cfg_.encoder_chunk != 0) {
    const std::uint8_t* d = nullptr;
    std::size_t len = 0;
    std::uint64_t count = 0;
    if (f.has_chunks && find_chunk(f.raw, f.raw_bytes, cfg_.encoder_chunk, cfg_.chunks_big_endian, &d, &len) &&
        chunk_integer(d, len, cfg_.chunks_big_endian, &count)) {
      if (!have_count0_) {
        have_count0_ = true;
        count0_ = count;
      }
      count_ = count;
      use_encoder_ = true;
    } else {
      ++st_.encoder_missing;
    }
  }
  return true;
}

const Scanline& Scan3dLines::row(const GenicamFrame& f, std::uint32_t r) noexcept {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::uint64_t line = f.frame_index * f.height + r;
  double travel = cfg_.step_mm * static_cast<double>(line);
  if (use_encoder_)
    travel = cfg_.encoder_mm * static_cast<double>(static_cast<std::int64_t>(count_ - count0_)) + cfg_.step_mm * r;
  const Scan3dAxis& a = cfg_.a;
  const Scan3dAxis& b = cfg_.b;
  const Scan3dAxis& c = cfg_.c;
  for (std::uint32_t col = 0; col < f.width; ++col) {
    Point p{};
    p.tag = col;
    bool invalid = false;
    if (f.pixel_format == kPixelCoord3dC16) {
      std::uint16_t raw = 0;
      std::memcpy(&raw, f.data + (std::size_t{r} * f.width + col) * 2, 2);  // GenICam pixel data: little-endian
      invalid = cfg_.has_invalid && static_cast<double>(raw) == cfg_.invalid_value;
      // A rectified range line: A is the column, through A's scale and offset where the camera has them.
      p.y_mm = static_cast<float>(a.present ? a.offset + a.scale * col : static_cast<double>(col));
      p.z_mm = static_cast<float>(c.offset + c.scale * raw);
      p.x_mm = static_cast<float>(travel);
    } else {
      float v[3] = {0, 0, 0};
      std::memcpy(v, f.data + (std::size_t{r} * f.width + col) * 12, sizeof v);
      invalid = !std::isfinite(v[2]) || (cfg_.has_invalid && static_cast<double>(v[2]) == cfg_.invalid_value);
      p.y_mm = static_cast<float>(a.present ? a.offset + a.scale * v[0] : v[0]);
      p.x_mm = static_cast<float>(travel + (b.present ? b.offset + b.scale * v[1] : v[1]));
      p.z_mm = static_cast<float>(c.present ? c.offset + c.scale * v[2] : v[2]);
    }
    if (invalid) {
      p.x_mm = p.y_mm = p.z_mm = nan;
      ++st_.invalid;
    } else {
      ++st_.points;
    }
    pts_[col] = p;
  }
  ++st_.lines;
  if (use_encoder_) ++st_.encoder_lines;
  l_ = Scanline{};
  l_.header.sequence = static_cast<std::uint32_t>(line);
  l_.header.timestamp_ns = f.timestamp_ns;
  l_.header.travel_mm = travel;
  l_.points = pts_.data();
  l_.count = f.width;
  return l_;
}

}  // namespace seamstream::drivers
