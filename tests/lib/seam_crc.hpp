// The seam stage's results as CRC-32Cs of every joint's and every vertex's fields (not their
// bytes: the structs have padding), over a scan's profiles through one SeamStage with the default
// configuration (or a joint configuration given). The cost driver (tests/bench/seam_cost.cpp) prints them; SeamJoint.SameBitsAsBefore
// pins them.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/core/types.hpp"
#include "seamstream/pipeline/seam_stage.hpp"

namespace seamstream::test {

struct SeamCrcs {
  std::uint64_t profiles = 0, points = 0, joints = 0, vertices = 0;
  std::uint32_t crc_joints = 0, crc_vertices = 0;
  bool ok = false;  // the stage was created
};

namespace seam_crc_detail {
template <class T>
std::uint32_t add(std::uint32_t crc, const T& v) {
  return crc32c(&v, sizeof v, crc);
}

inline std::uint32_t joint(std::uint32_t c, const seam::Joint& j) {
  c = add(c, j.side);
  for (int a = 0; a < 2; ++a)
    c = add(add(add(add(add(c, j.root[a]), j.toe_flange[a]), j.toe_web[a]), j.n_flange[a]), j.n_web[a]);
  c = add(add(add(add(add(c, j.leg_flange_mm), j.leg_web_mm), j.convexity_mm), j.root_gap_mm), j.noise_mm);
  c = add(add(add(add(c, j.travel_mm), j.quality), j.reasons), j.bead_cover);
  return add(add(add(c, j.flange_points), j.web_points), j.bead_points);
}

inline void vertex(void* ctx, const seam::SeamVertex& v) {
  auto* s = static_cast<SeamCrcs*>(ctx);
  std::uint32_t c = add(add(add(add(add(s->crc_vertices, v.side), v.events), v.joints), v.travel_mm), v.timestamp_ns);
  for (int a = 0; a < 3; ++a)
    c = add(add(add(add(add(c, v.root[a]), v.toe_flange[a]), v.toe_web[a]), v.dir[a]), v.tangent[a]);
  c = add(add(add(add(add(c, v.leg_flange_mm), v.leg_web_mm), v.convexity_mm), v.root_gap_mm), v.quality);
  s->crc_vertices = c;
  ++s->vertices;
}
}  // namespace seam_crc_detail

/// The profiles lines[0, n) through a SeamStage (the joint configuration jc, the tracker's default,
/// up to 4,096 points a profile) as profile() takes them: joints(), then each joint to track();
/// then flush().
inline SeamCrcs seam_crcs(const Scanline* lines, std::size_t n, const seam::JointConfig& jc = {}) {
  SeamCrcs r;
  pipeline::SeamStageConfig cfg;
  cfg.joint = jc;
  cfg.max_points = 4096;
  const std::size_t need = pipeline::SeamStage::required_bytes(cfg);
  std::unique_ptr<unsigned char[]> mem(new unsigned char[need + kArenaAlignment]);
  Status st;
  pipeline::SeamStage* stage =
      pipeline::SeamStage::create(cfg, align_up(mem.get(), kArenaAlignment), need, &seam_crc_detail::vertex, &r, &st);
  if (stage == nullptr) return r;
  for (std::size_t i = 0; i < n; ++i) {
    seam::Joint j[seam::JointExtractor::kMaxJoints];
    const int k = stage->joints(lines[i].points, lines[i].count, j);
    for (int q = 0; q < k; ++q) {
      r.crc_joints = seam_crc_detail::joint(r.crc_joints, j[q]);
      stage->track(j[q], lines[i].header.timestamp_ns);
    }
    r.points += lines[i].count;
    r.joints += static_cast<std::uint64_t>(k);
  }
  stage->flush();
  r.profiles = n;
  r.ok = true;
  return r;
}

}  // namespace seamstream::test
