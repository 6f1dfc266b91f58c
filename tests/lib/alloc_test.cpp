// Zero heap allocations after init: global operator new (plain and aligned) and malloc, calloc,
// realloc, aligned_alloc, posix_memalign and memalign are replaced by counting versions
// (tests/alloc_counter.hpp), and
// streaming through the stage, the C ABIs (core, seam, stream filters, robot side) and laser-line
// extraction must not call them.
// Built without sanitizers (they interpose malloc themselves).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <new>
#include <thread>
#include <vector>

#include "seamstream/host/sim.hpp"
#include "seamstream/optics/laser_line.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/proto/in/ingest.hpp"
#include "seamstream/proto/out/isotp.hpp"
#include "seamstream/proto/in/profile.hpp"
#include "seamstream/proto/in/reassembler.hpp"
#include "seamstream/simplifier.hpp"
#include "seamstream/split_simplifier.hpp"
#include "../alloc_counter.hpp"

namespace ss = seamstream;

namespace {
void sink(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(ctx) += n; }
}  // namespace

TEST(ZeroAllocation, CountersWork) {
  g_allocs = 0;
  g_armed = true;
  void* p = std::malloc(16);
  auto* q = new int(3);
  struct alignas(64) Wide {
    float v[16];
  };
  auto* w = new Wide();  // operator new(size_t, align_val_t)
  void* a = std::aligned_alloc(64, 128);
  void* m = nullptr;
  const int pm = posix_memalign(&m, 64, 128);
  g_armed = false;
  std::free(p);
  delete q;
  delete w;
  std::free(a);
  std::free(m);
  EXPECT_EQ(pm, 0);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(w) % 64, 0u);
  EXPECT_EQ(g_allocs.load(), 5) << "the counting replacements are not all in effect";
}

namespace {
// Streams a scan through a stage of `cfg` with the counters armed around create, push and flush.
void stream_armed(const ss::Config& cfg, float length_mm, const char* what) {
  ss::SimConfig sc;
  sc.length_mm = length_mm;
  ss::ProfileSim sim(sc);
  ss::Budget bud;
  std::vector<unsigned char> raw(ss::Simplifier::required_bytes(cfg, bud) + 16);
  std::vector<ss::Point> buf(sim.max_points());
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 15) / 16 * 16);
  std::uint64_t kept = 0;
  ss::Status st;
  g_allocs = 0;
  g_armed = true;
  ss::Simplifier* s = ss::Simplifier::create(cfg, bud, arena, raw.size() - 16, sink, &kept, &st);
  ss::Scanline l;
  std::uint64_t in = 0;
  while (s && sim.next(buf.data(), &l)) {
    (void)s->push(l);
    in += l.count;
  }
  if (s) (void)s->flush();
  g_armed = false;
  ASSERT_NE(s, nullptr) << what;
  EXPECT_EQ(g_allocs.load(), 0) << what << ": the stage allocated";
  EXPECT_GT(kept, 0u) << what;
  EXPECT_TRUE(s->stats().balanced()) << what;
  EXPECT_GE(in, length_mm >= 160.0f ? 1000000u : 1u) << what;
}
}  // namespace

TEST(ZeroAllocation, StreamingAMillionPointsAllocatesNothing) {
  for (ss::Mode mode : {ss::Mode::kOctreeCurvature, ss::Mode::kBoundingBox, ss::Mode::kRandom, ss::Mode::kGravity,
                        ss::Mode::kCurvatureSampling, ss::Mode::kFeature}) {
    ss::Config cfg;
    cfg.mode = mode;
    cfg.target_keep = 0.15f;
    stream_armed(cfg, 160.0f, ss::mode_name(mode));  // 2 sensors x 800 points x 641 profiles = 1.03 M points
  }
  ss::Config cfg;  // cells predicted flat sampled on the fly (Config::flat_stream): the hints' table too
  cfg.target_keep = 0.15f;
  cfg.flat_stream = true;
  stream_armed(cfg, 160.0f, "octree --flat-stream");
}

