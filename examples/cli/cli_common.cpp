// Helpers shared by the commands: option sets and their ranges, the --stats JSON, file identity.
#include "cli_common.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/reduce/rate_control.hpp"

namespace cli {

bool parse_real(const std::string& s, double* x) {
  std::size_t i = 0;
  const auto digits = [&] {
    const std::size_t b = i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
    return i - b;
  };
  if (i < s.size() && s[i] == '-') ++i;
  std::size_t n = digits();
  if (i < s.size() && s[i] == '.') {
    ++i;
    n += digits();
  }
  if (n == 0) return false;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (digits() == 0) return false;
  }
  if (i != s.size()) return false;
  char* end = nullptr;
  *x = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*x);
}

bool parse_count(const std::string& s, std::uint64_t max, std::uint64_t* v) {
  if (s.empty() || s.size() > 20 || (s[0] == '0' && s.size() > 1)) return false;
  std::uint64_t x = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    if (x > (max - static_cast<std::uint64_t>(c - '0')) / 10) return false;
    x = x * 10 + static_cast<std::uint64_t>(c - '0');
  }
  *v = x;
  return true;
}

namespace {
std::string show(double x) {
  if (x == std::floor(x) && std::fabs(x) < 1e16) return std::to_string(static_cast<long long>(x));
  std::ostringstream o;
  o << x;
  return o.str();
}

CLI::Validator range_validator(double lo, double hi, bool integer, bool zero) {
  const std::string what = std::string(integer ? "an integer" : "a number") + " within " + show(lo) + ".." + show(hi) +
                           (zero ? " (or 0)" : "");
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        double x = 0;
        const bool number = parse_real(s, &x);
        if (number && zero && x == 0.0) return {};
        if (!number || x < lo || x > hi || (integer && x != std::floor(x))) return "'" + s + "' is not " + what;
        return {};
      },
      zero ? "0 or " + show(lo) + ".." + show(hi) : show(lo) + ".." + show(hi));
}
}  // namespace

CLI::Validator within(double lo, double hi, bool integer) { return range_validator(lo, hi, integer, false); }
CLI::Validator zero_or_within(double lo, double hi, bool integer) { return range_validator(lo, hi, integer, true); }

void add_sim_options(CLI::App* app, ss::SimConfig* c) {
  auto* g = app;
  g->add_option("--length-mm", c->length_mm, "plate length along travel")->check(within(1, 1e5))->capture_default_str();
  g->add_option("--flange-width-mm", c->flange_width_mm, "flange plate width")->check(within(20, 5000))->capture_default_str();
  g->add_option("--flange-thickness-mm", c->flange_thickness_mm, "flange plate thickness")->check(within(1, 500))->capture_default_str();
  g->add_option("--web-height-mm", c->web_height_mm, "web plate height")->check(within(10, 2000))->capture_default_str();
  g->add_option("--web-thickness-mm", c->web_thickness_mm, "web plate thickness")->check(within(1, 500))->capture_default_str();
  g->add_option("--weld-leg-mm", c->weld_leg_mm, "fillet weld leg; 0: an open joint (no bead)")->check(zero_or_within(0.5, 50))
      ->capture_default_str();
  g->add_option("--convexity-mm", c->weld_convexity_mm, "bead bulge over the chord")->check(within(-5, 10))->capture_default_str();
  g->add_option("--step-mm", c->travel_step_mm, "profile spacing along travel")->check(within(0.01, 100))->capture_default_str();
  g->add_option("--points-per-profile", c->points_per_profile, "points a profile, per sensor")
      ->check(within(2, 65536, true))->capture_default_str();
  g->add_option("--sensors", c->sensors, "1: one weld, 2: one sensor per weld")->check(within(1, 2, true))->capture_default_str();
  g->add_option("--noise-mm", c->range_noise_mm, "range noise, 1 sigma")->check(within(0, 5))->capture_default_str();
  g->add_option("--dropout", c->dropout, "probability a ray returns nothing")->check(within(0, 1))->capture_default_str();
  g->add_option("--outlier", c->outlier, "probability of a spurious return")->check(within(0, 1))->capture_default_str();
  g->add_option("--tilt-deg", c->tilt_deg, "plate roll about travel")->check(within(-30, 30))->capture_default_str();
  g->add_option("--warp-mm", c->warp_mm, "plate warp amplitude")->check(within(0, 50))->capture_default_str();
  g->add_option("--sensor-tilt-deg", c->sensor_tilt_deg, "view direction from vertical")->check(within(0, 80))->capture_default_str();
  g->add_option("--standoff-mm", c->standoff_mm, "sensor to weld distance")->check(within(20, 2000))->capture_default_str();
  g->add_option("--root-gap-mm", c->root_gap_mm, "the web this far above the flange")->check(within(0, 10))->capture_default_str();
  g->add_option("--tack-every-mm", c->tack_every_mm, "tack welds this far apart; 0: none")->check(zero_or_within(1, 1e5))
      ->capture_default_str();
  g->add_option("--tack-length-mm", c->tack_length_mm, "length of a tack weld")->check(within(0.5, 1000))->capture_default_str();
  g->add_option("--tack-leg-mm", c->tack_leg_mm, "a tack's leg (where it is larger than the weld's)")->check(within(0.5, 50))
      ->capture_default_str();
  g->add_option("--spatter-per-m", c->spatter_per_m, "spatter droplets on the flange per metre and side")->check(within(0, 2000))
      ->capture_default_str();
  g->add_option("--mirror-returns", c->reflection, "probability a ray near the joint returns the web's mirror image (a profile's points)")
      ->check(within(0, 1))->capture_default_str();
  g->add_option("--seed", c->seed, "simulator seed")->check(within(0, 9007199254740992.0, true))->capture_default_str();
}

