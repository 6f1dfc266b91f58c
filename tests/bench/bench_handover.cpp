// The hand-over of the two-core C ABI (seamstream_split.h) alone, without the reduction behind it:
// a 400-point scanline copied into a PointChannel (what ss_split_push does) and taken out on the
// other side (what ss_split_step does before ss_push), with the channel of ss_split_default_budget
// (4 entries, 4 lines' points). docs/performance.md, "Two cores from C".
//   BM_Handover_OneThread   both sides on one thread: the instructions' cost, caches hot
//   BM_Handover_TwoThreads  a producer thread and this one: the points cross between cores (or
//                           between time slices when the two threads share one)
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstring>
#include <thread>
#include <vector>

#include "seamstream/core/point_channel.hpp"
#include "seamstream/core/types.hpp"

namespace ss = seamstream;

namespace {

constexpr std::size_t kLine = 400;

struct Entry {
  std::uint32_t start;
  std::uint32_t count;
  std::uint32_t seq;
};

struct Channel {
  std::vector<Entry> recs = std::vector<Entry>(4);
  std::vector<ss::Point> pool = std::vector<ss::Point>(4 * kLine);
  ss::PointChannel<Entry> ch;
  Channel() { ch.reset(recs.data(), recs.size(), pool.data(), pool.size()); }
};

std::vector<ss::Point> make_line() {
  std::vector<ss::Point> line(kLine);
  for (std::size_t i = 0; i < kLine; ++i) line[i] = ss::Point{float(i), 1.0f, 2.0f, 100.0f, std::uint32_t(i)};
  return line;
}

// The consumer's use of the points: their tags summed (ss_push reads every point too).
std::uint64_t consume(ss::PointChannel<Entry>& ch, bool* got) {
  const ss::Point* pts = nullptr;
  const Entry* e = ch.peek(&pts);
  *got = e != nullptr;
  if (e == nullptr) return 0;
  std::uint64_t sum = 0;
  for (std::uint32_t i = 0; i < e->count; ++i) sum += pts[i].tag;
  ch.pop();
  return sum;
}

void BM_Handover_OneThread(benchmark::State& state) {
  Channel c;
  const std::vector<ss::Point> line = make_line();
  std::uint64_t sum = 0;
  for (auto _ : state) {
    ss::Point* dst = c.ch.reserve(kLine);
    std::memcpy(static_cast<void*>(dst), line.data(), kLine * sizeof(ss::Point));
    c.ch.commit(Entry{0, 0, 0}, kLine);
    bool got = false;
    sum += consume(c.ch, &got);
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations() * std::int64_t(kLine));
  state.counters["ns_per_point"] =
      benchmark::Counter(double(state.iterations() * std::int64_t(kLine)), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Handover_OneThread);

// 20,000 lines an iteration from a producer thread; this thread takes them.
void BM_Handover_TwoThreads(benchmark::State& state) {
  constexpr std::uint32_t kLines = 20000;
  const std::vector<ss::Point> line = make_line();
  std::uint64_t sum = 0;
  for (auto _ : state) {
    Channel c;
    std::thread producer([&] {
      for (std::uint32_t k = 0; k < kLines; ++k) {
        ss::Point* dst;
        while ((dst = c.ch.reserve(kLine)) == nullptr) std::this_thread::yield();
        std::memcpy(static_cast<void*>(dst), line.data(), kLine * sizeof(ss::Point));
        c.ch.commit(Entry{0, 0, k}, kLine);
      }
    });
    for (std::uint32_t k = 0; k < kLines;) {
      bool got = false;
      sum += consume(c.ch, &got);
      if (got) ++k;
      else std::this_thread::yield();
    }
    producer.join();
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations() * std::int64_t(kLines) * std::int64_t(kLine));
  state.counters["ns_per_point"] = benchmark::Counter(double(state.iterations() * std::int64_t(kLines) * std::int64_t(kLine)),
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Handover_TwoThreads)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