namespace {
// A split simplifier's set-up for the two-thread tests: 160 mm of the default scan at 15%, input
// channels of 16 lines that fill (the full and empty paths run too), the arena 16-byte aligned.
struct SplitRig {
  explicit SplitRig(std::uint32_t out_cells) : sim(scan()) {
    cfg.target_keep = 0.15f;
    sb.in_lines = 16;
    sb.out_cells = out_cells;
    raw.resize(ss::SplitSimplifier::required_bytes(cfg, bud, sb) + 16);
    buf.resize(sim.max_points());
    arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 15) / 16 * 16);
  }
  static ss::SimConfig scan() {
    ss::SimConfig sc;
    sc.length_mm = 160.0f;
    return sc;
  }
  // Every point of the scan went in and the counters add up.
  void expect_whole_scan(const ss::SplitSimplifier& s, std::uint64_t kept, std::uint64_t in) const {
    EXPECT_GT(kept, 0u);
    EXPECT_GE(in, 1000000u);
    EXPECT_TRUE(s.total_stats().balanced());
    EXPECT_EQ(s.total_stats().points_in, in);
  }
  ss::ProfileSim sim;
  ss::Config cfg;
  ss::Budget bud;
  ss::SplitBudget sb;
  std::vector<unsigned char> raw;
  std::vector<ss::Point> buf;
  void* arena = nullptr;
};
}  // namespace

// The split simplifier (issue #38, section 2) with its lanes on two threads started before the
// counters are armed: create, push, step, poll and finish allocate nothing, the hand-over included.
TEST(ZeroAllocation, TheSplitSimplifierOnTwoThreadsAllocatesNothing) {
  SplitRig r(256);
  std::atomic<ss::SplitSimplifier*> split{nullptr};
  std::atomic<bool> stop{false};
  std::vector<std::thread> lanes;
  for (std::uint32_t i = 0; i < 2; ++i)
    lanes.emplace_back([&, i] {
      while (!stop.load()) {
        ss::SplitSimplifier* s = split.load();
        if (s == nullptr || s->step(i) == ss::Status::kEmpty) std::this_thread::yield();
      }
    });
  std::uint64_t kept = 0, in = 0;
  ss::Status st;
  g_allocs = 0;
  g_armed = true;
  ss::SplitSimplifier* s = ss::SplitSimplifier::create(r.cfg, r.bud, r.sb, r.arena, r.raw.size() - 16, sink, &kept,
                                                       ss::SplitHooks{}, &st);
  split = s;
  ss::Scanline l;
  while (s && r.sim.next(r.buf.data(), &l)) {
    while (s->push(l) == ss::Status::kOutputFull)
      if (s->poll() == ss::Status::kEmpty) std::this_thread::yield();
    in += l.count;
  }
  if (s) {
    while (s->finish() == ss::Status::kOutputFull) (void)s->poll();
    while (!s->done())
      if (s->poll() == ss::Status::kEmpty) std::this_thread::yield();
  }
  g_armed = false;
  stop = true;
  for (auto& t : lanes) t.join();
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(g_allocs.load(), 0) << "the split simplifier allocated";
  r.expect_whole_scan(*s, kept, in);
}

