// The USB path's figures (Google Benchmark): the sustained rate through the emulated profiler (the
// real libusb and deframer, the device answered by umockdev in this process: an upper bound on what
// the host side costs, not a bus figure), and the transfer pool's memory for a profile rate.
//   build/bin/seamstream_usb_bench
#include <benchmark/benchmark.h>
#include <time.h>

#include "usb_emu.hpp"

namespace dr = seamstream::drivers;
namespace pr = seamstream::proto;

namespace {

void BM_Usb_EmulatedProfilerToRecords(benchmark::State& state) {
  seamstream::SimWire wire;
  const auto stream = usbemu::sim_records(100.0f, &wire);
  const std::size_t count = wire.dgs.size();
  std::uint64_t points = 0;
  for (const seamstream::SimDatagram& d : wire.dgs) points += (d.len - 52) / 12;  // XYZ: header 48 + CRC 4, 12 bytes a point
  std::uint64_t got = 0;
  double cpu_ns = 0;
  const auto thread_cpu = [] {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) * 1e9 + static_cast<double>(t.tv_nsec);
  };
  for (auto _ : state) {
    state.PauseTiming();
    usbemu::Device dev;
    dev.stream = stream;
    dev.plug();
    std::string err;
    auto src = usbemu::open_source(dev, &err);
    if (!src) return state.SkipWithError(err.c_str());
    got = 0;
    state.ResumeTiming();
    const double c0 = thread_cpu();
    while (got < count)
      if (src->poll(10, [](void* n, const pr::usb::RecordHeader&, const std::uint8_t*, std::size_t) { ++*static_cast<std::uint64_t*>(n); },
                    &got, &err) < 0)
        return state.SkipWithError(err.c_str());
    cpu_ns += thread_cpu() - c0;
    state.PauseTiming();
    src.reset();
    state.ResumeTiming();
  }
  const double it = static_cast<double>(state.iterations());
  state.counters["MB/s"] = benchmark::Counter(static_cast<double>(stream.size()) * it / 1e6, benchmark::Counter::kIsRate);
  state.counters["records/s"] = benchmark::Counter(static_cast<double>(count) * it, benchmark::Counter::kIsRate);
  state.counters["Mpts/s"] = benchmark::Counter(static_cast<double>(points) * it / 1e6, benchmark::Counter::kIsRate);
  // The polling thread's CPU a million points: libusb, the deframer, and libusb's loop spinning on
  // the emulator's always-ready descriptor while it has nothing to reap (an upper bound).
  state.counters["cpu_ms_per_Mpt"] = cpu_ns / 1e6 / (static_cast<double>(points) * it / 1e6);
}

// The pool at a profile rate (Hz, the argument) of 1,496-byte profiles on a high-speed device.
void BM_Usb_PoolMemoryAtRate(benchmark::State& state) {
  usbemu::Device dev;
  dev.info.profile_rate_mhz = static_cast<std::uint32_t>(state.range(0)) * 1000u;
  dev.plug();
  std::string err;
  auto src = usbemu::open_source(dev, &err);
  if (!src) return state.SkipWithError(err.c_str());
  for (auto _ : state) benchmark::DoNotOptimize(src->pool_bytes());
  state.counters["pool_bytes"] = static_cast<double>(src->pool_bytes());
  state.counters["transfers"] = src->transfers();
  state.counters["transfer_bytes"] = static_cast<double>(src->transfer_bytes());
}

}  // namespace

BENCHMARK(BM_Usb_EmulatedProfilerToRecords)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Usb_PoolMemoryAtRate)->Arg(100)->Arg(1000)->Arg(5000)->Arg(10000)->Iterations(1);
BENCHMARK_MAIN();
