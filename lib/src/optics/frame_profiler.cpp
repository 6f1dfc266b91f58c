// Camera frames to scanlines. See optics/frame_profiler.hpp.
#include "seamstream/optics/frame_profiler.hpp"

#include <new>

#include "seamstream/core/arena.hpp"

namespace seamstream::optics {

namespace {
struct Layout {
  FrameProfiler* self;
  unsigned char* extractor;
  LinePoint* line;
  Point* pts;
  std::size_t extractor_bytes, total;
};
Layout lay(void* base, std::uint32_t max_width) noexcept {
  ArenaLayout a(base);
  Layout l{};
  l.self = a.take<FrameProfiler>(1);
  l.extractor_bytes = LineExtractor::required_bytes(max_width);
  l.extractor = a.take<unsigned char>(l.extractor_bytes);
  l.line = a.take<LinePoint>(max_width);
  l.pts = a.take<Point>(max_width);
  l.total = a.bytes();
  return l;
}
}  // namespace

std::size_t FrameProfiler::required_bytes(std::uint32_t max_width) noexcept {
  if (max_width == 0 || LineExtractor::required_bytes(max_width) == 0) return 0;
  return lay(nullptr, max_width).total;
}

FrameProfiler* FrameProfiler::create(const LaserGeometry& geometry, std::uint32_t max_width, void* arena, std::size_t bytes,
                                     Status* status) noexcept {
  Status dummy;
  Status& st = status ? *status : dummy;
  const std::size_t need = required_bytes(max_width);
  if (need == 0 || arena == nullptr) return st = Status::kBadArgument, nullptr;
  if (!arena_aligned(arena)) return st = Status::kMisaligned, nullptr;
  if (bytes < need) return st = Status::kBufferTooSmall, nullptr;
  const Layout l = lay(arena, max_width);
  auto* p = new (l.self) FrameProfiler();
  p->geo_ = geometry;
  p->x_ = LineExtractor::create(max_width, l.extractor, l.extractor_bytes);
  if (p->x_ == nullptr) return st = Status::kBadArgument, nullptr;
  p->line_ = l.line;
  p->pts_ = l.pts;
  st = Status::kOk;
  return p;
}

const Scanline& FrameProfiler::profile(const Image& img, std::uint32_t sequence, std::uint64_t timestamp_ns,
                                       double travel_mm, std::uint32_t max_value) noexcept {
  const LineConfig lc = line_config(choice_, max_value);
  std::size_t n = 0;
  if (x_->extract(img, lc, line_)) {
    for (std::uint32_t c = 0; c < img.width; ++c) {
      if (!line_[c].valid) continue;
      Point p;
      const std::uint32_t col = c + origin_x_;  // the sensor's column: the calibration's pixel frame
      if (!geo_.triangulate(static_cast<double>(col), static_cast<double>(line_[c].row) + origin_y_, &p)) {
        ++failed_;
        continue;
      }
      p.x_mm = static_cast<float>(static_cast<double>(p.x_mm) + travel_mm);
      p.intensity = static_cast<float>(line_[c].peak);
      p.tag = col;
      pts_[n++] = p;
    }
  } else {
    ++refused_;
  }
  l_ = Scanline{};
  l_.header.sequence = sequence;
  l_.header.timestamp_ns = timestamp_ns;
  l_.header.travel_mm = travel_mm;
  l_.points = pts_;
  l_.count = n;
  return l_;
}

}  // namespace seamstream::optics
