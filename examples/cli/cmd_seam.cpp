// seamstream seam IN [--out seam.csv] [--seam-step-mm S] [--stats]: the weld seam of a cloud file.
//
// Profiles come from the file's structure: the runs of a 'profile' / 'scanline' property (split
// by a 'sensor' property when there is one) or the rows of an organized cloud. A cloud written by
// simplify (it has a 'class' property) keeps too few points of each profile's plates for a profile
// alone: its points are pooled in slices of --slice-mm along the travel axis (default: the seam
// step), as is any cloud without scanlines. Each profile goes through the joint extractor, the
// joints through the seam tracker (lib/seam/); the vertices are written as CSV.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seam_common.hpp"
#include "seamstream/calibrate/travel_axis.hpp"
#include "seamstream/core/arena.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"

namespace cli {
namespace {

constexpr std::size_t kMaxPoints = std::size_t{1} << 26;  // the file is read whole: 67 M points

struct SeamOptions {
  std::string in, out = "seam.csv", travel_axis, up, units = "mm", transform;
  double slice_mm = 0;
  ss::seam::TrackerConfig tc;
  ss::seam::JointConfig jc;
  bool stats = false, quiet = false;
};

unsigned axis_of(char c) { return c == 'x' ? 0u : c == 'y' ? 1u : 2u; }
const char* axis_name(unsigned a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }
float coord(const ss::Point& p, unsigned a) { return a == 0 ? p.x_mm : a == 1 ? p.y_mm : p.z_mm; }

// The profile plane's up direction from "--up [-]AXIS" (a cross axis).
void set_up(const std::string& up, unsigned travel, ss::seam::JointConfig& jc) {
  const unsigned ua = travel == 0 ? 1u : 0u, va = travel == 2 ? 1u : 2u;
  const bool neg = !up.empty() && up[0] == '-';
  const unsigned a = axis_of(up.back());
  if (a == travel) die("seam: --up " + up + " is the travel axis; it must be one of the other two");
  jc.up_u = a == ua ? (neg ? -1.0f : 1.0f) : 0.0f;
  jc.up_v = a == va ? (neg ? -1.0f : 1.0f) : 0.0f;
}

int seam_file(const SeamOptions& o) {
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

  const std::string tmp = o.out + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) die("seam: cannot write " + o.out, 1);
  write_seam_header(f);
  for (const auto& v : all) write_seam_row(f, v, 1.0f / to_mm);
  if (std::fclose(f) != 0 || std::rename(tmp.c_str(), o.out.c_str()) != 0) die("seam: cannot write " + o.out, 1);
  const std::uint64_t profiles = stage.profiles, with_joint = stage.with_joint;
  const double extract_s = stage.extract_seconds;

  const ss::seam::TrackerStats& ts = stage.stats();
  std::uint64_t per_side[2] = {0, 0};
  for (const auto& v : all)
    if (v.joints != 0) ++per_side[v.side > 0 ? 1 : 0];
  if (o.stats) {
    nlohmann::json j;
    j["points_in"] = points_in;
    j["points_nonfinite"] = nonfinite;
    j["profiles"] = profiles;
    j["profiles_from"] = slices ? "slices" : info.organized ? "rows" : "property";
    if (slices) j["slice_mm"] = slice;
    j["travel_axis"] = axis_name(ta);
    j["travel_axis_source"] = axis_source;
    j["profiles_with_joint"] = with_joint;
    j["joints"] = joints;
    j["joints_low_quality"] = ts.joints_low_quality;
    j["joints_outliers"] = ts.joints_outliers;
    j["joints_overwritten"] = ts.joints_overwritten;
    j["vertices"] = ts.vertices;
    j["vertices_left"] = per_side[0];
    j["vertices_right"] = per_side[1];
    j["lost"] = ts.lost;
    j["tacks"] = ts.tacks;
    j["gaps"] = ts.gaps;
    j["seam_step_mm"] = tc.step_mm;
    j["latency_mm"] = 0.5 * static_cast<double>(tc.window_mm);
    j["extract_us_per_profile"] = profiles ? 1e6 * extract_s / static_cast<double>(profiles) : 0.0;
    j["transform"] = !o.transform.empty();
    std::printf("%s\n", j.dump().c_str());
  }
  if (ts.vertices == 0) {
    std::fprintf(stderr,
                 "seamstream: seam: %s: no T-joint in %llu profiles (no flange line with a web face standing on it, "
                 "travel along %s, up %s): no seam vertices written; try --travel-axis or --up\n",
                 o.in.c_str(), static_cast<unsigned long long>(profiles), axis_name(ta),
                 o.up.empty() ? "the default" : o.up.c_str());
    return 1;
  }
  if (!o.quiet)
    std::fprintf(stderr, "seamstream: seam: %llu vertices (%llu left, %llu right) from %llu of %llu profiles to %s\n",
                 static_cast<unsigned long long>(ts.vertices), static_cast<unsigned long long>(per_side[0]),
                 static_cast<unsigned long long>(per_side[1]), static_cast<unsigned long long>(with_joint),
                 static_cast<unsigned long long>(profiles), o.out.c_str());
  if (ts.joints_overwritten != 0)
    std::fprintf(stderr, "seamstream: warning: seam: %llu joints were pushed out of the tracker's ring before their vertices; "
                 "the profiles are denser than --capacity allows over --window-mm\n",
                 static_cast<unsigned long long>(ts.joints_overwritten));
  return 0;
}

}  // namespace