void add_stage_options(CLI::App* app, StageOptions* s) {
  s->mode_opt = app->add_option("--mode", s->mode, "method: octree (paper 000), feature (paper 002), or a Table 2 rival")
                    ->check(CLI::IsMember({"octree", "bbox", "random", "gravity", "curvature", "feature"}))->capture_default_str();
  s->cell_opt = app->add_option("--cell-mm", s->c.cell_mm, "cell side d0; 0: derived from the point spacing")
                    ->check(zero_or_within(0.05, 1000))->capture_default_str();
  s->sub_opt = app->add_option("--sub-mm", s->c.sub_mm, "sub-cube side of the gravity centres; 0: derived per cell")
                   ->check(zero_or_within(0.01, 1000))->capture_default_str();
  app->add_option("--voxel", s->voxel, "LEAF:nearest, paper 003's improved voxel grid in the stream: a cell of side LEAF mm keeps its "
                  "original point nearest its points' mean (--mode gravity --cell-mm LEAF --sub-mm LEAF)");
  app->add_option("--flat-keep", s->c.flat_keep, "keep rate in flat cells")->check(within(0, 1))->capture_default_str();
  app->add_option("--steep-keep", s->c.steep_keep, "fraction a steep cell keeps when --sub-mm is not given")
      ->check(within(1e-6, 1))->capture_default_str();
  app->add_option("--threshold", s->c.threshold, "curvature threshold factor")->check(within(0, 1000))->capture_default_str();
  app->add_option("--threshold-mode", s->threshold_mode, "auto: 4.5 x running median; mean: the running mean (paper)")
      ->check(CLI::IsMember({"auto", "mean"}))->capture_default_str();
  app->add_option("--dilate", s->dilate, "neighbours a steep cell makes steep: cross-section (8), full (26), none")
      ->check(CLI::IsMember({"cross", "full", "none"}))->capture_default_str();
  s->target_keep_opt = app->add_option("--target-keep", s->target_keep, "adapt the rates so the kept fraction converges on F")
                           ->check(within(0.0001, 1));
  app->add_option("--feature-reach-mm", s->c.feature_reach_mm,
                  "--mode feature: neighbourhood reach; 0: derived (2 x line spacing or half the noise cell; a quarter cell on slices)")
      ->check(zero_or_within(0.001, 1000))->capture_default_str();
  app->add_option("--feature-edge-sigma", s->c.feature_edge_sigma, "--mode feature: edge points lie this many deviations over the mean edge coefficient (paper: 2)")
      ->check(within(0, 100))->capture_default_str();
  app->add_option("--feature-ridge", s->c.feature_ridge, "--mode feature: valley-ridge points' |k| over this x the mean (paper's C_T, 1.1..5)")
      ->check(within(0, 1000))->capture_default_str();
  app->add_option("--feature-potential", s->c.feature_potential, "--mode feature: potential points' share of steep gradients over this (paper's T_g)")
      ->check(within(0, 1))->capture_default_str();
  app->add_option("--feature-flat-share", s->c.feature_flat_share,
                  "--mode feature with a target: the share of it the non-feature points are guaranteed (less: more weld zone, more surface error)")
      ->check(within(0, 1))->capture_default_str();
  app->add_flag("--flat-stream", s->c.flat_stream,
                "octree mode: cells predicted flat by the cell behind them store only a share of their points (checked at their finish)");
  app->add_option("--flat-stream-slack", s->c.flat_stream_slack,
                  "--flat-stream: a predicted-flat cell stores this many times the share its cell behind kept")
      ->check(within(1, 1000))->capture_default_str();
  app->add_flag("--flat-stream-screen", s->c.flat_stream_screen,
                "--flat-stream: re-check a predicted-flat cell by a plane screen instead of the fit (one in four of a column fitted)");
  app->add_flag("--no-floor", s->no_floor, "let a flat cell asked for no point keep none (the paper's random sampling)");
  app->add_option("--seed", s->c.seed, "seed of the random sampling")->check(within(0, 9007199254740992.0, true))
      ->capture_default_str();
  s->travel_axis_opt = app->add_option("--travel-axis", s->travel_axis, "axis the scanner moves along (default: detected)")
                           ->check(CLI::IsMember({"x", "y", "z"}));
}

