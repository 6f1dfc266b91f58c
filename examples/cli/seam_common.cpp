#include "seam_common.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/core/arena.hpp"

namespace cli {

SeamStage::SeamStage(const ss::seam::JointConfig& jc, const ss::seam::TrackerConfig& tc, std::uint32_t max_points,
                     std::function<void(const ss::seam::SeamVertex&)> on_vertex)
    : out_(std::move(on_vertex)) {
  ss::ArenaLayout count;
  ex_.layout(count, max_points);
  tr_.layout(count, tc.capacity);
  mem_.reset(new unsigned char[count.bytes() + ss::kArenaAlignment]);
  ss::ArenaLayout lay(ss::align_up(mem_.get(), ss::kArenaAlignment));
  ex_.layout(lay, max_points);
  tr_.layout(lay, tc.capacity);
  if (ex_.configure(jc) != ss::Status::kOk) die("seam: the joint options are out of range");
  if (tr_.configure(tc, &SeamStage::on, this) != ss::Status::kOk) die("seam: --window-mm must be at least --seam-step-mm");
}

void SeamStage::on(void* ctx, const ss::seam::SeamVertex& v) { static_cast<SeamStage*>(ctx)->out_(v); }

int SeamStage::profile(const ss::Point* pts, std::size_t n, std::uint64_t timestamp_ns) {
  ss::seam::Joint jt[ss::seam::JointExtractor::kMaxJoints];
  const auto t0 = Clock::now();
  const int k = ex_.extract(pts, n, jt);
  extract_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  ++profiles;
  with_joint += k > 0 ? 1u : 0u;
  for (int q = 0; q < k; ++q) tr_.add(jt[q], timestamp_ns);
  return k;
}

constexpr const char* kHeader =
    "side,travel_mm,timestamp_ns,x,y,z,toe_flange_x,toe_flange_y,toe_flange_z,toe_web_x,toe_web_y,toe_web_z,"
    "leg_flange_mm,leg_web_mm,root_gap_mm,dir_x,dir_y,dir_z,quality,event,tangent_x,tangent_y,tangent_z,convexity_mm,joints\n";

void write_seam_header(std::FILE* f) { std::fputs(kHeader, f); }

void write_seam_row(std::FILE* f, const ss::seam::SeamVertex& v, float from_mm) {
  char ev[64];
  ss::seam::seam_event_names(v.events, ev, sizeof ev);
  std::fprintf(f, "%d,%.4f,%llu", v.side, v.travel_mm, static_cast<unsigned long long>(v.timestamp_ns));
  if (v.joints == 0) {  // an event with no geometry (lost, a late end): 16 empty fields, the event, 4 empty
    std::fprintf(f, "%s,%s,,,,,0\n", std::string(16, ',').c_str(), ev);
    return;
  }
  auto p3 = [&](const float* p) {
    for (int i = 0; i < 3; ++i) std::fprintf(f, ",%.4f", static_cast<double>(p[i] * from_mm));
  };
  p3(v.root);
  p3(v.toe_flange);
  p3(v.toe_web);
  std::fprintf(f, ",%.4f,%.4f,", static_cast<double>(v.leg_flange_mm), static_cast<double>(v.leg_web_mm));
  if (!std::isnan(v.root_gap_mm)) std::fprintf(f, "%.4f", static_cast<double>(v.root_gap_mm));
  for (float d : v.dir) std::fprintf(f, ",%.5f", static_cast<double>(d));
  std::fprintf(f, ",%.3f,%s", static_cast<double>(v.quality), ev);
  for (float d : v.tangent) std::fprintf(f, ",%.5f", static_cast<double>(d));
  std::fprintf(f, ",%.4f,%u\n", static_cast<double>(v.convexity_mm), v.joints);
}

// A 4 x 4 rigid transform from a text file (16 numbers, row-major, '#' comments).
std::vector<float> read_transform(const std::string& path, const char* who) {
  std::ifstream f(path);
  if (!f) die(std::string(who) + ": cannot read --transform " + path, 1);
  std::vector<float> m;
  std::string line;
  while (std::getline(f, line)) {
    line = line.substr(0, line.find('#'));
    std::istringstream s(line);
    for (double v; s >> v;) m.push_back(static_cast<float>(v));
  }
  if (m.size() != 16) die(std::string(who) + ": --transform " + path + ": 16 numbers expected (a 4 x 4 row-major matrix), found " +
                          std::to_string(m.size()), 1);
  double worst = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += static_cast<double>(m[static_cast<std::size_t>(4 * k + i)]) * m[static_cast<std::size_t>(4 * k + j)];
      worst = std::max(worst, std::fabs(d - (i == j ? 1.0 : 0.0)));
    }
  if (worst > 1e-3 || m[12] != 0.0f || m[13] != 0.0f || m[14] != 0.0f || m[15] != 1.0f)
    die(std::string(who) + ": --transform " + path + " is not a rigid transform (rotation not orthonormal within 1e-3, or last row not 0 0 0 1)", 1);
  return m;
}


}  // namespace cli