// The balanced drive (step_any): this thread pushes, merges and steps any free lane as the merger
// when a push is full; a second thread started before the counters are armed steps any free lane.
// The claims, both kinds of step_any and the merger's merge-while-full allocate nothing.
TEST(ZeroAllocation, TheSplitSimplifiersBalancedDriveAllocatesNothing) {
  SplitRig r(64);
  std::atomic<ss::SplitSimplifier*> split{nullptr};
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> other_steps{0};
  std::uint64_t own_steps = 0;
  std::thread other([&] {
    while (!stop.load()) {
      ss::SplitSimplifier* s = split.load();
      if (s != nullptr && s->step_any() == ss::Status::kOk) other_steps.fetch_add(1, std::memory_order_relaxed);
      else std::this_thread::yield();
    }
  });
  std::uint64_t kept = 0, in = 0;
  ss::Status st;
  g_allocs = 0;
  g_armed = true;
  ss::SplitSimplifier* s = ss::SplitSimplifier::create(r.cfg, r.bud, r.sb, r.arena, r.raw.size() - 16, sink, &kept,
                                                       ss::SplitHooks{}, &st);
  split = s;
  const auto help = [&] {
    if (s->step_any(ss::StepAs::kMerger) == ss::Status::kOk) ++own_steps;
    else if (s->poll() == ss::Status::kEmpty) std::this_thread::yield();
  };
  ss::Scanline l;
  while (s && r.sim.next(r.buf.data(), &l)) {
    while (s->push(l) == ss::Status::kOutputFull) help();
    (void)s->poll();
    in += l.count;
  }
  if (s) {
    while (s->finish() == ss::Status::kOutputFull) help();
    while (!s->done()) help();
  }
  g_armed = false;
  stop = true;
  other.join();
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(g_allocs.load(), 0) << "the balanced drive allocated";
  r.expect_whole_scan(*s, kept, in);
  EXPECT_GT(own_steps, 0u) << "the merger never stepped: step_any(kMerger) not covered";
  EXPECT_GT(other_steps.load(), 0u) << "the second thread never stepped: step_any(kLane) not covered";
}

// Every other road through the stage: no target, the other dilations, the paper's mean threshold,
// no floor, given cell and sub-cube sides, a latency bound, the sparse (neighbourhood) fits.
TEST(ZeroAllocation, EveryOptionOfTheStageAllocatesNothing) {
  ss::Config c;
  stream_armed(c, 40.0f, "defaults, no target");
  c.dilate = ss::Dilate::kFull;
  stream_armed(c, 40.0f, "dilate full");
  c.dilate = ss::Dilate::kNone;
  c.threshold_mode = ss::ThresholdMode::kMean;
  c.cell_floor = false;
  stream_armed(c, 40.0f, "dilate none, mean threshold, no floor");
  ss::Config p;
  p.cell_mm = 4.0f;
  p.sub_mm = 3.0f;
  p.max_cell_age_points = 20000;
  p.target_keep = 0.147f;
  stream_armed(p, 40.0f, "paper constants, latency bound");
  ss::Config f;
  f.mode = ss::Mode::kFeature;
  stream_armed(f, 40.0f, "feature mode, no target");
  f.feature_grid = true;
  f.target_keep = 0.15f;
  stream_armed(f, 40.0f, "feature mode on a grid, target");
}

extern "C" {
#include "seamstream/seamstream.h"
#include "seamstream/seamstream_filter.h"
#include "seamstream/seamstream_rx.h"
#include "seamstream/seamstream_seam.h"
}

namespace {
void* align16(std::vector<unsigned char>& raw) {
  return reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 15) / 16 * 16);
}
// The simulator's scan as the C ABI's scanlines, made before the counters are armed.
struct CScan {
  std::vector<ss_scanline_header> headers;
  std::vector<std::vector<ss_point>> lines;
  explicit CScan(float length_mm, float outlier = 0.0f) {
    ss::SimConfig sc;
    sc.length_mm = length_mm;
    sc.outlier = outlier;
    ss::ProfileSim sim(sc);
    std::vector<ss::Point> buf(sim.max_points());
    ss::Scanline l;
    while (sim.next(buf.data(), &l)) {
      std::vector<ss_point> line(l.count);
      for (std::size_t i = 0; i < l.count; ++i)
        line[i] = ss_point{buf[i].x_mm, buf[i].y_mm, buf[i].z_mm, buf[i].intensity, buf[i].tag};
      headers.push_back(ss_scanline_header{l.header.sensor_id, l.header.sequence, l.header.timestamp_ns,
                                           l.header.travel_mm, 0});
      lines.push_back(std::move(line));
    }
  }
};
}  // namespace

