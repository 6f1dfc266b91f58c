#include "seam_common.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/calibrate/travel_axis.hpp"
#include "seamstream/core/arena.hpp"
#include "seamstream/drivers/cloud_io.hpp"

namespace cli {

SeamStage::SeamStage(const ss::seam::JointConfig& jc, const ss::seam::TrackerConfig& tc, std::uint32_t max_points,
                     std::function<void(const ss::seam::SeamVertex&)> on_vertex)
    : out_(std::move(on_vertex)) {
  const ss::pipeline::SeamStageConfig sc{jc, tc, max_points};
  const std::size_t need = ss::pipeline::SeamStage::required_bytes(sc);
  mem_.reset(new unsigned char[need + ss::kArenaAlignment]);
  ss::Status st;
  ss::pipeline::SeamStagePart part;
  stage_ = ss::pipeline::SeamStage::create(sc, ss::align_up(mem_.get(), ss::kArenaAlignment), need, &SeamStage::on, this, &st,
                                           &part);
  if (stage_ == nullptr && part == ss::pipeline::SeamStagePart::kTracker) die("seam: --window-mm must be at least --seam-step-mm");
  if (stage_ == nullptr) die("seam: the joint options are out of range");
}

void SeamStage::on(void* ctx, const ss::seam::SeamVertex& v) { static_cast<SeamStage*>(ctx)->out_(v); }

int SeamStage::profile(const ss::Point* pts, std::size_t n, std::uint64_t timestamp_ns) {
  const auto t0 = Clock::now();
  const int k = stage_->profile(pts, n, timestamp_ns);
  extract_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  ++profiles;
  with_joint += k > 0 ? 1u : 0u;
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


namespace {
constexpr std::size_t kMaxPoints = std::size_t{1} << 26;  // the file is read whole: 67 M points


unsigned axis_of(char c) { return c == 'x' ? 0u : c == 'y' ? 1u : 2u; }

// The profile plane's up direction from "--up [-]AXIS" (a cross axis).
void set_up(const std::string& up, unsigned travel, ss::seam::JointConfig& jc) {
  const unsigned ua = travel == 0 ? 1u : 0u, va = travel == 2 ? 1u : 2u;
  const bool neg = !up.empty() && up[0] == '-';
  const unsigned a = axis_of(up.back());
  if (a == travel) die("seam: --up " + up + " is the travel axis; it must be one of the other two");
  jc.up_u = a == ua ? (neg ? -1.0f : 1.0f) : 0.0f;
  jc.up_v = a == va ? (neg ? -1.0f : 1.0f) : 0.0f;
}

}  // namespace

const char* axis_name(unsigned a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }

SeamFileRun seam_of_file(const SeamFileOptions& o) {
  SeamFileRun run;
  std::string err;
  auto reader = ss::io::CloudReader::open(o.in, &err);
  if (!reader) die(err, 1);
  const ss::io::CloudInfo& info = reader->info();
  const float to_mm = o.units == "m" ? 1000.0f : 1.0f;
  int sensor_prop = -1, class_prop = -1;
  for (std::size_t i = 0; i < info.extras.size(); ++i) {
    if (info.extras[i].name == "sensor") sensor_prop = static_cast<int>(i);
    if (info.extras[i].name == "class") class_prop = static_cast<int>(i);
  }
  // The file, whole: points and their group key (profile, sensor).
  Progress progress(!o.quiet);
  std::vector<ss::Point> pts;
  std::vector<double> key_profile;
  std::vector<int> key_sensor;
  std::vector<ss::Point> batch(65536);
  std::vector<unsigned char> ex(65536 * std::max<std::size_t>(info.extras_stride, 1));
  std::uint64_t nonfinite = 0;
  for (std::size_t row = 0;;) {
    const long got = reader->read(batch.data(), info.extras_stride ? ex.data() : nullptr, batch.size(), &err);
    if (got < 0) die(err, 1);
    if (got == 0) break;
    for (long i = 0; i < got; ++i, ++row) {
      ss::Point p = batch[static_cast<std::size_t>(i)];
      p.x_mm *= to_mm;
      p.y_mm *= to_mm;
      p.z_mm *= to_mm;
      if (!ss::is_finite(p)) {
        ++nonfinite;
        continue;
      }
      const unsigned char* rec = ex.data() + static_cast<std::size_t>(i) * info.extras_stride;
      pts.push_back(p);
      key_profile.push_back(info.scan_property >= 0
                                ? ss::io::extra_value(rec, info.extras[static_cast<std::size_t>(info.scan_property)])
                                : info.organized ? static_cast<double>(row / std::max<std::size_t>(info.width, 1)) : 0.0);
      key_sensor.push_back(sensor_prop >= 0 ? static_cast<int>(ss::io::extra_value(rec, info.extras[static_cast<std::size_t>(sensor_prop)])) : 0);
    }
    if (pts.size() > kMaxPoints) die(o.in + ": more than " + std::to_string(kMaxPoints) + " points; seam reads the file whole", 1);
    progress.update(reader->file_size() ? static_cast<double>(reader->position()) / static_cast<double>(reader->file_size()) : 0.0,
                    pts.size());
  }
  progress.done();
  const std::uint64_t points_in = pts.size() + nonfinite;

  const bool scanlines = info.scan_property >= 0 || info.organized;
  // Groups in the order of their key (profile or slice, then sensor).
  std::vector<std::size_t> order(pts.size());
  auto sort_groups = [&] {
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return key_profile[a] != key_profile[b] ? key_profile[a] < key_profile[b] : key_sensor[a] < key_sensor[b];
    });
  };
  auto group_end = [&](std::size_t i) {
    std::size_t j = i;
    while (j < order.size() && key_profile[order[j]] == key_profile[order[i]] && key_sensor[order[j]] == key_sensor[order[i]]) ++j;
    return j;
  };
  sort_groups();