Command add_seam(CLI::App& app) {
  auto o = std::make_shared<SeamOptions>();
  CLI::App* c = app.add_subcommand("seam", "the weld seam of a cloud file (PLY, PCD, XYZ) as CSV seam vertices");
  c->add_option("IN", o->in, "input cloud (a scan, or a cloud simplify reduced)")->required();
  c->add_option("--out", o->out, "seam vertices (CSV, docs/seam.md)")->capture_default_str();
  c->add_option("--seam-step-mm", o->tc.step_mm, "a vertex every this much travel and side")->check(within(0.01, 1000))
      ->capture_default_str();
  c->add_option("--window-mm", o->tc.window_mm, "joints within half of it smooth a vertex (the latency)")
      ->check(within(0.02, 10000))->capture_default_str();
  c->add_option("--slice-mm", o->slice_mm, "pool the points in slices this thick (default: profiles when the file has them; "
                "slices of the seam step for a reduced cloud or one without scanlines)")->check(zero_or_within(1e-3, 1e4));
  c->add_option("--travel-axis", o->travel_axis, "axis the scanner moves along (default: the cloud's longest)")
      ->check(CLI::IsMember({"x", "y", "z"}));
  c->add_option("--up", o->up, "the flange's outward normal: a cross axis, with - for its negative (default z; y when z is the travel axis)")
      ->check(CLI::IsMember({"x", "y", "z", "-x", "-y", "-z"}));
  c->add_option("--units", o->units, "length unit of the file (the CSV is written in it; legs in mm)")
      ->check(CLI::IsMember({"mm", "m"}))->capture_default_str();
  c->add_option("--transform", o->transform, "FILE: a 4 x 4 rigid transform (row-major) applied to every vertex: the hand-eye result, "
                "so the seam arrives in the robot's base frame");
  c->add_option("--band-mm", o->jc.band_mm, "inlier band of a plate line")->check(within(0.005, 100))->capture_default_str();
  c->add_option("--max-leg-mm", o->jc.max_leg_mm, "no bead looked for farther from the root")->check(within(0.5, 1000))
      ->capture_default_str();
  c->add_option("--min-quality", o->tc.min_quality, "joints below this quality are not used")->check(within(0, 1))
      ->capture_default_str();
  c->add_option("--tack-leg-mm", o->tc.tack_leg_mm, "a leg this much over the running leg is a tack weld")->check(within(0.01, 100))
      ->capture_default_str();
  c->add_option("--gap-limit-mm", o->tc.gap_limit_mm, "an open joint's root gap over this is a gap event")->check(within(0.01, 100))
      ->capture_default_str();
  c->add_option("--lost-mm", o->tc.lost_mm, "no usable joint over this much travel: tracking lost")->check(within(0.01, 1e5))
      ->capture_default_str();
  c->add_option("--capacity", o->tc.capacity, "joints the tracker holds per side")->check(within(4, 1 << 20, true))
      ->capture_default_str();
  c->add_flag("--stats", o->stats, "one JSON object with the counters on stdout");
  c->add_flag("--quiet", o->quiet, "no progress line, no summary");
  return {c, [o] {
            if (o->tc.window_mm < o->tc.step_mm) die("seam: --window-mm must be at least --seam-step-mm");
            return seam_file(*o);
          }};
}

}  // namespace cli