// The seam stage's C ABI (create, push_line, poll, finish) and its vertices onto the robot link
// (ss_send_seam, polled frames decoded by the robot side): nothing allocates from ss_seam_create on.
TEST(ZeroAllocation, TheSeamCApiAllocatesNothing) {
  const CScan scan(60.0f);
  ss_seam_config sc;
  ss_seam_default_config(&sc);
  std::vector<unsigned char> seam_raw(ss_seam_required_bytes(&sc) + 16);
  ss_config cfg;
  ss_budget bud;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.frames = 1;
  std::vector<unsigned char> raw(ss_required_bytes(&cfg, &bud) + 16);
  static unsigned char rx_mem[SS_RX_MEMORY_BYTES] __attribute__((aligned(16)));
  std::vector<ss_seam_vertex> v(64);
  std::vector<std::uint8_t> frame(65536);
  std::uint64_t vertices = 0, rx_vertices = 0;
  ss_seam* sm = nullptr;
  ss_instance* s = nullptr;
  ss_rx* rx = nullptr;
  g_allocs = 0;
  g_armed = true;
  ASSERT_EQ(ss_seam_create(align16(seam_raw), seam_raw.size() - 16, &sc, &sm), SS_OK);
  ASSERT_EQ(ss_init(align16(raw), raw.size() - 16, &cfg, &bud, &s), SS_OK);
  ASSERT_EQ(ss_rx_create(rx_mem, sizeof rx_mem, nullptr, [](void*, const ss_rx_point*, size_t, uint32_t) {}, nullptr, &rx),
            SS_OK);
  ss_rx_set_seam_callback(rx, [](void* c, const ss_seam_vertex*, uint32_t) { ++*static_cast<std::uint64_t*>(c); },
                          &rx_vertices);
  auto send = [&] {
    std::size_t n, len;
    while ((n = ss_seam_poll(sm, v.data(), v.size())) != 0)
      for (std::size_t i = 0; i < n; ++i) {
        ++vertices;
        ASSERT_EQ(ss_send_seam(s, &v[i]), SS_OK);
        while (ss_poll_frame(s, frame.data(), frame.size(), &len) == SS_OK) (void)ss_rx_frame(rx, frame.data(), len);
      }
  };
  for (std::size_t k = 0; k < scan.lines.size(); ++k) {
    ASSERT_EQ(ss_seam_push_line(sm, &scan.headers[k], scan.lines[k].data(), scan.lines[k].size()), SS_OK);
    send();
  }
  ASSERT_EQ(ss_seam_finish(sm), SS_OK);
  send();
  ss_status fl;
  while ((fl = ss_flush(s)) == SS_ERR_OUTPUT_FULL) {
    std::size_t len;
    while (ss_poll_frame(s, frame.data(), frame.size(), &len) == SS_OK) (void)ss_rx_frame(rx, frame.data(), len);
  }
  ASSERT_EQ(fl, SS_OK);
  std::size_t len;
  while (ss_poll_frame(s, frame.data(), frame.size(), &len) == SS_OK) (void)ss_rx_frame(rx, frame.data(), len);
  g_armed = false;
  EXPECT_EQ(g_allocs.load(), 0) << "the seam C ABI allocated";
  EXPECT_GT(vertices, 50u);  // a vertex every mm a side over most of 60 mm
  EXPECT_EQ(rx_vertices, vertices);
}