ss::Config StageOptions::config() const {
  ss::Config k = c;
  if (!ss::parse_mode(mode.c_str(), &k.mode)) die("--mode: '" + mode + "' is not a method");
  if (k.flat_stream && !ss::Simplifier::flat_stream_built())
    die("--flat-stream: this build has no flat_stream (configured with SEAMSTREAM_FLAT_STREAM=OFF)");
  if (!voxel.empty()) {
    // The improved voxel grid is the gravity mode with one sub-cube a cell: the point nearest the
    // cell's mean. A centroid is not an original point: the stream keeps originals only.
    const auto colon = voxel.find(':');
    if (colon == std::string::npos || voxel.substr(colon + 1) != "nearest")
      die("--voxel takes LEAF:nearest in the stream (it keeps original points only; centroids: seamstream filter --voxel LEAF)");
    double leaf = 0;
    if (!parse_real(voxel.substr(0, colon), &leaf) || !(leaf >= 0.05 && leaf <= 1000)) die("--voxel: LEAF must be a length within 0.05..1000 mm (got '" + voxel + "')");
    for (const CLI::Option* opt : {mode_opt, cell_opt, sub_opt, target_keep_opt})
      if (opt != nullptr && opt->count() > 0) die("--voxel sets the mode, the cell and the rate: leave out " + opt->get_name());
    k.mode = ss::Mode::kGravity;
    k.cell_mm = k.sub_mm = static_cast<float>(leaf);
  }
  k.dilate = dilate == "full" ? ss::Dilate::kFull : dilate == "none" ? ss::Dilate::kNone : ss::Dilate::kCrossSection;
  k.threshold_mode = threshold_mode == "mean" ? ss::ThresholdMode::kMean : k.threshold_mode;
  k.travel_axis = static_cast<std::uint8_t>(travel_axis == "y" ? 1 : travel_axis == "z" ? 2 : 0);
  k.target_keep = static_cast<float>(target_keep);
  k.cell_floor = !no_floor;
  return k;
}

// Loss the user must hear about: more than 1% of the finite input rejected as late or outside.
void warn_on_loss(const ss::Stats& s, const std::string& what, const std::string& hint) {
  if (s.reversals != 0)
    std::fprintf(stderr, "seamstream: %s: the travel turned back %llu time%s: each return pass was reduced as a pass of its own\n",
                 what.c_str(), static_cast<unsigned long long>(s.reversals), s.reversals == 1 ? "" : "s");
  const std::uint64_t finite = s.points_in - s.rejected_nonfinite;
  const std::uint64_t lost = s.rejected_late + s.rejected_outside;
  if (finite == 0 || static_cast<double>(lost) <= 0.01 * static_cast<double>(finite)) return;
  std::fprintf(stderr,
               "seamstream: warning: %s: %llu of %llu points (%.1f%%) were rejected (%llu late, %llu outside the working "
               "volume) %s\n",
               what.c_str(), static_cast<unsigned long long>(lost), static_cast<unsigned long long>(finite),
               100.0 * static_cast<double>(lost) / static_cast<double>(finite),
               static_cast<unsigned long long>(s.rejected_late), static_cast<unsigned long long>(s.rejected_outside), hint.c_str());
}

