// seamstream bench-memory [--scale N] [--target-keep F] [sim options]: the pipeline's peak RSS must
// not grow with the scan's length. Also the workload under callgrind for instructions per point.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"

namespace cli {
namespace {
void discard(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(ctx) += n; }

struct MemoryOptions {
  ss::SimConfig sc;
  double scale = 1, target = 0;
  bool flat_stream = false;
  double flat_stream_slack = 4.0;
  bool flat_stream_screen = false;
  std::string mode = "octree";
};

int bench_memory(const MemoryOptions& o) {
  const double scale = o.scale;
  ss::SimConfig sc = o.sc;
  sc.length_mm = static_cast<float>(sc.length_mm * scale);
  ss::ProfileSim sim(sc);
  ss::Config cfg;
  cfg.target_keep = static_cast<float>(o.target);
  cfg.flat_stream = o.flat_stream;
  cfg.flat_stream_slack = static_cast<float>(o.flat_stream_slack);
  cfg.flat_stream_screen = o.flat_stream_screen;
  if (!ss::parse_mode(o.mode.c_str(), &cfg.mode)) die("--mode: '" + o.mode + "' is not a method");
  if (cfg.flat_stream && !ss::Simplifier::flat_stream_built())
    die("--flat-stream: this build has no flat_stream (configured with SEAMSTREAM_FLAT_STREAM=OFF)");
  const ss::Budget bud = ss::budget_for_sim(sc);
  std::uint64_t kept = 0;
  std::string err;
  auto h = ss::Harness::make(cfg, bud, &err, discard, &kept);
  if (!h) die(err);
  ss::Simplifier* s = &h->stage();
  const std::size_t need = s->state_bytes();
  std::vector<ss::Point> buf(sim.max_points());
  ss::Scanline l;
  // The most points stored in the window once the calibration's buffer and its replay are behind
  // (from the 8 x calib_scanlines-th line on): what the window itself holds.
  std::uint64_t window_peak = 0;
  while (sim.next(buf.data(), &l)) {
    (void)s->push(l);
    if (s->stats().scanlines > 8u * cfg.calib_scanlines) window_peak = std::max(window_peak, s->stats().live_points);
  }
  (void)s->flush();
  const nlohmann::json j = {{"scale", scale}, {"points_in", s->stats().points_in}, {"points_out", kept},
                            {"state_bytes", need}, {"peak_rss_mib", peak_rss_mib()}, {"balanced", s->stats().balanced()},
                            {"peak_live_points", s->stats().peak_live_points}, {"window_peak_points", window_peak}, {"thinned_points", s->stats().thinned_points},
                            {"cells_thinned", s->stats().cells_thinned}, {"thinned_steep", s->stats().thinned_steep}, {"cells_screened", s->stats().cells_screened}};
  std::printf("%s\n", j.dump().c_str());
  return 0;
}
}  // namespace

Command add_bench_memory(CLI::App& app) {
  auto o = std::make_shared<MemoryOptions>();
  CLI::App* c = app.add_subcommand("bench-memory", "stream a scan N times the default length, not stored; print the peak RSS");
  c->add_option("--scale", o->scale, "scan length, times --length-mm")->check(within(0.01, 10000))->capture_default_str();
  c->add_option("--target-keep", o->target, "target keep rate; 0: off")->check(zero_or_within(0.0001, 1))->capture_default_str();
  c->add_flag("--flat-stream", o->flat_stream, "octree mode: predicted-flat cells store a share of their points (Config::flat_stream)");
  c->add_option("--flat-stream-slack", o->flat_stream_slack, "--flat-stream: a predicted-flat cell stores this many times its cell behind's kept share")
      ->check(within(1, 1000))->capture_default_str();
  c->add_flag("--flat-stream-screen", o->flat_stream_screen, "--flat-stream: the plane screen instead of the fit (Config::flat_stream_screen)");
  c->add_option("--mode", o->mode, "method (random: the window's floor)")
      ->check(CLI::IsMember({"octree", "bbox", "random", "gravity", "curvature", "feature"}))->capture_default_str();
  add_sim_options(c, &o->sc);
  return {c, [o] { return bench_memory(*o); }};
}

}  // namespace cli
