// seamstream table2 [--error] [--target-keep F] [sim options]: the paper's Table 2 on the simulator.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/host/harness.hpp"

namespace cli {

void print_table2(const std::vector<ss::MethodResult>& rows, bool with_error) {
  std::printf("%-26s", "method");
  for (const auto& r : rows) std::printf(" %12s", ss::mode_name(r.mode));
  std::printf("\n%-26s", "scanline slots");
  for (const auto& r : rows) std::printf(" %12zu", r.slots);
  std::printf("\n%-26s", "total points (measured)");
  for (const auto& r : rows) std::printf(" %12zu", r.points_in);
  std::printf("\n%-26s", "remaining points");
  for (const auto& r : rows) std::printf(" %12zu", r.points_out);
  std::printf("\n%-26s", "reduction rate");
  for (const auto& r : rows) std::printf(" %11.2f%%", 100.0 * r.reduction_rate);
  std::printf("\n%-26s", "weld-zone retention");
  for (const auto& r : rows) std::printf(" %11.2f%%", 100.0 * r.weld.rate());
  if (with_error) {
    std::printf("\n%-26s", "error max (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error.max_mm);
    std::printf("\n%-26s", "error mean (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error.mean_mm);
    std::printf("\n%-26s", "error RMS (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error.rms_mm);
    std::printf("\n%-26s", "surface error max (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error_surface.max_mm);
    std::printf("\n%-26s", "surface error mean (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error_surface.mean_mm);
    std::printf("\n%-26s", "surface error RMS (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error_surface.rms_mm);
  }
  std::printf("\n%-26s", "pipeline time (s)");
  for (const auto& r : rows) std::printf(" %12.4f", r.seconds);
  std::printf("\n%-26s", "throughput (Mpts/s)");
  for (const auto& r : rows) std::printf(" %12.1f", static_cast<double>(r.points_in) / r.seconds / 1e6);
  std::printf("\n");
}

std::vector<ss::MethodResult> table2(const ss::SimConfig& sc, float target, bool with_error, const ss::Config& base) {
  std::vector<ss::MethodResult> rows;
  for (ss::Mode m : {ss::Mode::kOctreeCurvature, ss::Mode::kBoundingBox, ss::Mode::kRandom, ss::Mode::kGravity,
                     ss::Mode::kCurvatureSampling, ss::Mode::kFeature}) {
    std::fprintf(stderr, "seamstream: running %s...\n", ss::mode_name(m));
    ss::Config cfg = base;
    cfg.mode = m;
    cfg.target_keep = target;
    rows.push_back(ss::run_config_on_sim(sc, cfg, with_error));
  }
  return rows;
}

Command add_table2(CLI::App& app) {
  struct Options {
    ss::SimConfig sc;
    double target = 0.15;
    bool error = false;
    ss::Config base;  // the feature column's thresholds
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand("table2", "the paper's Table 2 on the simulator: six methods (paper 000's five and paper 002's) at one keep rate");
  add_sim_options(c, &o->sc);
  c->add_option("--target-keep", o->target, "the keep rate of every method")->check(within(0.0001, 1))->capture_default_str();
  c->add_flag("--error", o->error, "add the error columns (distance to the nearest kept point)");
  c->add_option("--feature-reach-mm", o->base.feature_reach_mm, "the feature column's neighbourhood reach (0: derived)")->check(zero_or_within(0.001, 1000));
  c->add_option("--feature-edge-sigma", o->base.feature_edge_sigma, "the feature column's edge test")->check(within(0, 100))->capture_default_str();
  c->add_option("--feature-ridge", o->base.feature_ridge, "the feature column's C_T")->check(within(0, 1000))->capture_default_str();
  c->add_option("--feature-potential", o->base.feature_potential, "the feature column's T_g")->check(within(0, 1))->capture_default_str();
  c->add_option("--flat-share", o->base.flat_share, "every column's guaranteed share of the target for flat (non-feature) points")
      ->check(within(0, 1))->capture_default_str();
  return {c, [o] {
            const auto rows = table2(o->sc, static_cast<float>(o->target), o->error, o->base);
            print_table2(rows, o->error);
            std::printf("octree / bbox weld-zone retention: %.2fx\n", rows[0].weld.rate() / std::max(1e-9, rows[1].weld.rate()));
            std::printf("feature / bbox weld-zone retention: %.2fx\n", rows[5].weld.rate() / std::max(1e-9, rows[1].weld.rate()));
            return 0;
          }};
}

}  // namespace cli