// Paper 003's stream filters through their C ABI: pass-through limits and the outlier test on the
// scan grid, on a scan with 1% spurious returns.
TEST(ZeroAllocation, TheFilterCApiAllocatesNothing) {
  const CScan scan(40.0f, 0.01f);
  ss_filter_config fc;
  ss_filter_default_config(&fc);
  fc.limits[0] = ss_limit{2, -5.0f, 100.0f};
  fc.n_limits = 1;
  fc.sor_k = 10;
  fc.sor_mult = 1.0f;
  std::size_t longest = 0;
  for (const auto& l : scan.lines) longest = std::max(longest, l.size());
  fc.max_scanline = static_cast<std::uint32_t>(longest);
  std::vector<unsigned char> raw(ss_filter_required_bytes(&fc) + 16);
  ASSERT_GT(raw.size(), 16u);
  std::uint64_t passed = 0;
  ss_filter* f = nullptr;
  g_allocs = 0;
  g_armed = true;
  ASSERT_EQ(ss_filter_init(align16(raw), raw.size() - 16, &fc, [](void* c, const ss_scanline_header*, const ss_point*,
                                                                  size_t n) { *static_cast<std::uint64_t*>(c) += n; },
                           &passed, &f), SS_OK);
  for (std::size_t k = 0; k < scan.lines.size(); ++k)
    ASSERT_EQ(ss_filter_push(f, &scan.headers[k], scan.lines[k].data(), scan.lines[k].size()), SS_OK);
  ASSERT_EQ(ss_filter_flush(f), SS_OK);
  g_armed = false;
  EXPECT_EQ(g_allocs.load(), 0) << "the filter C ABI allocated";
  ss_filter_stats st;
  ss_filter_get_stats(f, &st);
  EXPECT_GT(st.outliers, 0u);
  EXPECT_EQ(st.in, st.out + st.outside + st.outliers);
  EXPECT_EQ(passed, st.out);
}

// Laser-line extraction, every method on both kernels, 8- and 16-bit frames with a clipped stripe.
TEST(ZeroAllocation, LaserLineExtractionAllocatesNothing) {
  namespace op = ss::optics;
  constexpr std::uint32_t kW = 640, kH = 128;
  std::vector<std::uint8_t> f8(kW * kH);
  std::vector<std::uint16_t> f16(kW * kH);
  for (std::uint32_t c = 0; c < kW; ++c)
    for (std::uint32_t r = 0; r < kH; ++r) {
      const double centre = 40.0 + 0.05 * c, d = (r - centre) / 2.0;
      const double v = 300.0 * std::exp(-0.5 * d * d);
      f8[r * kW + c] = static_cast<std::uint8_t>(std::min(255.0, v));
      f16[r * kW + c] = static_cast<std::uint16_t>(std::min(4095.0, 14.0 * v));
    }
  std::vector<unsigned char> raw(op::LineExtractor::required_bytes(kW) + 64);
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 63) / 64 * 64);
  std::vector<op::LinePoint> out(kW);
  std::uint64_t valid = 0;
  g_allocs = 0;
  g_armed = true;
  op::LineExtractor* x = op::LineExtractor::create(kW, arena, raw.size() - 64);
  ASSERT_NE(x, nullptr);
  for (const op::LineMethod m : {op::LineMethod::kCentreOfGravity, op::LineMethod::kBlaisRioux4, op::LineMethod::kGauss3})
    for (const op::LineKernel k : {op::LineKernel::kScalar, op::LineKernel::kVector, op::LineKernel::kAuto})
      for (int bits : {8, 12}) {
        op::LineConfig lc = op::line_config_for(bits == 8 ? 255u : 4095u);
        lc.method = m;
        lc.kernel = k;
        const op::Image img = bits == 8 ? op::Image{f8.data(), kW, kH, kW, 1, 1}
                                        : op::Image{reinterpret_cast<const std::uint8_t*>(f16.data()), kW, kH, kW * 2, 2, 1};
        ASSERT_TRUE(x->extract(img, lc, out.data()));
        for (const auto& p : out) valid += p.valid;
      }
  g_armed = false;
  EXPECT_EQ(g_allocs.load(), 0) << "laser-line extraction allocated";
  EXPECT_GT(valid, 9u * 2u * kW / 2u);  // most columns of every run found the stripe
}

