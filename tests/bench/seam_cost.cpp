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
// --tack-leg-mm, --reflection, --step-mm, --dropout, --outlier, --seed; and the joint extractor's
// --band-mm, --window-mm, --max-leg-mm, --angle-gate-deg, --hypotheses, --joint-seed.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "../lib/seam_crc.hpp"
#include "seamstream/host/sim.hpp"
#include "sim_scan.hpp"

namespace ss = seamstream;

namespace {

bool option(ss::SimConfig& sc, ss::seam::JointConfig& jc, const std::string& k, const char* val) {
  const float f = std::strtof(val, nullptr);
  if (k == "--band-mm") jc.band_mm = f;  // the joint extractor's configuration (JointConfig)
  else if (k == "--window-mm") jc.window_mm = f;
  else if (k == "--max-leg-mm") jc.max_leg_mm = f;
  else if (k == "--angle-gate-deg") jc.angle_gate_deg = f;
  else if (k == "--hypotheses") jc.hypotheses = static_cast<std::uint32_t>(std::strtoul(val, nullptr, 10));
  else if (k == "--joint-seed") jc.seed = std::strtoull(val, nullptr, 10);
  else if (k == "--length-mm") sc.length_mm = f;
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
  ss::seam::JointConfig jc;
  sc.length_mm = 100.0f;
  for (int i = 1; i < argc; i += 2) {
    if (i + 1 >= argc || !option(sc, jc, argv[i], argv[i + 1])) {
      std::fprintf(stderr, "seamstream_seam_cost: unknown option or missing value: %s (see the file's head)\n", argv[i]);
      return 2;
    }
  }
  const bench::SimScan scan = bench::sim_scan(sc);
  const ss::test::SeamCrcs r = ss::test::seam_crcs(scan.lines.data(), scan.lines.size(), jc);
  if (!r.ok) {
    std::fprintf(stderr, "seamstream_seam_cost: the seam stage was not created\n");
    return 1;
  }
  std::printf("profiles=%llu points=%llu joints=%llu vertices=%llu crc_joints=%08x crc_vertices=%08x\n",
              static_cast<unsigned long long>(r.profiles), static_cast<unsigned long long>(r.points),
              static_cast<unsigned long long>(r.joints), static_cast<unsigned long long>(r.vertices), r.crc_joints,
              r.crc_vertices);
  return 0;
}