// A target below one point per cell cannot be met: every cell that received points keeps one. A
// target missed for another reason (the input ended before the rate control settled) is said too.
void warn_on_target(const ss::Stats& s, float target, const std::string& path) {
  const std::uint64_t finite = s.points_in - s.rejected_total();
  if (target <= 0.0f || finite == 0) return;
  const double kept = static_cast<double>(s.kept()) / static_cast<double>(finite);
  const auto t = static_cast<double>(target);
  // The floor explains an excess only when its cells are most of it (each kept one point more than
  // it was asked for, at most): PCL's 397-point bunny kept 43% with 2 floor cells.
  const double excess = static_cast<double>(s.kept()) - t * static_cast<double>(finite);
  if (s.floor_cells != 0 && kept > 1.1 * t && 2.0 * static_cast<double>(s.floor_cells) >= excess) {
    std::fprintf(stderr,
                 "seamstream: warning: %s: --target-keep %.3g is below the floor of one point per cell: kept %.3g "
                 "(%llu cells kept one point only because no cell keeps none); larger cells (--cell-mm, or none to derive "
                 "it) lower the floor\n",
                 path.c_str(), t, kept, static_cast<unsigned long long>(s.floor_cells));
    return;
  }
  if (kept >= 0.8 * t && kept <= 1.2 * t) return;
  const double horizon = static_cast<double>(ss::reduce::RateController::kHorizonPoints);
  std::string why;
  if (static_cast<double>(finite) < 4.0 * horizon)
    why = ": the rate control pays an error back over about " + std::to_string(static_cast<int>(horizon)) +
          " points, and this input had " + std::to_string(finite);
  std::fprintf(stderr, "seamstream: warning: %s: kept %.3g of the points against --target-keep %.3g%s\n", path.c_str(), kept, t,
               why.c_str());
}

// Points thinned because their cell was full are represented, not lost, but the kept fraction is
// then not the one asked for: more than 5% of the finite input so is said, with the usual causes.
void warn_on_full_cells(const ss::Stats& s, float cell_mm, std::uint32_t cell_points, const std::string& path,
                        const char* hint) {
  const std::uint64_t finite = s.points_in - s.rejected_total();
  if (finite == 0 || static_cast<double>(s.cell_overflow_points) <= 0.05 * static_cast<double>(finite)) return;
  std::fprintf(stderr,
               "seamstream: warning: %s: %llu of %llu points (%.1f%%) were thinned because their cell was full (cells of "
               "%.4g, %u points at most); %s\n",
               path.c_str(), static_cast<unsigned long long>(s.cell_overflow_points), static_cast<unsigned long long>(finite),
               100.0 * static_cast<double>(s.cell_overflow_points) / static_cast<double>(finite), static_cast<double>(cell_mm),
               cell_points, hint);
}

