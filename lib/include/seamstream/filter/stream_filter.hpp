// Paper 003's filters in the stream (issue #13), in front of the simplifier: pass-through limits
// per axis, and statistical outlier removal with the scan grid for neighbours. Fixed memory (three
// scanlines and one line of distances, laid out at init), no heap, bounded work per scanline.
//
// Outliers as PCL's StatisticalOutlierRemoval defines them (a point whose mean distance to its k
// nearest neighbours is above mean + mult x the standard deviation of those means), with two
// departures a stream needs (docs/filters.md):
//  * the neighbours are sought among the points of the same and the two adjacent scanlines of the
//    same sensor, within k / 2 + 2 places of the point's own place along the line (a scan is a
//    grid: its nearest points are there), not in a k-d tree over the whole cloud;
//  * the mean and the deviation are running ones (Welford) over every point decided so far and
//    its own scanline, not over the whole cloud: the first scanlines are judged on fewer points;
//    and a mean distance beyond ten times the running mean enters them as ten times it (on the
//    grid a far return's neighbours are its neighbouring rays' surface points, farther than the
//    whole cloud's nearest, and a few of them would lift the threshold for every point).
// A scanline is decided when the next one arrives (its neighbours on both sides), so the filter
// holds one scanline back; flush() decides the last. Points with a NaN or infinite coordinate go
// through untouched (the simplifier counts them) and are never anyone's neighbour.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/types.hpp"

namespace seamstream::filter {

struct Limit {
  std::uint8_t axis = 0;  ///< 0 x, 1 y, 2 z
  float lo = 0, hi = 0;   ///< kept: lo <= coordinate <= hi
};

struct StreamFilterConfig {
  static constexpr unsigned kMaxLimits = 6;
  Limit limits[kMaxLimits];
  unsigned n_limits = 0;
  unsigned sor_k = 0;        ///< neighbours for the outlier test; 0: off (1..64)
  float sor_mult = 1.0f;     ///< standard deviations above the mean
  std::uint32_t max_scanline = 4096;  ///< longer scanlines: the rest of the points go through untested
  std::uint32_t max_sensors = 2;      ///< scanlines of each sensor are neighbours only of that sensor's; ids beyond: untested
};

struct StreamFilterStats {
  std::uint64_t in = 0, out = 0;
  std::uint64_t outside = 0;   ///< outside a pass-through limit
  std::uint64_t outliers = 0;  ///< statistical outliers
  std::uint64_t untested = 0;  ///< beyond max_scanline, or with fewer than k finite neighbours: kept
  double mean = 0, stddev = 0; ///< the running statistics of the mean distances
  bool balanced() const { return in == out + outside + outliers; }
};

/// Receives each filtered scanline (its points valid during the call).
using LineFn = void (*)(void* ctx, const Scanline& line);

class StreamFilter {
 public:
  /// Bytes init() needs; 0 when the configuration is unusable.
  static std::size_t required_bytes(const StreamFilterConfig& cfg) noexcept;
  /// mem 16-byte aligned, len >= required_bytes(cfg). False when not.
  [[nodiscard]] bool init(void* mem, std::size_t len, const StreamFilterConfig& cfg, LineFn fn, void* ctx) noexcept;
  /// One scanline in; the one before it (or this one, without the outlier test) goes out. O(n k).
  void push(const Scanline& l) noexcept;
  /// Decides and hands on the scanline held back.
  void flush() noexcept;
  const StreamFilterStats& stats() const noexcept { return st_; }

 private:
  struct Line {
    ScanlineHeader header;
    Point* pts = nullptr;
    std::uint32_t n = 0;
    bool used = false;
  };
  void decide(const Line* prev, Line& cur, const Line* next) noexcept;
  bool inside(const Point& p) const noexcept;
  void pass_on(const Scanline& l, bool untested) noexcept;
  float mean_distance(const Line* lines[3], const Point& p, std::uint32_t i, std::uint32_t n, bool* full) const noexcept;
  StreamFilterConfig cfg_{};
  LineFn fn_ = nullptr;
  void* ctx_ = nullptr;
  static constexpr std::uint32_t kMaxSensors = 8;
  Line ring_[kMaxSensors][3];
  unsigned head_[kMaxSensors] = {};  // ring_[s][head_[s]] is sensor s's newest line
  float* dist_ = nullptr;
  Point* out_ = nullptr;
  StreamFilterStats st_{};
  double count_ = 0, m_ = 0, m2_ = 0;  // Welford
};

}  // namespace seamstream::filter
