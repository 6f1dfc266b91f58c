// What seam, run --seam and receive --seam-out share: the seam stage in its own arena, and the
// seam CSV (docs/seam.md).
#pragma once

#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/pipeline/seam_stage.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"

namespace cli {

/// lib's seam stage (pipeline/seam_stage.hpp) in memory of its own; vertices go to `on_vertex`.
class SeamStage {
 public:
  SeamStage(const seamstream::seam::JointConfig& jc, const seamstream::seam::TrackerConfig& tc, std::uint32_t max_points,
            std::function<void(const seamstream::seam::SeamVertex&)> on_vertex);
  /// One profile; returns how many joints it gave.
  int profile(const seamstream::Point* pts, std::size_t n, std::uint64_t timestamp_ns);
  /// A candidate point set's joints, neither tracked nor counted, and one joint to the tracker: the
  /// seam of a reduced cloud picks among pooled profiles, then counts the profile (count_profile).
  int joints(const seamstream::Point* pts, std::size_t n, seamstream::seam::Joint* out);
  /// One profile counted: with a joint when `joints` > 0, else without (profile() counts its own).
  void count_profile(int joints);
  void track(const seamstream::seam::Joint& j) { stage_->track(j, 0); }
  void flush() { stage_->flush(); }
  void set_transform(const float* m16) { stage_->set_transform(m16); }
  const seamstream::seam::TrackerStats& stats() const { return stage_->tracker_stats(); }
  std::uint64_t profiles = 0, with_joint = 0, without_joint = 0;  // profiles == with_joint + without_joint
  double extract_seconds = 0;

 private:
  static void on(void* ctx, const seamstream::seam::SeamVertex& v);
  std::unique_ptr<unsigned char[]> mem_;
  seamstream::pipeline::SeamStage* stage_ = nullptr;  // in mem_
  std::function<void(const seamstream::seam::SeamVertex&)> out_;
};

/// The seam CSV: a header row, then a row a vertex (coordinates in the file's unit: times from_mm).
void write_seam_header(std::FILE* f);
void write_seam_row(std::FILE* f, const seamstream::seam::SeamVertex& v, float from_mm = 1.0f);

/// What seam and inspect read a cloud file's seam with (the seam command's options, docs/seam.md).
struct SeamFileOptions {
  /// auto (cloud_units: a header's unit, else PCD metres unless over 50 units, PLY/XYZ mm), mm or m.
  std::string in, travel_axis, up, units = "auto", transform;
  double slice_mm = 0;
  double pool_mm = 0;  ///< 0: derived (a reduced cloud with profiles); otherwise this window's half-width, fixed
  seamstream::seam::TrackerConfig tc;
  seamstream::seam::JointConfig jc;
  bool quiet = false;
  bool say_units = true;  ///< the unit chosen said on stderr (inspect says its own)
};
/// The seam of a whole file: its finite points (millimetres), the seam vertices, and the counts
/// seam --stats prints.
struct SeamFileRun {
  std::vector<seamstream::seam::SeamVertex> vertices;
  std::vector<seamstream::Point> points;
  CloudUnits units;  ///< the file's unit and why (the points are in mm)
  std::uint64_t points_in = 0, nonfinite = 0, profiles = 0, with_joint = 0, without_joint = 0, joints = 0;
  bool slices = false, organized = false;
  double slice = 0;
  /// A reduced cloud with profiles: each profile's joint from its neighbours within pool_mm of it
  /// (the widest a chosen joint came from), moved along the seam into its plane; pooled_wider: the
  /// profiles that tried a wider window than the narrowest (never with --pool-mm). gated (pooled,
  /// or slices): off_track counts the joints of the chosen candidates more than 1 mm off the seam's
  /// track, dropped.
  bool pooled = false, gated = false;
  double pool_mm = 0;
  std::uint64_t pooled_wider = 0, off_track = 0;
  unsigned travel_axis = 0;
  std::string axis_source;
  seamstream::seam::TrackerStats stats;
  double extract_seconds = 0;
  seamstream::seam::TrackerConfig tc;
};
/// Reads the file whole, groups it into profiles (its scanlines, or slices), and runs the seam
/// stage over them; dies with the reader's message on a bad file.
SeamFileRun seam_of_file(const SeamFileOptions& o);
const char* axis_name(unsigned a);

/// A 4 x 4 rigid transform from a text file (16 numbers, row-major, '#' comments); dies naming
/// what is wrong.
std::vector<float> read_transform(const std::string& path, const char* who);

}  // namespace cli