nlohmann::json stats_json(const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                          std::size_t state_bytes) {
  const double in = static_cast<double>(s.points_in);
  nlohmann::json j;
  j["points_in"] = s.points_in;
  j["points_out"] = s.kept();
  j["keep_rate"] = in > 0 ? static_cast<double>(s.kept()) / in : 0.0;
  j["kept_flat"] = s.kept_flat;
  j["kept_steep"] = s.kept_steep;
  j["represented"] = s.represented;
  j["rejected"] = {{"nonfinite", s.rejected_nonfinite}, {"outside", s.rejected_outside}, {"late", s.rejected_late},
                   {"budget", s.rejected_budget}, {"total", s.rejected_total()}};
  j["balanced"] = s.balanced();
  j["seconds"] = seconds;
  j["mpts_per_s"] = seconds > 0 ? in / seconds / 1e6 : 0.0;
  j["state_bytes"] = state_bytes;
  j["mode"] = ss::mode_name(c.mode);
  j["cell_mm"] = d.cell_mm;
  j["line_spacing_mm"] = d.line_spacing_mm;
  j["travel_step_mm"] = d.travel_step_mm;
  j["threshold"] = d.threshold;
  j["curvature_median"] = d.curvature_median;
  j["curvature_mean"] = d.curvature_mean;
  j["flat_rate"] = d.flat_rate;
  j["steep_rate"] = d.steep_rate;
  j["floor_cells"] = s.floor_cells;
  j["scanlines"] = s.scanlines;
  j["reversals"] = s.reversals;  // return passes: each finished the pass before it (nothing late)
  j["cells"] = {{"flat", s.cells_flat}, {"steep", s.cells_steep}, {"sparse", s.cells_sparse},
                {"neighbourhood_fits", s.cells_neighbourhood}};
  j["degraded"] = {{"forced_finishes", s.forced_finishes}, {"aged_finishes", s.aged_finishes},
                   {"cell_overflow_points", s.cell_overflow_points},
                   {"thinned_points", s.thinned_points}, {"cells_thinned", s.cells_thinned}, {"thinned_steep", s.thinned_steep}, {"cells_screened", s.cells_screened}, {"front_jumps", s.front_jumps},
                   {"oversize_scanlines", s.scanlines_oversize}};
  j["peak_live_cells"] = s.peak_live_cells;
  j["peak_live_points"] = s.peak_live_points;
  if (c.mode == ss::Mode::kFeature) {
    j["feature"] = {{"neighbourhood", d.feature_source == 1 ? "grid" : "scanlines"},
                    {"reach_mm", d.feature_reach_mm},
                    {"stride", d.feature_stride},
                    {"edge", s.features_edge},
                    {"ridge", s.features_ridge},
                    {"potential", s.features_potential},
                    {"edge_threshold", d.feature_edge_threshold},
                    {"ridge_threshold", d.feature_ridge_threshold}};
  }
  return j;
}

void print_stats_json(std::FILE* o, const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                      std::size_t state_bytes, const nlohmann::json& extra) {
  nlohmann::json j = stats_json(s, d, c, seconds, state_bytes);
  if (extra.is_object()) j.update(extra);
  std::fprintf(o, "%s\n", j.dump().c_str());
}

ss::filters::Limit parse_limit(const std::string& s) {
  ss::filters::Limit l;
  const auto a = s.find(':'), b = a == std::string::npos ? a : s.find(':', a + 1);
  if (a != 1 || b == std::string::npos || (s[0] != 'x' && s[0] != 'y' && s[0] != 'z'))
    die("--pass-through takes AXIS:MIN:MAX with AXIS x, y or z (got '" + s + "')");
  l.axis = s[0] == 'x' ? 0u : s[0] == 'y' ? 1u : 2u;
  double lo = 0, hi = 0;
  if (!parse_real(s.substr(a + 1, b - a - 1), &lo) || !parse_real(s.substr(b + 1), &hi) || std::fabs(lo) > 3e38 || std::fabs(hi) > 3e38)
    die("--pass-through: MIN and MAX must be numbers (got '" + s + "')");
  l.lo = static_cast<float>(lo);
  l.hi = static_cast<float>(hi);
  if (!(l.lo <= l.hi)) die("--pass-through: MIN must not be above MAX (got '" + s + "')");
  return l;
}

void parse_sor(const std::string& s, unsigned* k, double* mult) {
  const auto c = s.find(':');
  std::uint64_t kk = 0;
  *mult = 1.0;
  if (!parse_count(s.substr(0, c), kMaxSorK, &kk) || (c != std::string::npos && !parse_real(s.substr(c + 1), mult)))
    die("--sor takes K:MULT, K an integer within 1.." + std::to_string(kMaxSorK) + " and MULT a number >= 0, e.g. 50:1.0 (got '" + s + "')");
  *k = static_cast<unsigned>(kk);
  if (*k == 0 || !(*mult >= 0)) die("--sor: K must be within 1.." + std::to_string(kMaxSorK) + " and MULT a number >= 0 (got '" + s + "')");
}

void add_stream_filter_options(CLI::App* app, StreamFilterOptions* o) {
  app->add_option("--pass-through", o->pass, "AXIS:MIN:MAX in the stream, in mm: keep MIN <= AXIS <= MAX (repeatable, up to 6)");
  app->add_option("--sor", o->sor, "K:MULT in the stream: statistical outlier removal, neighbours from the scan grid "
                  "(K up to 64; docs/filters.md)");
}

