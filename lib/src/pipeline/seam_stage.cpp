#include "seamstream/pipeline/seam_stage.hpp"

#include <new>

namespace seamstream::pipeline {

// One layout for required_bytes and create: with s null it only counts.
void SeamStage::lay(ArenaLayout& a, SeamStage* s, const SeamStageConfig& cfg) noexcept {
  seam::JointExtractor ex;
  seam::SeamTracker tr;
  (s ? s->ex_ : ex).layout(a, cfg.max_points);
  (s ? s->tr_ : tr).layout(a, cfg.tracker.capacity);
}

std::size_t SeamStage::required_bytes(const SeamStageConfig& cfg) noexcept {
  if (cfg.max_points == 0 || cfg.tracker.capacity == 0) return 0;
  ArenaLayout a;
  (void)a.take<SeamStage>(1);
  lay(a, nullptr, cfg);
  return a.bytes();
}

SeamStage* SeamStage::create(const SeamStageConfig& cfg, void* arena, std::size_t bytes, seam::SeamTracker::EmitFn emit,
                             void* ctx, Status* status, SeamStagePart* part) noexcept {
  Status dummy;
  SeamStagePart dummy_part;
  Status& st = status ? *status : dummy;
  SeamStagePart& why = part ? *part : dummy_part;
  why = SeamStagePart::kMemory;
  const std::size_t need = required_bytes(cfg);
  if (need == 0 || arena == nullptr) return st = Status::kBadArgument, nullptr;
  if (!arena_aligned(arena)) return st = Status::kMisaligned, nullptr;
  if (bytes < need) return st = Status::kBufferTooSmall, nullptr;
  ArenaLayout a(arena);
  SeamStage* s = new (a.take<SeamStage>(1)) SeamStage();
  lay(a, s, cfg);
  why = SeamStagePart::kJoint;
  if ((st = s->ex_.configure(cfg.joint)) != Status::kOk) return nullptr;
  why = SeamStagePart::kTracker;
  if ((st = s->tr_.configure(cfg.tracker, emit, ctx)) != Status::kOk) return nullptr;
  why = SeamStagePart::kNone;
  return s;
}

int SeamStage::joints(const Point* pts, std::size_t n, seam::Joint out[seam::JointExtractor::kMaxJoints]) noexcept {
  const std::uint64_t before = ex_.truncated();
  const int k = ex_.extract(pts, n, out);
  st_.points_truncated += ex_.truncated() - before;
  ++st_.profiles;
  st_.profiles_with_joint += k > 0 ? 1u : 0u;
  return k;
}

void SeamStage::track(const seam::Joint& j, std::uint64_t timestamp_ns) noexcept {
  ++st_.joints;
  tr_.add(j, timestamp_ns);
}

int SeamStage::profile(const Point* pts, std::size_t n, std::uint64_t timestamp_ns) noexcept {
  seam::Joint j[seam::JointExtractor::kMaxJoints];
  const int k = joints(pts, n, j);
  for (int i = 0; i < k; ++i) track(j[i], timestamp_ns);
  return k;
}

}  // namespace seamstream::pipeline