// The C ABI, scanner side with frames on and the robot side decoding them: from ss_init and
// ss_rx_create on, nothing allocates.
TEST(ZeroAllocation, TheCApiBothSidesAllocateNothing) {
  ss_config cfg;
  ss_budget bud;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.frames = 1;
  cfg.target_keep = 0.15f;
  std::vector<unsigned char> raw(ss_required_bytes(&cfg, &bud) + 16);
  void* mem = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 15) / 16 * 16);
  static unsigned char rx_mem[SS_RX_MEMORY_BYTES] __attribute__((aligned(16)));
  ss::SimConfig sc;
  sc.length_mm = 30.0f;
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<ss_point> line(sim.max_points());
  std::vector<ss_out_point> out(256);
  std::vector<std::uint8_t> frame(65536);
  std::uint64_t polled = 0, frames = 0, rx_points = 0;
  ss_instance* s = nullptr;
  ss_rx* rx = nullptr;
  g_allocs = 0;
  g_armed = true;
  ASSERT_EQ(ss_init(mem, raw.size() - 16, &cfg, &bud, &s), SS_OK);
  ASSERT_EQ(ss_rx_create(rx_mem, sizeof rx_mem, nullptr, [](void* c, const ss_rx_point*, size_t n, uint32_t) {
              *static_cast<std::uint64_t*>(c) += n;
            }, &rx_points, &rx), SS_OK);
  ss::Scanline l;
  ss_scanline_header h{0, 0, 0, 0.0, 0};
  auto drain = [&] {
    size_t n, len;
    while ((n = ss_poll_points(s, out.data(), out.size())) != 0) polled += n;
    while (ss_poll_frame(s, frame.data(), frame.size(), &len) == SS_OK) {
      ++frames;
      (void)ss_rx_frame(rx, frame.data(), len);
    }
  };
  while (sim.next(buf.data(), &l)) {
    for (std::size_t i = 0; i < l.count; ++i)
      line[i] = ss_point{buf[i].x_mm, buf[i].y_mm, buf[i].z_mm, buf[i].intensity, buf[i].tag};
    h.sequence = l.header.sequence;
    ss_status ps;
    while ((ps = ss_push(s, &h, line.data(), l.count)) == SS_ERR_OUTPUT_FULL) drain();
    ASSERT_EQ(ps, SS_OK);
    drain();
  }
  ss_status fl;
  while ((fl = ss_flush(s)) == SS_ERR_OUTPUT_FULL) drain();
  ASSERT_EQ(fl, SS_OK);
  drain();
  g_armed = false;
  EXPECT_EQ(g_allocs.load(), 0) << "the C ABI allocated";
  EXPECT_GT(frames, 0u);
  EXPECT_EQ(rx_points, polled);  // every kept point came back through the robot side
}

namespace {
void stand_in_mac(void*, const std::uint8_t* d, std::size_t n, std::uint64_t fv, std::uint8_t out[8]) {
  std::uint64_t h = fv ^ 0x9E3779B97F4A7C15ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ d[i]) * 0x100000001B3ull;
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(h >> (8 * i));
}
}  // namespace

