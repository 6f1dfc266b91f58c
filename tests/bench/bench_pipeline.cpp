// Core pipeline benchmarks (Google Benchmark). Figures in README.md come from here:
//   build/bin/seamstream_bench --benchmark_filter=Pipeline
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <time.h>

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"
#include "seamstream/split_simplifier.hpp"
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

// Issue #38, section 2: the two-sensor scans over threads, wall clock (UseRealTime). threads 1: the
// plain Simplifier on this thread; 2: a SplitSimplifier of two lanes (by sensor), the balanced
// drive: this thread pushing and merging and, when a push is full, stepping whichever lane is free
// (step_any as the merger), a second thread stepping whichever lane is free (the library creates none).
// line_p99_us: from a scanline's push to the merge of the cells it finished (threads 1: its push).
std::int64_t thread_cpu_ns() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

// CPU time this thread spent yielding (waiting for the other), to tell busy from idle.
thread_local std::int64_t t_idle_ns = 0;
void idle_yield() {
  const std::int64_t c0 = thread_cpu_ns();
  std::this_thread::yield();
  t_idle_ns += thread_cpu_ns() - c0;
}

// A stepping thread whose lane's output is full: the merger is behind (a merger's step merges by itself).
void wait_yield(void*, std::uint32_t) { idle_yield(); }

void run_split(benchmark::State& state, const Scan& scan, bool borrow = false) {
  // -2: the two lanes stepped on this thread alone (the split's own cost, without a second core).
  const bool serial = state.range(0) < 0;
  const auto threads = static_cast<std::uint32_t>(serial ? -state.range(0) : state.range(0));
  ss::Config cfg;
  cfg.target_keep = 0.15f;
  ss::Budget bud;
  ss::SplitBudget sb;
  sb.lanes = threads;
  sb.in_lines = 256;
  const std::size_t need = threads == 1 ? ss::Simplifier::required_bytes(cfg, bud) : ss::SplitSimplifier::required_bytes(cfg, bud, sb);
  std::unique_ptr<unsigned char[]> raw(new unsigned char[need + 64]);
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.get()) + 63) / 64 * 64);
  std::vector<double> lat_ns;
  std::vector<std::chrono::steady_clock::time_point> pushed(scan.lines.size());
  lat_ns.reserve(scan.lines.size());
  std::uint64_t kept = 0;
  std::atomic<std::int64_t> helper_cpu_ns{0};
  std::int64_t main_cpu_ns = 0;
  for (auto _ : state) {
    state.PauseTiming();
    lat_ns.clear();
    kept = 0;
    ss::Status st;
    ss::Simplifier* one = nullptr;
    ss::SplitSimplifier* sp = nullptr;
    if (threads == 1) one = ss::Simplifier::create(cfg, bud, arena, need, count_emit, &kept, &st);
    else sp = ss::SplitSimplifier::create(cfg, bud, sb, arena, need, count_emit, &kept, ss::SplitHooks{&wait_yield, nullptr, nullptr}, &st);
    if (one == nullptr && sp == nullptr) {
      state.SkipWithError("create failed");
      return;
    }
    std::atomic<bool> stop{false};
    std::vector<std::thread> helpers;
    state.ResumeTiming();
    const std::int64_t main0 = thread_cpu_ns();
    t_idle_ns = 0;
    if (one != nullptr) {
      for (const ss::Scanline& l : scan.lines) {
        const auto t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(one->push(l));
        lat_ns.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
      }
      benchmark::DoNotOptimize(one->flush());
    } else {
      for (std::uint32_t i = 1; i < threads && !serial; ++i)
        helpers.emplace_back([sp, &stop, &helper_cpu_ns] {
          const std::int64_t c0 = thread_cpu_ns();
          t_idle_ns = 0;
          for (unsigned idle = 0; !stop.load(std::memory_order_relaxed);)
            if (sp->step_any() == ss::Status::kOk) idle = 0;
            else if (++idle > 64) idle_yield();
          helper_cpu_ns.fetch_add(thread_cpu_ns() - c0 - t_idle_ns);
        });
      std::size_t merged = 0;
      const auto merge = [&] {
        (void)sp->poll();
        const auto now = std::chrono::steady_clock::now();
        for (const std::size_t m = std::min<std::size_t>(sp->merged_inputs(), scan.lines.size()); merged < m; ++merged)
          lat_ns.push_back(std::chrono::duration<double, std::nano>(now - pushed[merged]).count());
      };
      // Both lanes held by the other thread (or empty): let it run (alone, -2, this thread steps them all).
      const auto help = [&] {
        const bool stepped = sp->step_any(ss::StepAs::kMerger) == ss::Status::kOk;
        merge();
        if (!stepped && !serial) idle_yield();
      };
      for (std::size_t k = 0; k < scan.lines.size(); ++k) {
        pushed[k] = std::chrono::steady_clock::now();
        while ((borrow ? sp->push_borrowed(scan.lines[k]) : sp->push(scan.lines[k])) == ss::Status::kOutputFull) help();
        merge();
      }
      while (sp->finish() == ss::Status::kOutputFull) help();
      while (!sp->done()) help();
      stop = true;
      for (auto& h : helpers) h.join();
    }
    main_cpu_ns += thread_cpu_ns() - main0 - t_idle_ns;
  }
  std::sort(lat_ns.begin(), lat_ns.end());
  const auto q = [&](double f) { return lat_ns[static_cast<std::size_t>(f * static_cast<double>(lat_ns.size() - 1))]; };
  state.counters["Mpts/s"] = benchmark::Counter(static_cast<double>(scan.points.size()) * static_cast<double>(state.iterations()) / 1e6,
                                                benchmark::Counter::kIsRate);
  state.counters["keep"] = static_cast<double>(kept) / static_cast<double>(scan.points.size());
  state.counters["line_p50_us"] = q(0.5) / 1e3;
  state.counters["line_p99_us"] = q(0.99) / 1e3;
  // Busy CPU time an iteration, each thread (its CPU time less the time it yielded waiting for the
  // other): on a shared machine the wall clock waits for the scheduler; the busier thread's is
  // what two free cores would take.
  const double it = static_cast<double>(state.iterations());
  state.counters["main_cpu_ms"] = static_cast<double>(main_cpu_ns) / it / 1e6;
  state.counters["helper_cpu_ms"] = static_cast<double>(helper_cpu_ns.load()) / it / 1e6;
}

void BM_Split_Octree_Target15(benchmark::State& s) { run_split(s, scan_2m()); }
void BM_Split_Octree_Target15_Grid025(benchmark::State& s) { run_split(s, scan_grid025()); }
// push_borrowed: the lanes read the scan in memory, the pushing thread copies nothing.
void BM_Split_Octree_Target15_Borrowed(benchmark::State& s) { run_split(s, scan_2m(), true); }
void BM_Split_Octree_Target15_Grid025_Borrowed(benchmark::State& s) { run_split(s, scan_grid025(), true); }

}  // namespace

BENCHMARK(BM_Split_Octree_Target15)->Arg(1)->Arg(-2)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Split_Octree_Target15_Grid025)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Split_Octree_Target15_Borrowed)->Arg(-2)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Split_Octree_Target15_Grid025_Borrowed)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);

BENCHMARK(BM_Pipeline_Octree)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pipeline_Octree_Target15)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pipeline_Octree_Target15_Grid025)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_Pipeline_BoundingBox_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Random_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Gravity_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Curvature_Target15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pipeline_Feature_Target15)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
