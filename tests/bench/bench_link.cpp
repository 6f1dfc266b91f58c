// SSRF cloud frames (Google Benchmark): encoding the reduced cloud in 1400-byte frames, packed or
// varint, and decoding it again. The cells the simplifier kept of the simulator's default scan at
// a 15% target are collected once, so only the coding is timed.
//   build/bin/seamstream_bench --benchmark_filter=Ssrf
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "seamstream/core/crc32c.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/proto/out/frame.hpp"

namespace ss = seamstream;
namespace fr = seamstream::proto::frame;

namespace {

struct Kept {
  std::vector<ss::Point> pts;
  std::vector<std::size_t> begin;  // cell i is pts[begin[i], begin[i + 1])
  std::vector<ss::PointClass> cls;
};

const Kept& kept() {
  static const Kept k = [] {
    Kept out;
    ss::Config cfg;
    cfg.target_keep = 0.15f;
    std::string err;
    auto h = ss::Harness::make(
        cfg, ss::Budget{}, &err,
        [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
          auto* o = static_cast<Kept*>(c);
          o->begin.push_back(o->pts.size());
          o->pts.insert(o->pts.end(), p, p + n);
          o->cls.push_back(cell.cls);
        },
        &out);
    ss::ProfileSim sim{ss::SimConfig{}};
    std::vector<ss::Point> buf(sim.max_points());
    ss::Scanline l;
    while (sim.next(buf.data(), &l)) (void)h->stage().push(l);
    (void)h->stage().flush();
    out.begin.push_back(out.pts.size());
    return out;
  }();
  return k;
}

struct Frames {
  std::vector<std::vector<std::uint8_t>> v;
  std::uint64_t bytes = 0;
  bool keep = false;
  static void fn(void* c, const std::uint8_t* d, std::size_t n) {
    auto* f = static_cast<Frames*>(c);
    f->bytes += n;
    if (f->keep) f->v.emplace_back(d, d + n);
  }
};

void encode(fr::Coding coding, Frames* f) {
  const Kept& k = kept();
  fr::EncoderConfig ec;
  ec.coding = coding;
  auto enc = std::make_unique<fr::Encoder>();  // about 110 KB: not on the stack
  (void)enc->init(ec, &Frames::fn, f);
  for (std::size_t i = 0; i + 1 < k.begin.size(); ++i)
    enc->add_cell(k.pts.data() + k.begin[i], k.begin[i + 1] - k.begin[i], k.cls[i], 0, 0);
  enc->flush();
}

void BM_Ssrf_Encode(benchmark::State& s, fr::Coding coding) {
  const Kept& k = kept();
  Frames f;
  for (auto _ : s) {
    f.bytes = 0;
    encode(coding, &f);
  }
  const double n = static_cast<double>(k.pts.size());
  s.counters["Mpts/s"] = benchmark::Counter(n * static_cast<double>(s.iterations()) / 1e6, benchmark::Counter::kIsRate);
  s.counters["bytes/pt"] = static_cast<double>(f.bytes) / n;
}

void BM_Ssrf_Decode(benchmark::State& s, fr::Coding coding) {
  const Kept& k = kept();
  Frames f;
  f.keep = true;
  encode(coding, &f);
  std::uint64_t got = 0;
  for (auto _ : s) {
    fr::Receiver rx;
    got = 0;
    rx.init(nullptr, [](void* c, const fr::FrameHeader&, const ss::Point*, std::size_t n, ss::PointClass) {
      *static_cast<std::uint64_t*>(c) += n;
    }, &got);
    for (const auto& fm : f.v) benchmark::DoNotOptimize(rx.receive(fm.data(), fm.size()));
  }
  if (got != k.pts.size()) s.SkipWithError("the decoder lost points");
  s.counters["Mpts/s"] = benchmark::Counter(static_cast<double>(k.pts.size()) * static_cast<double>(s.iterations()) / 1e6,
                                            benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK_CAPTURE(BM_Ssrf_Encode, Packed, fr::Coding::kPacked)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Ssrf_Encode, Varint, fr::Coding::kVarint)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Ssrf_Decode, Packed, fr::Coding::kPacked)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Ssrf_Decode, Varint, fr::Coding::kVarint)->Unit(benchmark::kMillisecond);

// CRC-32C over a 1,280-point profile's bytes (15,372: header, points, CRC), the check every received
// datagram and every emulated one pays: the tables against the CPU's path (SSE4.2's CRC32 on x86-64).
template <bool kTables>
static void BM_Crc32c_Profile(benchmark::State& st) {
  std::vector<unsigned char> b(15372);
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<unsigned char>(i * 31 + 7);
  for (auto _ : st) {
    const std::uint32_t c = kTables ? seamstream::crc32c_tables(b.data(), b.size()) : seamstream::crc32c(b.data(), b.size());
    benchmark::DoNotOptimize(c);
  }
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations()) * static_cast<std::int64_t>(b.size()));
}
BENCHMARK_TEMPLATE(BM_Crc32c_Profile, true)->Name("BM_Crc32c_Profile/tables");
BENCHMARK_TEMPLATE(BM_Crc32c_Profile, false)->Name("BM_Crc32c_Profile/cpu");
