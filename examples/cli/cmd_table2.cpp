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

std::vector<ss::MethodResult> table2(const ss::SimConfig& sc, float target, bool with_error) {
  std::vector<ss::MethodResult> rows;
  for (ss::Mode m : {ss::Mode::kOctreeCurvature, ss::Mode::kBoundingBox, ss::Mode::kRandom, ss::Mode::kGravity,
                     ss::Mode::kCurvatureSampling}) {
    std::fprintf(stderr, "seamstream: running %s...\n", ss::mode_name(m));
    rows.push_back(ss::run_method_on_sim(sc, m, target, with_error));
  }
  return rows;
}

Command add_table2(CLI::App& app) {
  struct Options {
    ss::SimConfig sc;
    double target = 0.15;
    bool error = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand("table2", "the paper's Table 2 on the simulator: five methods at one keep rate");
  add_sim_options(c, &o->sc);
  c->add_option("--target-keep", o->target, "the keep rate of every method")->check(within(0.0001, 1))->capture_default_str();
  c->add_flag("--error", o->error, "add the error columns (distance to the nearest kept point)");
  return {c, [o] {
            const auto rows = table2(o->sc, static_cast<float>(o->target), o->error);
            print_table2(rows, o->error);
            std::printf("octree / bbox weld-zone retention: %.2fx\n", rows[0].weld.rate() / std::max(1e-9, rows[1].weld.rate()));
            return 0;
          }};
}

}  // namespace cli
