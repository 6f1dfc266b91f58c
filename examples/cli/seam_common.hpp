// What seam, run --seam and receive --seam-out share: the seam stage in its own arena, and the
// seam CSV (docs/seam.md).
#pragma once

#include <cstdio>
#include <functional>
#include <memory>
#include <string>

#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"

namespace cli {

/// The joint extractor and the seam tracker over one arena; vertices go to `on_vertex`.
class SeamStage {
 public:
  SeamStage(const seamstream::seam::JointConfig& jc, const seamstream::seam::TrackerConfig& tc, std::uint32_t max_points,
            std::function<void(const seamstream::seam::SeamVertex&)> on_vertex);
  /// One profile; returns how many joints it gave.
  int profile(const seamstream::Point* pts, std::size_t n, std::uint64_t timestamp_ns);
  void flush() { tr_.flush(); }
  void set_transform(const float* m16) { tr_.set_transform(m16); }
  const seamstream::seam::TrackerStats& stats() const { return tr_.stats(); }
  std::uint64_t profiles = 0, with_joint = 0;
  double extract_seconds = 0;

 private:
  static void on(void* ctx, const seamstream::seam::SeamVertex& v);
  std::unique_ptr<unsigned char[]> mem_;
  seamstream::seam::JointExtractor ex_;
  seamstream::seam::SeamTracker tr_;
  std::function<void(const seamstream::seam::SeamVertex&)> out_;
};

/// The seam CSV: a header row, then a row a vertex (coordinates in the file's unit: times from_mm).
void write_seam_header(std::FILE* f);
void write_seam_row(std::FILE* f, const seamstream::seam::SeamVertex& v, float from_mm = 1.0f);

/// A 4 x 4 rigid transform from a text file (16 numbers, row-major, '#' comments); dies naming
/// what is wrong.
std::vector<float> read_transform(const std::string& path, const char* who);

}  // namespace cli