// The protocols: SSPF packets through ingest and reassembly, the robot-link encoder with a MAC,
// every frame over ISO-TP (sender and receiver, flow control in blocks) into an authenticating
// receiver. Packets are encoded before the counters are armed; everything after allocates nothing.
TEST(ZeroAllocation, IngestFramesAndIsoTpAllocateNothing) {
  namespace pr = ss::proto;
  namespace fr = ss::proto::frame;
  namespace it = ss::proto::isotp;
  ss::SimConfig sc;
  sc.length_mm = 20.0f;
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<std::vector<std::uint8_t>> packets;
  ss::Scanline l;
  std::uint32_t seq[2] = {0, 0};
  while (sim.next(buf.data(), &l)) {
    pr::ProfileHeader h;
    h.encoding = pr::Encoding::kXyzMicrometre;
    h.sensor_id = static_cast<std::uint16_t>(l.header.sensor_id);
    h.sequence = seq[l.header.sensor_id & 1]++;
    h.travel_um = static_cast<std::int64_t>(l.header.travel_mm * 1000.0);
    h.point_count = static_cast<std::uint32_t>(l.count);
    const std::size_t per = pr::points_per_datagram(h.encoding, h.flags);
    h.frag_count = static_cast<std::uint16_t>((l.count + per - 1) / per);
    for (std::uint16_t f = 0; f < h.frag_count; ++f) {
      h.frag_index = f;
      h.first_point = static_cast<std::uint32_t>(f * per);
      h.frag_points = static_cast<std::uint16_t>(std::min(per, l.count - f * per));
      std::vector<std::uint8_t> d(pr::kMaxDatagram);
      d.resize(pr::encode_packet(h, l.points + h.first_point, d.data(), d.size()));
      packets.push_back(std::move(d));
    }
  }
  struct World {
    ss::Simplifier* stage = nullptr;
    fr::Encoder enc;
    it::Sender tx;
    it::Receiver rx;
    fr::Receiver robot;
    std::vector<it::CanFrame> to_robot, to_scanner;  // reserved up front
    std::uint64_t frames = 0, lost = 0, robot_points = 0, now = 0;
    std::vector<std::uint8_t> pending;  // the frame on its way (the sender reads it until done)
    std::vector<std::vector<std::uint8_t>> queue;
    std::size_t qhead = 0, qcount = 0;
  } w;
  fr::Mac mac;
  mac.compute = &stand_in_mac;
  mac.key_check = 0x4242;
  fr::EncoderConfig ec;
  ec.mac = &mac;
  ec.scan_id = 3;
  ec.max_frame_bytes = 1024;
  it::Config ic = it::link_config(false);
  ic.block_size = 8;
  it::Config rc = ic;
  std::swap(rc.tx_id, rc.rx_id);
  std::vector<std::uint8_t> rx_buf(4096);
  w.to_robot.reserve(4096);
  w.to_scanner.reserve(4096);
  w.queue.assign(4096, std::vector<std::uint8_t>(1100));
  std::vector<std::size_t> qlen(4096);
  ss::Config cfg;
  cfg.target_keep = 0.2f;
  ss::Budget bud;
  std::vector<unsigned char> raw(ss::Simplifier::required_bytes(cfg, bud) + 16);
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 15) / 16 * 16);
  pr::ReassemblyConfig rcfg;
  std::vector<unsigned char> rmem(pr::Reassembler::required_bytes(rcfg) + 16);
  void* rarena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(rmem.data()) + 15) / 16 * 16);
  struct Q {
    World* w;
    std::vector<std::size_t>* len;
  } q{&w, &qlen};
  g_allocs = 0;
  g_armed = true;
  ASSERT_TRUE(w.enc.init(ec, [](void* c, const std::uint8_t* f, std::size_t n) {
    auto* x = static_cast<Q*>(c);
    const std::size_t i = (x->w->qhead + x->w->qcount) % x->w->queue.size();
    std::copy(f, f + n, x->w->queue[i].begin());
    (*x->len)[i] = n;
    ++x->w->qcount;
    ++x->w->frames;
  }, &q));
  w.robot.init(&mac, [](void* c, const fr::FrameHeader&, const ss::Point*, std::size_t n, ss::PointClass) {
    static_cast<World*>(c)->robot_points += n;
  }, &w);
  w.tx.init(ic, [](void* c, const it::CanFrame& f) {
    static_cast<World*>(c)->to_robot.push_back(f);
    return true;
  }, &w);
  w.rx.init(rc, rx_buf.data(), rx_buf.size(), [](void* c, const it::CanFrame& f) {
    static_cast<World*>(c)->to_scanner.push_back(f);
    return true;
  }, &w, [](void* c, const std::uint8_t* m, std::size_t n) { (void)static_cast<World*>(c)->robot.receive(m, n); }, &w);
  std::uint64_t kept = 0;
  struct Emit {
    World* w;
    std::uint64_t* kept;
  } em{&w, &kept};
  ss::Status st;
  w.stage = ss::Simplifier::create(cfg, bud, arena, raw.size() - 16, [](void* c, const ss::Point* p, std::size_t n,
                                                                         const ss::CellInfo& cell) {
    auto* e = static_cast<Emit*>(c);
    *e->kept += n;
    e->w->enc.add_cell(p, n, cell.cls, 0, 0);
  }, &em, &st);
  ASSERT_NE(w.stage, nullptr);
  pr::Reassembler* re = pr::Reassembler::create(rcfg, rarena, rmem.size() - 16, [](void* c, const ss::Scanline& sl) {
    (void)static_cast<World*>(c)->stage->push(sl);
  }, &w);
  ASSERT_NE(re, nullptr);
  pr::Ingest ingest(re, pr::Endpoint{});
  // The link: one frame at a time over ISO-TP, frames moved both ways until the message is through.
  auto pump = [&] {
    while (w.qcount != 0) {
      const std::size_t i = w.qhead;
      if (!w.tx.send(w.queue[i].data(), qlen[i], w.now)) break;
      for (int round = 0; round < 100000 && (w.tx.busy() || !w.to_robot.empty()); ++round) {
        w.tx.poll(w.now);
        for (const auto& f : w.to_robot) w.rx.on_frame(f, w.now);
        w.to_robot.clear();
        for (const auto& f : w.to_scanner) w.tx.on_frame(f, w.now);
        w.to_scanner.clear();
        w.now += 100;
      }
      w.qhead = (w.qhead + 1) % w.queue.size();
      --w.qcount;
    }
  };
  std::uint64_t t = 0;
  for (const auto& d : packets) {
    ingest.datagram(0x7F000001, 5000, d.data(), d.size(), t += 100000);
    pump();
  }
  ingest.flush();
  (void)w.stage->flush();
  w.enc.flush();
  pump();
  g_armed = false;
  EXPECT_EQ(g_allocs.load(), 0) << "a protocol path allocated";
  EXPECT_GT(w.frames, 5u);
  EXPECT_EQ(w.robot.stats().accepted, w.frames);
  EXPECT_EQ(w.robot_points, kept);
  EXPECT_TRUE(w.stage->stats().balanced());
}

