// The seam stage's cost (Google Benchmark): a profile through the joint extractor and the seam
// tracker, on the simulator's default profiles (800 points, two sensors). README figure:
//   build/bin/seamstream_bench --benchmark_filter=Seam
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"
#include "sim_scan.hpp"

namespace ss = seamstream;

namespace {

using Profiles = bench::SimScan;

const Profiles& profiles(float noise_mm) {
  static Profiles p[2];
  Profiles& r = p[noise_mm > 0.03f ? 1 : 0];
  if (r.lines.empty()) {
    ss::SimConfig sc;
    sc.length_mm = 100.0f;
    sc.range_noise_mm = noise_mm;
    r = bench::sim_scan(sc);
  }
  return r;
}

void run(benchmark::State& state, float noise_mm, bool track) {
  const Profiles& pr = profiles(noise_mm);
  ss::seam::JointExtractor ex;
  ss::seam::SeamTracker tr;
  ss::ArenaLayout count;
  ex.layout(count, 4096);
  tr.layout(count, 128);
  std::unique_ptr<unsigned char[]> mem(new unsigned char[count.bytes() + ss::kArenaAlignment]);
  ss::ArenaLayout a(ss::align_up(mem.get(), ss::kArenaAlignment));
  ex.layout(a, 4096);
  tr.layout(a, 128);
  (void)ex.configure({});
  std::uint64_t vertices = 0;
  (void)tr.configure({}, [](void* c, const ss::seam::SeamVertex&) { ++*static_cast<std::uint64_t*>(c); }, &vertices);
  std::size_t i = 0, done = 0;
  for (auto _ : state) {
    const ss::Scanline& l = pr.lines[i];
    ss::seam::Joint j[2];
    const int k = ex.extract(l.points, l.count, j);
    if (track)
      for (int q = 0; q < k; ++q) tr.add(j[q], l.header.timestamp_ns);
    benchmark::DoNotOptimize(j);
    if (++i == pr.lines.size()) {
      i = 0;
      tr.flush();
    }
    ++done;
  }
  state.counters["profiles_per_s"] = benchmark::Counter(static_cast<double>(done), benchmark::Counter::kIsRate);
  state.counters["points"] = static_cast<double>(pr.lines[0].count);
}

void BM_Seam_Profile(benchmark::State& s) { run(s, 0.02f, true); }
void BM_Seam_Profile_ExtractOnly(benchmark::State& s) { run(s, 0.02f, false); }
void BM_Seam_Profile_Noise50um(benchmark::State& s) { run(s, 0.05f, true); }

}  // namespace

BENCHMARK(BM_Seam_Profile)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Seam_Profile_ExtractOnly)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Seam_Profile_Noise50um)->Unit(benchmark::kMicrosecond);
