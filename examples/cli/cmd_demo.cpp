// seamstream demo [sim options]: the simulated default scan through the pipeline, its figures
// printed, then the five-method comparison.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/host/seam_eval.hpp"
#include "picture.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"

namespace cli {

namespace {
struct DemoOptions {
  ss::SimConfig sc;
  bool no_error = false;
  std::string picture;
};

// The default run's figures: counters, derived sizes, retention, speed and latency, memory.
void print_default_run(const ss::Simplifier& st, std::uint64_t weld_in, std::uint64_t weld_kept, double seconds,
                       std::vector<double>& lat) {
  const ss::Stats& s = st.stats();
  const ss::Derived& d = st.derived();
  std::sort(lat.begin(), lat.end());
  std::printf("default configuration (paper 000: flat cells keep 0.5 in jittered strata, steep cells their sub-cubes' gravity centres):\n");
  std::printf("  points in %llu, kept %llu (%.1f%%: %llu flat, %llu steep), represented %llu, rejected %llu "
              "(%llu NaN/dropout, %llu outside, %llu late, %llu budget)\n",
              static_cast<unsigned long long>(s.points_in), static_cast<unsigned long long>(s.kept()),
              100.0 * static_cast<double>(s.kept()) / static_cast<double>(s.points_in),
              static_cast<unsigned long long>(s.kept_flat), static_cast<unsigned long long>(s.kept_steep),
              static_cast<unsigned long long>(s.represented), static_cast<unsigned long long>(s.rejected_total()),
              static_cast<unsigned long long>(s.rejected_nonfinite), static_cast<unsigned long long>(s.rejected_outside),
              static_cast<unsigned long long>(s.rejected_late), static_cast<unsigned long long>(s.rejected_budget));
  std::printf("  counters balance: %s\n", s.balanced() ? "yes (in = kept + represented + rejected)" : "NO");
  std::printf("  derived: cell %.3f mm from %.3f mm line spacing and %.3f mm travel step; curvature threshold %.4f /mm "
              "(median %.4f, mean %.4f)\n",
              static_cast<double>(d.cell_mm), static_cast<double>(d.line_spacing_mm), static_cast<double>(d.travel_step_mm),
              static_cast<double>(d.threshold), static_cast<double>(d.curvature_median), static_cast<double>(d.curvature_mean));
  std::printf("  cells: %llu flat, %llu steep, %llu too sparse to fit\n", static_cast<unsigned long long>(s.cells_flat),
              static_cast<unsigned long long>(s.cells_steep), static_cast<unsigned long long>(s.cells_sparse));
  std::printf("  weld-zone retention %.1f%% (%llu of %llu weld-zone points)\n",
              100.0 * static_cast<double>(weld_kept) / static_cast<double>(std::max<std::uint64_t>(weld_in, 1)),
              static_cast<unsigned long long>(weld_kept), static_cast<unsigned long long>(weld_in));
  std::printf("  pipeline %.3f s, %.1f M points/s; per-scanline push latency median %.1f us, p99 %.1f us, max %.1f us\n",
              seconds, static_cast<double>(s.points_in) / seconds / 1e6, lat[lat.size() / 2],
              lat[static_cast<std::size_t>(0.99 * static_cast<double>(lat.size() - 1))], lat.back());
  std::printf("  memory: state %zu bytes (the whole budget, fixed at start-up); peak live cells %llu, live points %llu\n\n",
              st.state_bytes(), static_cast<unsigned long long>(s.peak_live_cells),
              static_cast<unsigned long long>(s.peak_live_points));
}

int demo(const DemoOptions& o) {
  const ss::SimConfig& sc = o.sc;
  std::printf("seamstream demo: simulated T-profile plate, %.0f mm long, flange %.0f mm, web %.0f mm, fillet legs %.1f mm,\n"
              "  %u sensor(s) x %u points per profile, a profile every %.2f mm, range noise %.3f mm\n\n",
              static_cast<double>(sc.length_mm), static_cast<double>(sc.flange_width_mm), static_cast<double>(sc.web_height_mm),
              static_cast<double>(sc.weld_leg_mm), sc.sensors, sc.points_per_profile,
              static_cast<double>(sc.travel_step_mm), static_cast<double>(sc.range_noise_mm));

  // 1. The default configuration, streamed scanline by scanline.
  ss::Config cfg;
  std::string err;
  auto h = ss::Harness::make(cfg, ss::budget_for_sim(sc), &err);
  if (!h) die(err);
  h->collect = !o.picture.empty();  // counting only, unless a picture needs the points
  if (h->collect) {
    h->kept.reserve(ss::ProfileSim(sc).scanlines() * sc.points_per_profile);
    h->kept_class.reserve(h->kept.capacity());
  }
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<double> lat;
  lat.reserve(sim.scanlines());
  std::uint64_t weld_in = 0;
  ss::Scanline l;
  double seconds = 0;
  while (sim.next(buf.data(), &l)) {
    for (std::size_t i = 0; i < l.count; ++i) weld_in += ss::sim_label(buf[i].tag) == ss::SimLabel::kWeld;
    const auto t0 = Clock::now();
    (void)h->stage().push(l);
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    seconds += dt;
    lat.push_back(dt * 1e6);
  }
  {
    const auto t0 = Clock::now();
    (void)h->stage().flush();
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  print_default_run(h->stage(), weld_in, h->emitted_weld, seconds, lat);
  if (!o.picture.empty()) {
    Picture pic;
    for (std::size_t i = 0; i < h->kept.size(); ++i) pic.add(h->kept[i], h->kept_class[i]);
    if (!pic.write(o.picture, &err)) die(err, 1);
    std::printf("  picture of the kept points: %s\n\n", o.picture.c_str());
  }
  h.reset();

  // 2. The paper's Table 2: all six methods (paper 000's five and paper 002's) at the same reduction rate.
  std::printf("Table 2 on this scan: six methods at the same reduction rate (target 15%%):\n");
  const bool with_error = !o.no_error;
  const auto rows = table2(sc, 0.15f, with_error);
  print_table2(rows, with_error);
  std::printf("octree-curvature retains %.2fx the weld-zone fraction of the bounding-box method (paper: 30.31%% vs 10.61%%, 2.86x)\n",
              rows[0].weld.rate() / std::max(1e-9, rows[1].weld.rate()));
  std::printf("paper 002's feature mode retains %.2fx (docs/algorithm.md, \"The feature mode\")\n",
              rows[5].weld.rate() / std::max(1e-9, rows[1].weld.rate()));

  // 3. The weld seam, from the raw profiles and from the cloud kept at 15%, against the truth.
  std::printf("\nthe weld seam (docs/seam.md), against the simulator's true seam:\n");
  for (const float keep : {0.0f, 0.15f}) {
    ss::SeamEvalOptions so;
    so.target_keep = keep;
    const ss::SeamEval e = ss::evaluate_seam(sc, so);
    std::printf("  %-26s %llu vertices, root RMS %.4f mm (max %.3f), toes RMS %.4f mm (max %.3f), coverage %.1f%%, "
                "%.1f us a profile\n",
                keep > 0 ? "from the cloud kept at 15%:" : "from the raw profiles:", static_cast<unsigned long long>(e.vertices),
                e.root_rms_mm, e.root_max_mm, e.toe_rms_mm, e.toe_max_mm, 100.0 * e.coverage(), e.extract_ns_per_profile * 1e-3);
  }
  std::printf("  a vertex every %.0f mm a side, %.0f mm of travel after its profile (half the smoothing window)\n",
              static_cast<double>(ss::seam::TrackerConfig{}.step_mm), 0.5 * static_cast<double>(ss::seam::TrackerConfig{}.window_mm));
  return 0;
}
}  // namespace

Command add_demo(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* c = app.add_subcommand("demo", "stream the simulated default scan through the pipeline and print its figures");
  add_sim_options(c, &o->sc);
  c->add_flag("--no-error", o->no_error, "skip the surface-error columns of the comparison (faster)");
  c->add_option("--picture", o->picture, "a top view of the kept points (PNG)");
  return {c, [o] { return demo(*o); }};
}

}  // namespace cli
