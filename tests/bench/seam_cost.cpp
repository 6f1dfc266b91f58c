// The seam stage's cost and results over a simulated scan, for callgrind (instructions a profile)
// and for checking that a change to lib/seam/ leaves the results bit for bit (CRC-32Cs of every
// joint's and every vertex's fields). docs/algorithm.md, "The seam stage's cost":
//   build/bin/seamstream_seam_cost --points-per-profile 1280
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null
//     --toggle-collect='seamstream::pipeline::SeamStage::joints*'
//     --toggle-collect='seamstream::pipeline::SeamStage::track*'
//     build/bin/seamstream_seam_cost --points-per-profile 1280
// Options (each takes a value): --length-mm, --points-per-profile, --sensors, --noise-mm, --tilt-deg,
// --warp-mm, --weld-leg-mm, --convexity-mm, --root-gap-mm, --tack-every-mm, --spatter-per-m,
// --tack-leg-mm, --reflection, --step-mm, --dropout, --outlier, --seed.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/pipeline/seam_stage.hpp"
#include "sim_scan.hpp"

namespace ss = seamstream;

namespace {

template <class T>
std::uint32_t add(std::uint32_t crc, const T& v) {
  return ss::crc32c(&v, sizeof v, crc);
}

std::uint32_t crc_joint(std::uint32_t c, const ss::seam::Joint& j) {
  c = add(c, j.side);
  for (int a = 0; a < 2; ++a)
    c = add(add(add(add(add(c, j.root[a]), j.toe_flange[a]), j.toe_web[a]), j.n_flange[a]), j.n_web[a]);
  c = add(add(add(add(add(c, j.leg_flange_mm), j.leg_web_mm), j.convexity_mm), j.root_gap_mm), j.noise_mm);
  c = add(add(add(add(c, j.travel_mm), j.quality), j.reasons), j.bead_cover);
  return add(add(add(c, j.flange_points), j.web_points), j.bead_points);
}

struct Sink {
  std::uint32_t crc = 0;
  std::uint64_t vertices = 0;
  static void on(void* ctx, const ss::seam::SeamVertex& v) {
    auto* s = static_cast<Sink*>(ctx);
    std::uint32_t c = add(add(add(add(add(s->crc, v.side), v.events), v.joints), v.travel_mm), v.timestamp_ns);
    for (int a = 0; a < 3; ++a)
      c = add(add(add(add(add(c, v.root[a]), v.toe_flange[a]), v.toe_web[a]), v.dir[a]), v.tangent[a]);
    c = add(add(add(add(add(c, v.leg_flange_mm), v.leg_web_mm), v.convexity_mm), v.root_gap_mm), v.quality);
    s->crc = c;
    ++s->vertices;
  }
};

bool option(ss::SimConfig& sc, const std::string& k, const char* val) {
  const float f = std::strtof(val, nullptr);
  if (k == "--length-mm") sc.length_mm = f;
  else if (k == "--points-per-profile") sc.points_per_profile = static_cast<std::uint32_t>(std::strtoul(val, nullptr, 10));
  else if (k == "--sensors") sc.sensors = static_cast<std::uint32_t>(std::strtoul(val, nullptr, 10));
  else if (k == "--noise-mm") sc.range_noise_mm = f;
  else if (k == "--tilt-deg") sc.tilt_deg = f;
  else if (k == "--warp-mm") sc.warp_mm = f;
  else if (k == "--weld-leg-mm") sc.weld_leg_mm = f;
  else if (k == "--convexity-mm") sc.weld_convexity_mm = f;
  else if (k == "--root-gap-mm") sc.root_gap_mm = f;
  else if (k == "--tack-every-mm") sc.tack_every_mm = f;
  else if (k == "--spatter-per-m") sc.spatter_per_m = f;
  else if (k == "--reflection") sc.reflection = f;
  else if (k == "--step-mm") sc.travel_step_mm = f;
  else if (k == "--tack-leg-mm") sc.tack_leg_mm = f;
  else if (k == "--dropout") sc.dropout = f;
  else if (k == "--outlier") sc.outlier = f;
  else if (k == "--seed") sc.seed = std::strtoull(val, nullptr, 10);
  else return false;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  ss::SimConfig sc;
  sc.length_mm = 100.0f;
  for (int i = 1; i < argc; i += 2) {
    if (i + 1 >= argc || !option(sc, argv[i], argv[i + 1])) {
      std::fprintf(stderr, "seamstream_seam_cost: unknown option or missing value: %s (see the file's head)\n", argv[i]);
      return 2;
    }
  }
  const bench::SimScan scan = bench::sim_scan(sc);
  ss::pipeline::SeamStageConfig cfg;
  cfg.max_points = 4096;
  const std::size_t need = ss::pipeline::SeamStage::required_bytes(cfg);
  std::unique_ptr<unsigned char[]> mem(new unsigned char[need + ss::kArenaAlignment]);
  Sink sink;
  ss::Status st;
  ss::pipeline::SeamStage* stage =
      ss::pipeline::SeamStage::create(cfg, ss::align_up(mem.get(), ss::kArenaAlignment), need, &Sink::on, &sink, &st);
  if (stage == nullptr) {
    std::fprintf(stderr, "seamstream_seam_cost: the seam stage was not created\n");
    return 1;
  }
  // profile()'s two halves (SeamStage::profile is joints() then track()), so the joints are seen.
  std::uint32_t crc_joints = 0;
  std::uint64_t points = 0, joints = 0;
  for (const ss::Scanline& l : scan.lines) {
    ss::seam::Joint j[ss::seam::JointExtractor::kMaxJoints];
    const int k = stage->joints(l.points, l.count, j);
    for (int q = 0; q < k; ++q) {
      crc_joints = crc_joint(crc_joints, j[q]);
      stage->track(j[q], l.header.timestamp_ns);
    }
    points += l.count;
    joints += static_cast<std::uint64_t>(k);
  }
  stage->flush();
  std::printf("profiles=%zu points=%llu joints=%llu vertices=%llu crc_joints=%08x crc_vertices=%08x\n", scan.lines.size(),
              static_cast<unsigned long long>(points), static_cast<unsigned long long>(joints),
              static_cast<unsigned long long>(sink.vertices), crc_joints, sink.crc);
  return 0;
}