  // The travel axis: given; else the way the first profiles' centroids advance; else the axis the
  // cloud extends furthest along (a seam runs the length of the plate).
  unsigned ta = 0;
  std::string axis_source = "given";
  if (!o.travel_axis.empty()) {
    ta = axis_of(o.travel_axis[0]);
  } else {
    ss::calibrate::TravelAxisDetector det;
    std::vector<ss::Point> g;
    for (std::size_t i = 0; scanlines && i < order.size() && !det.full();) {
      const std::size_t j = group_end(i);
      g.clear();
      for (std::size_t k = i; k < j; ++k) g.push_back(pts[order[k]]);
      det.add(g.data(), g.size());
      i = j;
    }
    const auto v = det.verdict();
    if (scanlines && v.decided && v.advances) {
      ta = v.axis;
      axis_source = "detected";
    } else if (!pts.empty()) {
      float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
      for (const auto& p : pts)
        for (unsigned a = 0; a < 3; ++a) lo[a] = std::min(lo[a], coord(p, a)), hi[a] = std::max(hi[a], coord(p, a));
      for (unsigned a = 1; a < 3; ++a) ta = hi[a] - lo[a] > hi[ta] - lo[ta] ? a : ta;
      axis_source = "longest";
    }
  }
  const bool slices = o.slice_mm > 0 || !scanlines || class_prop >= 0;
  const double slice = o.slice_mm > 0 ? o.slice_mm : static_cast<double>(o.tc.step_mm);  // mm, as the points
  if (slices) {
    for (std::size_t i = 0; i < pts.size(); ++i) key_profile[i] = std::floor(static_cast<double>(coord(pts[i], ta)) / slice);
    sort_groups();
  }
  std::size_t largest = 1;
  for (std::size_t i = 0; i < order.size();) {
    const std::size_t j = group_end(i);
    largest = std::max(largest, j - i);
    i = j;
  }

  ss::seam::JointConfig jc = o.jc;
  jc.travel_axis = static_cast<std::uint8_t>(ta);
  if (!o.up.empty()) {
    set_up(o.up, ta, jc);
  } else {
    jc.up_u = 0.0f;  // the second cross axis: z, unless z is the travel axis (then y)
    jc.up_v = 1.0f;
  }
  ss::seam::TrackerConfig tc = o.tc;
  tc.travel_axis = static_cast<std::uint8_t>(ta);
  std::vector<ss::seam::SeamVertex> all;
  SeamStage stage(jc, tc, static_cast<std::uint32_t>(largest), [&](const ss::seam::SeamVertex& v) { all.push_back(v); });
  std::vector<float> xf;
  if (!o.transform.empty()) {
    xf = read_transform(o.transform, "seam");
    stage.set_transform(xf.data());
  }
  std::vector<ss::Point> group;
  std::uint64_t joints = 0;
  for (std::size_t i = 0; i < order.size();) {
    const std::size_t j = group_end(i);
    group.clear();
    for (std::size_t k = i; k < j; ++k) group.push_back(pts[order[k]]);
    joints += static_cast<std::uint64_t>(stage.profile(group.data(), group.size(), 0));
    i = j;
  }
  stage.flush();
  run.vertices = std::move(all);
  run.points = std::move(pts);
  run.points_in = points_in;
  run.nonfinite = nonfinite;
  run.profiles = stage.profiles;
  run.with_joint = stage.with_joint;
  run.joints = joints;
  run.slices = slices;
  run.organized = info.organized;
  run.slice = slice;
  run.travel_axis = ta;
  run.axis_source = axis_source;
  run.stats = stage.stats();
  run.extract_seconds = stage.extract_seconds;
  run.tc = tc;
  return run;
}

}  // namespace cli
