// The stream's filters (filter/stream_filter.hpp), one thread (Google Benchmark): the
// simulator's default scan shortened to 100 mm (641,600 points, 1% spurious returns), scanline by
// scanline, with the outlier test on the scan grid (K 10, 1 sigma) and with pass-through limits.
//   build/bin/seamstream_bench --benchmark_filter=StreamFilter
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "seamstream/filter/stream_filter.hpp"
#include "seamstream/host/sim.hpp"
#include "sim_scan.hpp"

namespace ss = seamstream;

namespace {

using Lines = bench::SimScan;

const Lines& scan() {
  static const Lines s = [] {
    ss::SimConfig sc;
    sc.length_mm = 100;
    sc.outlier = 0.01f;
    return bench::sim_scan(sc);
  }();
  return s;
}

void run(benchmark::State& s, unsigned k, bool limits) {
  const Lines& sc = scan();
  ss::filter::StreamFilterConfig cfg;
  cfg.sor_k = k;
  if (limits) {
    cfg.limits[0] = {2, -5.0f, 60.0f};
    cfg.limits[1] = {1, -90.0f, 90.0f};
    cfg.n_limits = 2;
  }
  const std::size_t need = ss::filter::StreamFilter::required_bytes(cfg);
  std::unique_ptr<unsigned char[]> raw(new unsigned char[need + 16]);
  void* mem = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.get()) + 15) / 16 * 16);
  std::uint64_t out = 0;
  std::size_t points = 0;
  for (const auto& l : sc.lines) points += l.count;
  for (auto _ : s) {
    ss::filter::StreamFilter f;
    if (!f.init(mem, need, cfg, [](void* c, const ss::Scanline& l) { *static_cast<std::uint64_t*>(c) += l.count; }, &out))
      return s.SkipWithError("init");
    out = 0;
    for (const auto& l : sc.lines) f.push(l);
    f.flush();
    benchmark::DoNotOptimize(out);
  }
  s.counters["Mpts/s"] = benchmark::Counter(static_cast<double>(points) * static_cast<double>(s.iterations()) / 1e6,
                                            benchmark::Counter::kIsRate);
  s.counters["kept"] = static_cast<double>(out) / static_cast<double>(points);
  s.counters["state_bytes"] = static_cast<double>(need);
}

void BM_StreamFilter_PassThrough(benchmark::State& s) { run(s, 0, true); }
void BM_StreamFilter_Sor10(benchmark::State& s) { run(s, 10, false); }
void BM_StreamFilter_Sor30(benchmark::State& s) { run(s, 30, false); }

}  // namespace

BENCHMARK(BM_StreamFilter_PassThrough)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StreamFilter_Sor10)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StreamFilter_Sor30)->Unit(benchmark::kMillisecond);
