// Camera frames to reduced cloud, end to end on one thread (Google Benchmark): each frame's stripe
// extracted, triangulated through the calibration (drivers::FrameProfiler) and pushed through the
// simplifier at a 15% target, as `run --source frames:` and `v4l2:` do, with the frames already in
// memory (no disk, no capture). The frames are the simulator's:
//   build/bin/seamstream sim --frames /tmp/ss_frames --frame-width 1280 --frame-height 256 --length-mm 150
//   SEAMSTREAM_BENCH_FRAMES=/tmp/ss_frames build/bin/seamstream_bench --benchmark_filter=Frames
// Without SEAMSTREAM_BENCH_FRAMES the benchmark says so and skips.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/drivers/frame_profiler.hpp"
#include "seamstream/drivers/pgm_io.hpp"
#include "seamstream/simplifier.hpp"

namespace dr = seamstream::drivers;
namespace ss = seamstream;

namespace {

int f_bits(const dr::Pgm& f) { return f.maxval > 4095 ? 16 : (f.maxval > 255 ? 12 : 8); }

void count_emit(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(ctx) += n; }

void BM_Frames_ToReducedCloud(benchmark::State& state) {
  const char* dir = std::getenv("SEAMSTREAM_BENCH_FRAMES");
  if (dir == nullptr) return state.SkipWithError("set SEAMSTREAM_BENCH_FRAMES=DIR (seamstream sim --frames DIR)");
  std::string err;
  dr::Calibration cal;
  if (!dr::read_calibration(std::string(dir) + "/calib.yml", &cal, &err)) return state.SkipWithError(err.c_str());
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".pgm") names.push_back(e.path().string());
  std::sort(names.begin(), names.end());
  std::vector<dr::Pgm> frames(names.size());
  for (std::size_t k = 0; k < names.size(); ++k)
    if (!dr::read_pgm(names[k], &frames[k], &err)) return state.SkipWithError(err.c_str());
  if (frames.empty()) return state.SkipWithError("no .pgm frames there");
  ss::Config cfg;
  cfg.target_keep = 0.15f;
  ss::Budget bud;
  const std::size_t need = ss::Simplifier::required_bytes(cfg, bud);
  std::unique_ptr<unsigned char[]> raw(new unsigned char[need + 64]);
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.get()) + 63) / 64 * 64);
  dr::FrameProfiler fp(cal, frames[0].width);
  std::uint64_t kept = 0, points = 0;
  for (auto _ : state) {
    ss::Status st;
    ss::Simplifier* s = ss::Simplifier::create(cfg, bud, arena, need, count_emit, &kept, &st);
    kept = points = 0;
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const dr::Pgm& f = frames[k];
      const std::uint8_t bpp = f.bytes_per_pixel();
      const ss::optics::Image img{f.data.data(), f.width, f.height, std::size_t{f.width} * bpp, bpp, 1};
      const ss::Scanline& l = fp.profile(img, static_cast<std::uint32_t>(k), 0, static_cast<double>(k) * cal.travel_mm_per_frame, f.maxval);
      points += l.count;
      benchmark::DoNotOptimize(s->push(l));
    }
    benchmark::DoNotOptimize(s->flush());
  }
  const double it = static_cast<double>(state.iterations()), n = static_cast<double>(frames.size());
  const double pix = static_cast<double>(frames[0].width) * frames[0].height;
  state.counters["frames/s"] = benchmark::Counter(n * it, benchmark::Counter::kIsRate);
  state.counters["Mpix/s"] = benchmark::Counter(n * pix * it / 1e6, benchmark::Counter::kIsRate);
  state.counters["Mpts/s"] = benchmark::Counter(static_cast<double>(points) * it / 1e6, benchmark::Counter::kIsRate);
  state.counters["frames"] = n;
  state.counters["keep"] = points != 0 ? static_cast<double>(kept) / static_cast<double>(points) : 0.0;
  state.SetLabel(std::to_string(frames[0].width) + "x" + std::to_string(frames[0].height) + " " + std::to_string(f_bits(frames[0])) + "-bit");
}

}  // namespace

BENCHMARK(BM_Frames_ToReducedCloud)->Unit(benchmark::kMillisecond);
