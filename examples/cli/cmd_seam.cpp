// seamstream seam IN [--out seam.csv] [--seam-step-mm S] [--units auto|mm|m] [--stats]: the weld seam of a cloud file.
//
// Profiles come from the file's structure: the runs of a 'profile' / 'scanline' property (split
// by a 'sensor' property when there is one) or the rows of an organized cloud. A cloud written by
// simplify (it has a 'class' property) keeps too few points of each profile's plates for a profile
// alone: each profile pools its sensor's neighbours, moved along the seam into its plane
// (--pool-mm; docs/seam.md). A cloud without scanlines is cut in slices of --slice-mm along the
// travel axis (default: the seam step). The joints go through the seam tracker (lib/seam/); the
// vertices are written as CSV.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seam_common.hpp"

namespace cli {
namespace {

struct SeamOptions {
  SeamFileOptions file;
  std::string out = "seam.csv";
  bool stats = false;
};

int seam_file(const SeamOptions& so) {
  const SeamFileOptions& o = so.file;
  refuse_outputs_over_inputs("seam", {{"IN", o.in}, {"--transform", o.transform}}, {{"--out", so.out}});
  SeamFileRun run = seam_of_file(o);
  const float to_mm = run.units.to_mm;
  const std::vector<ss::seam::SeamVertex>& all = run.vertices;
  const auto& info_organized = run.organized;
  const bool slices = run.slices;
  const double slice = run.slice;
  const unsigned ta = run.travel_axis;
  const std::string& axis_source = run.axis_source;
  const std::uint64_t points_in = run.points_in, nonfinite = run.nonfinite, joints = run.joints;
  const ss::seam::TrackerConfig& tc = run.tc;

  const std::string tmp = so.out + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) die("seam: cannot write " + so.out, 1);
  write_seam_header(f);
  for (const auto& v : all) write_seam_row(f, v, 1.0f / to_mm);
  if (std::fclose(f) != 0 || std::rename(tmp.c_str(), so.out.c_str()) != 0) die("seam: cannot write " + so.out, 1);
  const std::uint64_t profiles = run.profiles, with_joint = run.with_joint;
  const double extract_s = run.extract_seconds;

  const ss::seam::TrackerStats& ts = run.stats;
  std::uint64_t per_side[2] = {0, 0};
  for (const auto& v : all)
    if (v.joints != 0) ++per_side[v.side > 0 ? 1 : 0];
  if (so.stats) {
    nlohmann::json j;
    j["points_in"] = points_in;
    j["points_nonfinite"] = nonfinite;
    j["profiles"] = profiles;
    j["units"] = run.units.name;  // of the file and the CSV; the stats' lengths are mm
    j["units_from"] = run.units.from;
    j["profiles_from"] = slices ? "slices" : info_organized ? "rows" : "property";
    if (slices) j["slice_mm"] = slice;
    j["pooled"] = run.pooled;
    if (run.pooled) {
      j["pool_mm"] = run.pool_mm;
      j["profiles_pooled_wider"] = run.pooled_wider;
    }
    if (run.gated) j["joints_off_track"] = run.off_track;
    j["travel_axis"] = axis_name(ta);
    j["travel_axis_source"] = axis_source;
    j["profiles_with_joint"] = with_joint;
    j["profiles_without_joint"] = run.without_joint;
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
                 static_cast<unsigned long long>(profiles), so.out.c_str());
  if (run.off_track != 0)
    std::fprintf(stderr, "seamstream: seam: %llu joints more than 1 mm off the seam's track dropped (another face or a bead's "
                 "flank taken for a plate)\n", static_cast<unsigned long long>(run.off_track));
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
  c->add_option("IN", o->file.in, "input cloud (a scan, or a cloud simplify reduced)")->required();
  c->add_option("--out", o->out, "seam vertices (CSV, docs/seam.md)")->capture_default_str();
  c->add_option("--seam-step-mm", o->file.tc.step_mm, "a vertex every this much travel and side")->check(within(0.01, 1000))
      ->capture_default_str();
  c->add_option("--window-mm", o->file.tc.window_mm, "joints within half of it smooth a vertex (the latency)")
      ->check(within(0.02, 10000))->capture_default_str();
  c->add_option("--slice-mm", o->file.slice_mm, "pool the points in slices this thick (default: profiles when the file has them, a reduced "
                "cloud's pooled with their neighbours, --pool-mm; slices of the seam step for a cloud without scanlines)")->check(zero_or_within(1e-3, 1e4));
  c->add_option("--pool-mm", o->file.pool_mm, "a reduced cloud's profile pools its sensor's neighbours within this much travel, "
                "moved along the seam into its plane (default: from half the seam step, widened by that while a joint is short of "
                "plate points or its bead has holes, up to half --window-mm)")->check(zero_or_within(1e-3, 1e3));
  c->add_option("--travel-axis", o->file.travel_axis, "axis the scanner moves along (default: the cloud's longest)")
      ->check(CLI::IsMember({"x", "y", "z"}));
  c->add_option("--up", o->file.up, "the flange's outward normal: a cross axis, with - for its negative (default z; y when z is the travel axis)")
      ->check(CLI::IsMember({"x", "y", "z", "-x", "-y", "-z"}));
  add_units_option(c, &o->file.units, "length unit of the file (the CSV is written in it; legs in mm)");
  c->add_option("--transform", o->file.transform, "FILE: a 4 x 4 rigid transform (row-major) applied to every vertex: the hand-eye result, "
                "so the seam arrives in the robot's base frame");
  c->add_option("--band-mm", o->file.jc.band_mm, "inlier band of a plate line")->check(within(0.005, 100))->capture_default_str();
  c->add_option("--max-leg-mm", o->file.jc.max_leg_mm, "no bead looked for farther from the root")->check(within(0.5, 1000))
      ->capture_default_str();
  c->add_option("--min-quality", o->file.tc.min_quality, "joints below this quality are not used")->check(within(0, 1))
      ->capture_default_str();
  c->add_option("--tack-leg-mm", o->file.tc.tack_leg_mm, "a leg this much over the running leg is a tack weld")->check(within(0.01, 100))
      ->capture_default_str();
  c->add_option("--max-tack-mm", o->file.tc.max_tack_mm, "a leg over the running leg for longer than this is the bead's size, not a tack "
                "(vertices are flagged as they come: the first this-much of such a stretch stays flagged, and a real tack "
                "longer than this is flagged for its first this-much only)")
      ->check(within(0.1, 1e5))->capture_default_str();
  c->add_option("--gap-limit-mm", o->file.tc.gap_limit_mm, "an open joint's root gap over this is a gap event")->check(within(0.01, 100))
      ->capture_default_str();
  c->add_option("--lost-mm", o->file.tc.lost_mm, "no usable joint over this much travel: tracking lost")->check(within(0.01, 1e5))
      ->capture_default_str();
  c->add_option("--capacity", o->file.tc.capacity, "joints the tracker holds per side")->check(within(4, 1 << 20, true))
      ->capture_default_str();
  c->add_flag("--stats", o->stats, "one JSON object with the counters on stdout");
  c->add_flag("--quiet", o->file.quiet, "no progress line, no summary");
  return {c, [o] {
            if (o->file.tc.window_mm < o->file.tc.step_mm) die("seam: --window-mm must be at least --seam-step-mm");
            return seam_file(*o);
          }};
}

}  // namespace cli