bool stream_filter_config(const StreamFilterOptions& o, std::uint32_t max_scanline, ss::filter::StreamFilterConfig* out) {
  if (o.pass.empty() && o.sor.empty()) return false;
  ss::filter::StreamFilterConfig cfg;
  if (o.pass.size() > ss::filter::StreamFilterConfig::kMaxLimits) die("--pass-through: at most 6 limits in the stream");
  for (const auto& p : o.pass) {
    const ss::filters::Limit l = parse_limit(p);
    cfg.limits[cfg.n_limits++] = {static_cast<std::uint8_t>(l.axis), l.lo, l.hi};
  }
  if (!o.sor.empty()) {
    unsigned k;
    double mult;
    parse_sor(o.sor, &k, &mult);
    if (k > 64) die("--sor: K is at most 64 in the stream (seamstream filter takes more, on a whole cloud)");
    cfg.sor_k = k;
    cfg.sor_mult = static_cast<float>(mult);
  }
  cfg.max_scanline = max_scanline;
  cfg.max_sensors = 8;
  if (ss::filter::StreamFilter::required_bytes(cfg) == 0) die("the stream filter's options are not usable");
  *out = cfg;
  return true;
}

nlohmann::json stream_filter_json(const ss::filter::StreamFilterStats& s) {
  return {{"filters", {{"in", s.in}, {"out", s.out}, {"outside_limits", s.outside}, {"outliers", s.outliers}, {"untested", s.untested},
                       {"distance_mean", s.mean}, {"distance_stddev", s.stddev}, {"balanced", s.balanced()}}}};
}

StreamFilterStage::StreamFilterStage(const StreamFilterOptions& o, std::uint32_t max_scanline) {
  ss::filter::StreamFilterConfig cfg;
  if (!stream_filter_config(o, max_scanline, &cfg)) return;
  const std::size_t need = ss::filter::StreamFilter::required_bytes(cfg);
  mem_.resize(need + 16);
  void* m = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(mem_.data()) + 15) / 16 * 16);
  if (need == 0 || !f_.init(m, need, cfg, [](void* c, const ss::Scanline& l) { (*static_cast<StreamFilterStage*>(c)->next_)(l); }, this))
    die("the stream filter's options are not usable");
  active_ = true;
}

void StreamFilterStage::push(const ss::Scanline& l, const std::function<void(const ss::Scanline&)>& next) {
  next_ = &next;
  f_.push(l);
}

void StreamFilterStage::flush(const std::function<void(const ss::Scanline&)>& next) {
  next_ = &next;
  f_.flush();
}

nlohmann::json StreamFilterStage::stats() const {
  if (!active_) return nlohmann::json::object();
  return stream_filter_json(f_.stats());
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  return stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

namespace {

// One file under two names: the same inode when both exist, else the same canonical path.
bool one_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  const bool ea = ::stat(a.c_str(), &sa) == 0, eb = ::stat(b.c_str(), &sb) == 0;
  if (ea && S_ISCHR(sa.st_mode)) return false;
  if (ea && eb) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  std::error_code ec1, ec2;
  const auto ca = std::filesystem::weakly_canonical(a, ec1), cb = std::filesystem::weakly_canonical(b, ec2);
  return !ec1 && !ec2 && ca == cb;
}

}  // namespace

void refuse_outputs_over_inputs(const char* command, const std::vector<NamedFile>& inputs, const std::vector<NamedFile>& outputs) {
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const NamedFile& o = outputs[i];
    if (o.path.empty()) continue;
    for (const NamedFile& in : inputs)
      if (!in.path.empty() && one_file(in.path, o.path))
        die(std::string(command) + ": " + o.option + " " + o.path + " is the same file as the input " + in.option + " " + in.path +
                "; writing it would destroy the input: write elsewhere", 2);
    for (std::size_t j = 0; j < i; ++j)
      if (!outputs[j].path.empty() && one_file(outputs[j].path, o.path))
        die(std::string(command) + ": " + o.option + " and " + outputs[j].option + " both name " + o.path +
                "; one would overwrite the other: give each output its own file", 2);
  }
}

std::string source_file(const std::string& source) {
  for (const char* p : {"pcap:", "usbcap:", "file:"})
    if (source.rfind(p, 0) == 0) return source.substr(std::strlen(p));
  return {};
}

