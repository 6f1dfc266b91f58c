// The seam stage measured against the simulator's true seam (host-side: allocates).
//
// A simulated scan streams through the joint extractor and the seam tracker, from the raw
// profiles or from the cloud the simplifier kept of them (the robot side: the kept points grouped
// back into their profiles). Every vertex is compared with SimSeamTruth at its travel position.
#pragma once

#include <cstdint>
#include <vector>

#include "seamstream/host/sim.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"

namespace seamstream {

struct SeamEvalOptions {
  seam::JointConfig joint{};
  seam::TrackerConfig tracker{};
  float target_keep = 0.0f;  ///< > 0: the seam from the simplifier's kept cloud at this keep rate
  /// The kept cloud's profiles: its points pooled in slices this thick along travel (a reduced
  /// cloud keeps too few points of each profile's plates for a profile alone).
  float slice_mm = 1.0f;
};

struct SeamEval {
  Status status = Status::kOk;  ///< not kOk: the seam stage refused the options (nothing else is set)
  std::uint64_t profiles = 0, joints = 0, vertices = 0;
  double root_rms_mm = 0, root_max_mm = 0;
  double toe_rms_mm = 0, toe_max_mm = 0;  ///< both toes
  double leg_rms_mm = 0;
  /// Per side (0: -1, 1: +1): vertices expected (the sides a sensor sees), and those within
  /// 0.5 mm of the true root.
  std::uint64_t expected[2] = {0, 0}, covered[2] = {0, 0};
  std::uint64_t tack_vertices = 0, tack_true = 0, tack_found = 0;  ///< tack events, true tacks, both
  std::uint64_t lost = 0;
  double kept_rate = 1.0;           ///< points kept (from the reduced cloud)
  double extract_ns_per_profile = 0;  ///< the seam stage (extractor and tracker), on this machine
  double coverage() const {
    const std::uint64_t e = expected[0] + expected[1];
    return e ? static_cast<double>(covered[0] + covered[1]) / static_cast<double>(e) : 0.0;
  }
  std::vector<seam::SeamVertex> seam;  ///< every vertex, in emission order
};

SeamEval evaluate_seam(const SimConfig& sim, const SeamEvalOptions& o);

}  // namespace seamstream
