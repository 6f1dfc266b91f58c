// Laser-line extraction throughput (Google Benchmark), the README's figure:
//   build/bin/seamstream_bench --benchmark_filter=LaserLine
// 1280 x 256 frames of a stripe with noise, 8-bit and 12-bit (in 16-bit pixels), per method.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "seamstream/core/rng.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace op = seamstream::optics;

namespace {
constexpr std::uint32_t kW = 1280, kH = 256;

std::vector<std::uint8_t> frame(int bytes, double amp) {
  std::vector<std::uint8_t> f(std::size_t{kW} * kH * static_cast<std::size_t>(bytes));
  seamstream::Rng rng(5);
  for (std::uint32_t r = 0; r < kH; ++r)
    for (std::uint32_t c = 0; c < kW; ++c) {
      const double centre = 100.0 + 0.05 * c + 10.0 * std::sin(0.01 * c);
      const double d = (r - centre) / 2.0;
      const double v = std::clamp(0.05 * amp + amp * std::exp(-0.5 * d * d) + 0.01 * amp * rng.normal(), 0.0, amp);
      const auto px = static_cast<unsigned>(std::lround(v));
      const std::size_t i = (std::size_t{r} * kW + c) * static_cast<std::size_t>(bytes);
      f[i] = static_cast<std::uint8_t>(px & 0xFF);
      if (bytes == 2) f[i + 1] = static_cast<std::uint8_t>(px >> 8);
    }
  return f;
}

void run(benchmark::State& state, int bytes, op::LineMethod m, op::LineKernel k = op::LineKernel::kAuto) {
  const auto f = frame(bytes, bytes == 1 ? 220.0 : 3500.0);
  std::vector<unsigned char> mem(op::LineExtractor::required_bytes(kW) + 16);
  op::LineExtractor* x = op::LineExtractor::create(kW, seamstream::align_up(mem.data(), 16), mem.size() - 16);
  std::vector<op::LinePoint> out(kW);
  op::LineConfig cfg;
  cfg.method = m;
  cfg.kernel = k;
  cfg.saturation = bytes == 1 ? 255 : 4095;
  cfg.min_peak = bytes == 1 ? 40 : 640;
  const op::Image img{f.data(), kW, kH, std::size_t{kW} * static_cast<std::size_t>(bytes), static_cast<std::uint8_t>(bytes), 1};
  for (auto _ : state) {
    benchmark::DoNotOptimize(x->extract(img, cfg, out.data()));
    benchmark::ClobberMemory();
  }
  state.counters["Mpix/s"] = benchmark::Counter(static_cast<double>(kW) * kH * static_cast<double>(state.iterations()) / 1e6,
                                                benchmark::Counter::kIsRate);
  state.counters["profiles/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(x->kernel());
}
}  // namespace

static void BM_LaserLine_8bit_CoG(benchmark::State& s) { run(s, 1, op::LineMethod::kCentreOfGravity); }
static void BM_LaserLine_8bit_Gauss(benchmark::State& s) { run(s, 1, op::LineMethod::kGauss3); }
static void BM_LaserLine_8bit_BR4(benchmark::State& s) { run(s, 1, op::LineMethod::kBlaisRioux4); }
static void BM_LaserLine_12bit_CoG(benchmark::State& s) { run(s, 2, op::LineMethod::kCentreOfGravity); }
// The scalar reference beside the kernel the default picks (the label says which).
static void BM_LaserLine_8bit_CoG_Scalar(benchmark::State& s) { run(s, 1, op::LineMethod::kCentreOfGravity, op::LineKernel::kScalar); }
static void BM_LaserLine_12bit_CoG_Scalar(benchmark::State& s) { run(s, 2, op::LineMethod::kCentreOfGravity, op::LineKernel::kScalar); }
BENCHMARK(BM_LaserLine_8bit_CoG)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LaserLine_8bit_CoG_Scalar)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LaserLine_12bit_CoG_Scalar)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LaserLine_8bit_Gauss)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LaserLine_8bit_BR4)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LaserLine_12bit_CoG)->Unit(benchmark::kMicrosecond);