std::vector<ss::Point> read_whole_cloud(const std::string& path, bool quiet) {
  std::string err;
  auto reader = ss::io::CloudReader::open(path, &err);
  if (!reader) die(err, 1);
  std::vector<ss::Point> pts, batch(65536);
  Progress progress(!quiet);
  for (long got; (got = reader->read(batch.data(), nullptr, batch.size(), &err)) != 0;) {
    if (got < 0) die(err, 1);
    pts.insert(pts.end(), batch.begin(), batch.begin() + got);
    progress.update(reader->file_size() ? static_cast<double>(reader->position()) / static_cast<double>(reader->file_size()) : 0.0,
                    pts.size());
  }
  progress.done();
  return pts;
}

namespace {

// The largest robust extent over the three axes of the first 65,536 finite points of a regular
// file (the central 98% stretched to 100%), or -1 when the file cannot be read again (a pipe).
double leading_extent(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return -1.0;
  std::string err;
  auto reader = ss::io::CloudReader::open(path, &err);
  if (!reader) return -1.0;
  std::vector<ss::Point> pts(65536);
  std::vector<float> v[3];
  for (std::size_t have = 0; have < pts.size();) {
    const long got = reader->read(pts.data(), nullptr, pts.size() - have, &err);
    if (got <= 0) break;
    for (long i = 0; i < got; ++i)
      if (ss::is_finite(pts[static_cast<std::size_t>(i)]))
        for (unsigned a = 0; a < 3; ++a) v[a].push_back(coord(pts[static_cast<std::size_t>(i)], a));
    have += static_cast<std::size_t>(got);
  }
  double best = 0.0;
  for (auto& a : v) {
    if (a.size() < 2) continue;
    std::sort(a.begin(), a.end());
    const std::size_t cut = a.size() / 100;
    best = std::max(best, static_cast<double>(a[a.size() - 1 - cut] - a[cut]) / (a.size() >= 100 ? 0.98 : 1.0));
  }
  return best;
}

}  // namespace

CloudUnits cloud_units(const std::string& given, const std::string& path, const ss::io::CloudInfo& info) {
  CloudUnits u;
  const bool pcd = info.format == ss::io::Format::kPcdAscii || info.format == ss::io::Format::kPcdBinary ||
                   info.format == ss::io::Format::kPcdCompressed;
  if (given == "mm" || given == "m") {
    u.name = given;
    u.from = "given";
    u.why = "given by --units";
  } else if (!info.units.empty()) {
    u.name = info.units;
    u.from = "header";
    u.why = "its header says so";
  } else if (pcd) {
    const double extent = leading_extent(path);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.4g", extent);
    if (extent > kPcdMmExtent) {
      u.name = "mm";
      u.from = "extent";
      u.why = std::string("a PCD file without a unit in its header, but it spans ") + buf + " units: more than 50 m is no depth camera's";
    } else {
      u.name = "m";
      u.from = "pcd";
      u.why = extent < 0 ? "a PCD file without a unit in its header: PCL's convention (not a regular file: its extent was not checked)"
                         : std::string("a PCD file without a unit in its header, spanning ") + buf + " units: PCL's convention";
    }
  } else {
    u.name = "mm";
    u.from = info.format == ss::io::Format::kXyz ? "xyz" : "ply";
    u.why = std::string("a ") + (u.from == "xyz" ? "XYZ" : "PLY") + " file without a unit in its header: seamstream's convention";
  }
  u.to_mm = u.name == "m" ? 1000.0f : 1.0f;
  return u;
}

void say_units(const std::string& path, const CloudUnits& u) {
  const std::string other = u.name == "m" ? "mm" : "m";
  say(path + ": lengths in " + (u.name == "m" ? "metres" : "mm") + " (" + u.why + ")" +
      (u.from == "given" ? std::string() : "; --units " + other + " if not"));
}

CLI::Option* add_units_option(CLI::App* c, std::string* units, const std::string& help) {
  return c->add_option("--units", *units, help + "; auto: a unit in the file's header, else PCD metres (PCL's convention) unless "
                                               "it spans over 50 units, PLY and XYZ mm")
      ->check(CLI::IsMember({"auto", "mm", "m"}))->capture_default_str();
}

}  // namespace cli
