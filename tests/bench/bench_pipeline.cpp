// Core pipeline benchmarks (Google Benchmark). Figures in README.md come from here:
//   build/bin/seamstream_bench --benchmark_filter=Pipeline
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <vector>

#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"
#include "sim_scan.hpp"

namespace ss = seamstream;

namespace {

using Scan = bench::SimScan;

// The simulator's default scan, shortened to about 2 million points.
const Scan& scan_2m() {
  static const Scan s = [] {
    ss::SimConfig sc;
    sc.length_mm = 312.0f;
    return bench::sim_scan(sc);
  }();
  return s;
}

// The second scan: 0.25 mm between points along a profile and between profiles (520 points
// a profile), another seed, 2.1 M points; not a scan the defaults were tuned on.
const Scan& scan_grid025() {
  static const Scan s = [] {
    ss::SimConfig sc;
    sc.points_per_profile = 520;
    sc.travel_step_mm = 0.25f;
    sc.seed = 1234;
    return bench::sim_scan(sc);
  }();
  return s;
}

void count_emit(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) {
  *static_cast<std::uint64_t*>(ctx) += n;
}

void run_pipeline(benchmark::State& state, ss::Mode mode, float target, const Scan& scan = scan_2m()) {
  ss::Config cfg;
  cfg.mode = mode;
  cfg.target_keep = target;
  ss::Budget bud;
  if (mode == ss::Mode::kFeature) bud.max_scanline = 4096;  // its line rings: 13 lines of this a sensor
  const std::size_t need = ss::Simplifier::required_bytes(cfg, bud);
  std::unique_ptr<unsigned char[]> raw(new unsigned char[need + 64]);
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.get()) + 63) / 64 * 64);
  std::vector<double> lat_ns;
  lat_ns.reserve(scan.lines.size());
  std::uint64_t kept = 0;
  std::size_t state_bytes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    ss::Status st;
    ss::Simplifier* s = ss::Simplifier::create(cfg, bud, arena, need, count_emit, &kept, &st);
    lat_ns.clear();
    kept = 0;
    state.ResumeTiming();
    for (const ss::Scanline& l : scan.lines) {
      const auto t0 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(s->push(l));
      const auto t1 = std::chrono::steady_clock::now();
      lat_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
    benchmark::DoNotOptimize(s->flush());
    state_bytes = s->state_bytes();
  }
  std::sort(lat_ns.begin(), lat_ns.end());
  const auto q = [&](double f) { return lat_ns[static_cast<std::size_t>(f * static_cast<double>(lat_ns.size() - 1))]; };
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(scan.points.size()));
  state.counters["Mpts/s"] = benchmark::Counter(static_cast<double>(scan.points.size()) * static_cast<double>(state.iterations()) / 1e6,
                                                benchmark::Counter::kIsRate);
  state.counters["points"] = static_cast<double>(scan.points.size());
  state.counters["keep"] = static_cast<double>(kept) / static_cast<double>(scan.points.size());
  state.counters["line_p50_us"] = q(0.5) / 1e3;
  state.counters["line_p99_us"] = q(0.99) / 1e3;
  state.counters["line_max_us"] = lat_ns.back() / 1e3;
  state.counters["state_bytes"] = static_cast<double>(state_bytes);
}

void BM_Pipeline_Octree(benchmark::State& s) { run_pipeline(s, ss::Mode::kOctreeCurvature, 0.0f); }
void BM_Pipeline_Octree_Target15(benchmark::State& s) { run_pipeline(s, ss::Mode::kOctreeCurvature, 0.15f); }
void BM_Pipeline_Octree_Target15_Grid025(benchmark::State& s) {
  run_pipeline(s, ss::Mode::kOctreeCurvature, 0.15f, scan_grid025());
}
void BM_Pipeline_BoundingBox_Target15(benchmark::State& s) { run_pipeline(s, ss::Mode::kBoundingBox, 0.15f); }
void BM_Pipeline_Random_Target15(benchmark::State& s) { run_pipeline(s, ss::Mode::kRandom, 0.15f); }
void BM_Pipeline_Gravity_Target15(benchmark::State& s) { run_pipeline(s, ss::Mode::kGravity, 0.15f); }
void BM_Pipeline_Curvature_Target15(benchmark::State& s) { run_pipeline(s, ss::Mode::kCurvatureSampling, 0.15f); }
void BM_Pipeline_Feature_Target15(benchmark::State& s) { run_pipeline(s, ss::Mode::kFeature, 0.15f); }

}  // namespace

BENCHMARK(BM_Pipeline_Octree)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pipeline_Octree_Target15)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pipeline_Octree_Target15_Grid025)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pipeline_BoundingBox_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Random_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Gravity_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Curvature_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Feature_Target15)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
