// The seam stage: the joint extractor (a T-joint in each raw profile) and the seam tracker (a
// vertex every step of travel) over one piece of the caller's arena, configured once. The one
// assembly of the two that the pipeline, the C ABI (ss_seam_*), the CLI (seam, run --seam,
// inspect) and the host evaluation (host/seam_eval) share.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/types.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"

namespace seamstream::pipeline {

struct SeamStageConfig {
  seam::JointConfig joint{};
  seam::TrackerConfig tracker{};  ///< tracker.capacity: joints held for a vertex's window
  std::uint32_t max_points = 2048;  ///< longest profile the extractor reads (the rest: truncated)
};

struct SeamStageStats {
  std::uint64_t profiles = 0, profiles_with_joint = 0;
  std::uint64_t joints = 0;            ///< joints extracted (each a side)
  std::uint64_t points_truncated = 0;  ///< profile points past max_points, not looked at
};

/// Which part of the configuration create() refused (the caller's message).
enum class SeamStagePart : std::uint8_t { kNone, kJoint, kTracker, kMemory };

class SeamStage {
 public:
  /// Bytes create() needs (the stage itself included); 0 when max_points or the capacity is 0.
  [[nodiscard]] static std::size_t required_bytes(const SeamStageConfig& cfg) noexcept;
  /// The stage in `arena` (aligned to kArenaAlignment, at least required_bytes()); vertices go to
  /// `emit`. Null with *status (and *part, when given) saying why.
  [[nodiscard]] static SeamStage* create(const SeamStageConfig& cfg, void* arena, std::size_t bytes,
                                         seam::SeamTracker::EmitFn emit, void* ctx, Status* status,
                                         SeamStagePart* part = nullptr) noexcept;

  /// One raw profile: its joints to the tracker. Returns how many joints it gave (0..2).
  int profile(const Point* pts, std::size_t n, std::uint64_t timestamp_ns) noexcept;
  /// profile()'s two halves, for a caller that chooses among a profile's candidate point sets (the
  /// seam of a reduced cloud pools neighbouring profiles): the joints of `pts` into out[] (counted as
  /// a profile; nothing goes to the tracker), and one joint to the tracker.
  int joints(const Point* pts, std::size_t n, seam::Joint out[seam::JointExtractor::kMaxJoints]) noexcept;
  void track(const seam::Joint& j, std::uint64_t timestamp_ns) noexcept;
  /// The vertices still due (the end of the scan), then ready for a new one.
  void flush() noexcept { tr_.flush(); }
  /// A 4 x 4 row-major rigid transform applied to every vertex (null: none).
  void set_transform(const float* m16) noexcept { tr_.set_transform(m16); }

  const SeamStageStats& stats() const noexcept { return st_; }
  const seam::TrackerStats& tracker_stats() const noexcept { return tr_.stats(); }
  const seam::TrackerConfig& tracker_config() const noexcept { return tr_.config(); }

 private:
  SeamStage() = default;
  static void lay(ArenaLayout& a, SeamStage* s, const SeamStageConfig& cfg) noexcept;
  seam::JointExtractor ex_;
  seam::SeamTracker tr_;
  SeamStageStats st_{};
};

}  // namespace seamstream::pipeline