// The C ABI with flat_stream on (0.8): its hint table is in the arena, so ss_init, ss_push, ss_poll_points
// and ss_flush allocate nothing either.
TEST(ZeroAllocation, TheCApiWithFlatStreamAllocatesNothing) {
  if (!ss_flat_stream_built()) GTEST_SKIP() << "built without flat_stream";
  ss_config cfg;
  ss_budget bud;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.target_keep = 0.15f;
  cfg.flat_stream = 1;
  std::vector<unsigned char> raw(ss_required_bytes(&cfg, &bud) + 16);
  const CScan scan(60.0f);
  std::vector<ss_out_point> out(256);
  std::uint64_t polled = 0;
  ss_instance* s = nullptr;
  auto drain = [&] {
    size_t n;
    while ((n = ss_poll_points(s, out.data(), out.size())) != 0) polled += n;
  };
  g_allocs = 0;
  g_armed = true;
  const ss_status init = ss_init(align16(raw), raw.size() - 16, &cfg, &bud, &s);
  for (std::size_t k = 0; init == SS_OK && k < scan.lines.size(); ++k) {
    while (ss_push(s, &scan.headers[k], scan.lines[k].data(), scan.lines[k].size()) == SS_ERR_OUTPUT_FULL) drain();
    drain();
  }
  if (init == SS_OK) {
    while (ss_flush(s) == SS_ERR_OUTPUT_FULL) drain();
    drain();
  }
  g_armed = false;
  ASSERT_EQ(init, SS_OK);
  EXPECT_EQ(g_allocs.load(), 0) << "the C ABI with flat_stream allocated";
  ss_stats st;
  ss_get_stats(s, &st);
  EXPECT_GT(st.cells_thinned, 0u);  // the thinning ran
  EXPECT_EQ(polled, st.kept_flat + st.kept_steep);
}
