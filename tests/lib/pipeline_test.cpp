// The scanner-side pipeline (pipeline/pipeline.hpp) against the old path: the same stages wired
// by hand as examples/cli, firmware_iface and host/seam_eval wired them before the pipeline
// existed (a Simplifier whose emit callback hands each cell to the encoder with the line's
// timestamp; a JointExtractor and a SeamTracker laid out and configured by hand, their vertices to
// the encoder's seam frames, flush_seam after every push; the StreamFilter in front). Frames,
// kept points and vertices must be equal byte for byte, on the default simulated scan and on the
// shared captures (tests/data/*.pcap through the ingest). Then the queues: kOutputFull, drop-oldest
// frames, a short buffer, the create() refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/seam_eval.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/pipeline/pipeline.hpp"
#include "seamstream/proto/in/ingest.hpp"
#include "seamstream/proto/in/vlp16.hpp"

namespace ss = seamstream;
namespace pl = seamstream::pipeline;
namespace fr = seamstream::proto::frame;

namespace {

// A whole scan's scanlines, owned.
struct Scan {
  std::vector<ss::ScanlineHeader> headers;
  std::vector<std::vector<ss::Point>> points;
  void add(const ss::Scanline& l) {
    headers.push_back(l.header);
    points.emplace_back(l.points, l.points + l.count);
  }
  ss::Scanline line(std::size_t i) const {
    ss::Scanline l;
    l.header = headers[i];
    l.points = points[i].data();
    l.count = points[i].size();
    return l;
  }
  std::size_t size() const { return headers.size(); }
  std::size_t longest() const {
    std::size_t m = 1;
    for (const auto& p : points) m = std::max(m, p.size());
    return m;
  }
};

Scan sim_scan(const ss::SimConfig& sc) {
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  ss::Scanline l;
  Scan s;
  while (sim.next(buf.data(), &l)) s.add(l);
  return s;
}

// A capture as `seamstream run --source pcap:` reads it: SSPF through the ingest, VLP-16 decoded.
Scan pcap_scan(const std::string& path) {
  std::string err;
  auto rd = ss::drivers::PcapReader::open(path, &err);
  EXPECT_TRUE(rd) << err;
  Scan s;
  if (!rd) return s;
  ss::proto::ReassemblyConfig rc;
  std::vector<unsigned char> mem(ss::proto::Reassembler::required_bytes(rc) + 16);
  auto* re = ss::proto::Reassembler::create(rc, ss::align_up(mem.data(), 16), mem.size() - 16,
                                            [](void* c, const ss::Scanline& l) { static_cast<Scan*>(c)->add(l); }, &s);
  ss::proto::Ingest ingest(re, {});
  ss::drivers::Datagram dg;
  std::uint32_t vlp_seq = 0;
  while (rd->next(&dg, &err)) {
    if (dg.dst_port == ss::proto::vlp16::kDataPort && dg.len == ss::proto::vlp16::kPacketBytes) {
      ss::proto::vlp16::PacketInfo info;
      (void)ss::proto::vlp16::decode(dg.data, dg.len, &vlp_seq, &info,
                                     [](void* c, const ss::Scanline& l) { static_cast<Scan*>(c)->add(l); }, &s);
      continue;
    }
    ingest.datagram(dg.src_ip, dg.src_port, dg.data, dg.len, dg.ts_ns);
    ingest.tick(dg.ts_ns);
  }
  ingest.flush();
  return s;
}

struct Options {
  ss::Config core;
  ss::Budget bud;
  bool seam = false, filter = false, transform = false;
  ss::filter::StreamFilterConfig filter_cfg;
  fr::EncoderConfig enc;
};

// What left: every frame's bytes in order, every kept point, every vertex.
struct Output {
  std::vector<std::uint8_t> frames;
  std::size_t frame_count = 0;
  std::vector<ss::Point> points;
  std::vector<std::uint8_t> cls;
  std::vector<ss::seam::SeamVertex> vertices;
  void frame(const std::uint8_t* f, std::size_t n) {
    frames.insert(frames.end(), f, f + n);
    ++frame_count;
  }
  void cell(const ss::Point* p, std::size_t n, const ss::CellInfo& c) {
    points.insert(points.end(), p, p + n);
    cls.insert(cls.end(), n, static_cast<std::uint8_t>(c.cls));
  }
};

const float kXf[16] = {0.0f, -1.0f, 0.0f, 10.0f, 1.0f, 0.0f, 0.0f, -5.0f, 0.0f, 0.0f, 1.0f, 2.5f, 0, 0, 0, 1};

ss::seam::JointConfig joint_cfg(const Options& o) {
  ss::seam::JointConfig jc;
  jc.travel_axis = o.core.travel_axis;
  return jc;
}
ss::seam::TrackerConfig tracker_cfg(const Options& o) {
  ss::seam::TrackerConfig tc;
  tc.travel_axis = o.core.travel_axis;
  return tc;
}

// The old path: the stages wired by hand, as before lib/pipeline.
struct OldPath {
  Output out;
  const Options& o;
  fr::Encoder enc;
  std::unique_ptr<ss::Harness> core;
  std::vector<unsigned char> seam_mem, filter_mem;
  ss::seam::JointExtractor ex;
  ss::seam::SeamTracker tr;
  ss::filter::StreamFilter filt;
  std::uint64_t line_ts = 0;

  OldPath(const Options& opt, std::uint32_t max_points) : o(opt) {
    std::string err;
    core = ss::Harness::make(o.core, o.bud, &err, &OldPath::on_emit, this);
    EXPECT_TRUE(core) << err;
    EXPECT_TRUE(enc.init(o.enc, [](void* c, const std::uint8_t* f, std::size_t n) { static_cast<OldPath*>(c)->out.frame(f, n); },
                         this));
    if (o.seam) {
      ss::ArenaLayout count;
      ex.layout(count, max_points);
      tr.layout(count, tracker_cfg(o).capacity);
      seam_mem.resize(count.bytes() + ss::kArenaAlignment);
      ss::ArenaLayout lay(ss::align_up(seam_mem.data(), ss::kArenaAlignment));
      ex.layout(lay, max_points);
      tr.layout(lay, tracker_cfg(o).capacity);
      EXPECT_EQ(ex.configure(joint_cfg(o)), ss::Status::kOk);
      EXPECT_EQ(tr.configure(tracker_cfg(o), &OldPath::on_vertex, this), ss::Status::kOk);
      if (o.transform) tr.set_transform(kXf);
    }
    if (o.filter) {
      filter_mem.resize(ss::filter::StreamFilter::required_bytes(o.filter_cfg) + 16);
      EXPECT_TRUE(filt.init(ss::align_up(filter_mem.data(), 16), filter_mem.size() - 16, o.filter_cfg,
                            [](void* c, const ss::Scanline& l) { (void)static_cast<OldPath*>(c)->core->stage().push(l); }, this));
    }
  }
  static void on_emit(void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
    auto* x = static_cast<OldPath*>(c);
    std::vector<ss::Point> moved(p, p + n);
    if (x->o.transform)
      for (ss::Point& q : moved) {
        const float a = q.x_mm, b = q.y_mm, d = q.z_mm;
        q.x_mm = kXf[0] * a + kXf[1] * b + kXf[2] * d + kXf[3];
        q.y_mm = kXf[4] * a + kXf[5] * b + kXf[6] * d + kXf[7];
        q.z_mm = kXf[8] * a + kXf[9] * b + kXf[10] * d + kXf[11];
      }
    x->out.cell(moved.data(), n, cell);
    x->enc.add_cell(moved.data(), n, cell.cls, x->line_ts, x->o.core.travel_axis);
  }
  static void on_vertex(void* c, const ss::seam::SeamVertex& v) {
    auto* x = static_cast<OldPath*>(c);
    x->enc.add_seam(v);
    x->out.vertices.push_back(v);
  }
  void push(const ss::Scanline& l) {
    line_ts = l.header.timestamp_ns;
    if (o.seam) {
      ss::seam::Joint j[ss::seam::JointExtractor::kMaxJoints];
      const int k = ex.extract(l.points, l.count, j);
      for (int i = 0; i < k; ++i) tr.add(j[i], l.header.timestamp_ns);
    }
    if (o.filter) filt.push(l);
    else (void)core->stage().push(l);
    if (o.seam) enc.flush_seam();
  }
  void flush() {
    if (o.filter) filt.flush();
    (void)core->stage().flush();
    if (o.seam) {
      tr.flush();
      enc.flush_seam();
    }
    enc.flush();
  }
};

Output old_path(const Options& o, const Scan& scan) {
  OldPath p(o, static_cast<std::uint32_t>(scan.longest()));
  for (std::size_t i = 0; i < scan.size(); ++i) p.push(scan.line(i));
  p.flush();
  return std::move(p.out);
}

pl::PipelineConfig pipeline_cfg(const Options& o, std::uint32_t max_points) {
  pl::PipelineConfig pc;
  pc.core = o.core;
  pc.frames = true;
  pc.encoder = o.enc;
  pc.seam = o.seam;
  pc.seam_cfg = {joint_cfg(o), tracker_cfg(o), max_points};
  pc.filter = o.filter;
  pc.filter_cfg = o.filter_cfg;
  pc.transform = o.transform ? kXf : nullptr;
  return pc;
}

Output new_path(const Options& o, const Scan& scan) {
  Output out;
  const pl::PipelineConfig pc = pipeline_cfg(o, static_cast<std::uint32_t>(scan.longest()));
  pl::PipelineBudget pb;
  pb.core = o.bud;
  const std::size_t need = pl::Pipeline::required_bytes(pc, pb);
  EXPECT_GT(need, 0u);
  std::vector<unsigned char> mem(need + ss::kArenaAlignment);
  pl::PipelineHooks hooks;
  hooks.ctx = &out;
  hooks.on_points = [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) { static_cast<Output*>(c)->cell(p, n, cell); };
  hooks.on_frame = [](void* c, const std::uint8_t* f, std::size_t n) { static_cast<Output*>(c)->frame(f, n); };
  hooks.on_vertex = [](void* c, const ss::seam::SeamVertex& v) { static_cast<Output*>(c)->vertices.push_back(v); };
  ss::Status st;
  pl::Pipeline* p = pl::Pipeline::create(pc, pb, ss::align_up(mem.data(), ss::kArenaAlignment), need, hooks, &st);
  EXPECT_NE(p, nullptr) << ss::status_name(st);
  if (p == nullptr) return out;
  for (std::size_t i = 0; i < scan.size(); ++i) EXPECT_EQ(p->push(scan.line(i)), ss::Status::kOk);
  EXPECT_EQ(p->flush(), ss::Status::kOk);
  EXPECT_TRUE(p->simplifier().stats().balanced());
  return out;
}

void expect_same(const Output& a, const Output& b, const std::string& what) {
  ASSERT_GT(a.frame_count, 0u) << what;
  EXPECT_EQ(a.frame_count, b.frame_count) << what;
  EXPECT_TRUE(a.frames == b.frames) << what << ": frame bytes differ (" << a.frames.size() << " vs " << b.frames.size() << ")";
  ASSERT_EQ(a.points.size(), b.points.size()) << what;
  EXPECT_EQ(0, std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(ss::Point))) << what;
  EXPECT_TRUE(a.cls == b.cls) << what;
  ASSERT_EQ(a.vertices.size(), b.vertices.size()) << what;
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    EXPECT_EQ(a.vertices[i].travel_mm, b.vertices[i].travel_mm) << what << " vertex " << i;
    EXPECT_EQ(0, std::memcmp(a.vertices[i].root, b.vertices[i].root, sizeof a.vertices[i].root)) << what << " vertex " << i;
  }
}

Options defaults() {
  Options o;
  o.bud = ss::budget_for_sim(ss::SimConfig{});
  o.enc.max_frame_bytes = 1400;
  return o;
}

}  // namespace

// The default scan; under the sanitizers its first 200 mm (the same paths: 8.5 of the stage's seconds
// for the whole 500 mm; the release build runs all of it).
namespace {
ss::SimConfig default_or_subset() {
  ss::SimConfig c;
#if defined(SEAMSTREAM_RANGE_SUBSET)
  c.length_mm = 200.0f;
#endif
  return c;
}
}  // namespace

TEST(Pipeline, DefaultScanEqualsTheOldWiring) {
  const Scan scan = sim_scan(default_or_subset());
  Options o = defaults();
  expect_same(old_path(o, scan), new_path(o, scan), "cloud only");
  o.seam = true;
  const Output old_seam = old_path(o, scan);
  EXPECT_GT(old_seam.vertices.size(), 10u);
  expect_same(old_seam, new_path(o, scan), "with the seam");
}

TEST(Pipeline, FilterTransformAndVarintEqualTheOldWiring) {
  const Scan scan = sim_scan(default_or_subset());
  Options o = defaults();
  o.seam = o.filter = o.transform = true;
  o.filter_cfg.limits[0] = {2, -100.0f, 100.0f};
  o.filter_cfg.n_limits = 1;
  o.filter_cfg.sor_k = 8;
  o.filter_cfg.sor_mult = 2.0f;
  o.filter_cfg.max_scanline = static_cast<std::uint32_t>(scan.longest());
  o.filter_cfg.max_sensors = 8;
  o.enc.coding = fr::Coding::kVarint;
  o.core.target_keep = 0.2f;
  expect_same(old_path(o, scan), new_path(o, scan), "filter + transform + varint + target");
}

TEST(Pipeline, SharedCapturesEqualTheOldWiring) {
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(SEAMSTREAM_TEST_DATA)) {
    if (e.path().extension() != ".pcap") continue;
    const Scan scan = pcap_scan(e.path().string());
    if (scan.size() == 0) continue;
    ++files;
    Options o = defaults();
    o.bud.max_scanline = static_cast<std::uint32_t>(std::max<std::size_t>(scan.longest(), 1024));
    o.seam = true;
    expect_same(old_path(o, scan), new_path(o, scan), e.path().filename().string());
  }
  EXPECT_GE(files, 10);
}

// The point queue: a push that could overflow it is refused (nothing done) until the caller polls;
// every kept point arrives once, with its class; nothing is dropped.
TEST(Pipeline, PointQueueRefusesInsteadOfDropping) {
  const Scan scan = sim_scan(ss::SimConfig{});
  Options o = defaults();
  pl::PipelineConfig pc = pipeline_cfg(o, 1024);
  pl::PipelineBudget pb;
  pb.core = o.bud;
  pb.output_points = o.bud.window_points + o.bud.max_scanline;
  pb.output_frames = 4;
  std::vector<unsigned char> mem(pl::Pipeline::required_bytes(pc, pb) + ss::kArenaAlignment);
  ss::Status st;
  Output hooked;
  pl::PipelineHooks hooks;
  hooks.ctx = &hooked;
  hooks.on_points = [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) { static_cast<Output*>(c)->cell(p, n, cell); };
  pl::Pipeline* p = pl::Pipeline::create(pc, pb, ss::align_up(mem.data(), ss::kArenaAlignment), mem.size() - ss::kArenaAlignment,
                                         hooks, &st);
  ASSERT_NE(p, nullptr) << ss::status_name(st);
  std::vector<pl::OutPoint> got, batch(977);
  std::size_t refused = 0;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    ss::Status r;
    while ((r = p->push(scan.line(i))) == ss::Status::kOutputFull) {
      ++refused;
      const std::size_t n = p->poll_points(batch.data(), batch.size());
      ASSERT_GT(n, 0u) << "refused with an empty queue";
      got.insert(got.end(), batch.begin(), batch.begin() + static_cast<long>(n));
    }
    ASSERT_EQ(r, ss::Status::kOk);
  }
  while (p->flush() == ss::Status::kOutputFull) {
    const std::size_t n = p->poll_points(batch.data(), batch.size());
    got.insert(got.end(), batch.begin(), batch.begin() + static_cast<long>(n));
  }
  for (std::size_t n; (n = p->poll_points(batch.data(), batch.size())) != 0;)
    got.insert(got.end(), batch.begin(), batch.begin() + static_cast<long>(n));
  EXPECT_GT(refused, 0u) << "the queue never filled: the test proves nothing";
  EXPECT_EQ(p->stats().points_dropped, 0u);
  const ss::Stats& cs = p->simplifier().stats();
  ASSERT_EQ(got.size(), cs.kept_flat + cs.kept_steep);
  ASSERT_EQ(got.size(), hooked.points.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(0, std::memcmp(&got[i].p, &hooked.points[i], sizeof(ss::Point))) << i;
    ASSERT_EQ(got[i].steep, hooked.cls[i] == static_cast<std::uint8_t>(ss::PointClass::kSteep) ? 1 : 0) << i;
  }
}

// The frame queue without a frame hook: full, the oldest frame goes (counted); what is polled is
// the newest frames, whole; a short buffer leaves the frame queued.
TEST(Pipeline, FrameQueueDropsTheOldestAndCountsIt) {
  const Scan scan = sim_scan(ss::SimConfig{});
  Options o = defaults();
  const Output all = new_path(o, scan);  // every frame, through the hook
  ASSERT_GT(all.frame_count, 3u);
  pl::PipelineConfig pc = pipeline_cfg(o, 1024);
  pl::PipelineBudget pb;
  pb.core = o.bud;
  pb.output_frames = 3;
  std::vector<unsigned char> mem(pl::Pipeline::required_bytes(pc, pb) + ss::kArenaAlignment);
  ss::Status st;
  pl::Pipeline* p = pl::Pipeline::create(pc, pb, ss::align_up(mem.data(), ss::kArenaAlignment), mem.size() - ss::kArenaAlignment,
                                         pl::PipelineHooks{}, &st);
  ASSERT_NE(p, nullptr);
  for (std::size_t i = 0; i < scan.size(); ++i) ASSERT_EQ(p->push(scan.line(i)), ss::Status::kOk);
  ASSERT_EQ(p->flush(), ss::Status::kOk);
  EXPECT_EQ(p->stats().frames_queued, 3u);
  EXPECT_EQ(p->stats().frames_dropped, all.frame_count - 3);
  std::vector<std::uint8_t> polled, buf(1400);
  std::size_t len = 0;
  EXPECT_EQ(p->poll_frame(buf.data(), 10, &len), ss::Status::kBufferTooSmall);
  EXPECT_EQ(p->stats().frames_queued, 3u);
  while (p->poll_frame(buf.data(), buf.size(), &len) == ss::Status::kOk) polled.insert(polled.end(), buf.begin(), buf.begin() + static_cast<long>(len));
  EXPECT_EQ(p->poll_frame(buf.data(), buf.size(), &len), ss::Status::kEmpty);
  ASSERT_LE(polled.size(), all.frames.size());
  EXPECT_TRUE(std::equal(polled.begin(), polled.end(), all.frames.end() - static_cast<long>(polled.size())))
      << "the queue kept other frames than the newest three";
}

TEST(Pipeline, CreateRefusesWhatItCannotRun) {
  Options o = defaults();
  o.seam = true;
  pl::PipelineConfig pc = pipeline_cfg(o, 1024);
  pl::PipelineBudget pb;
  pb.core = o.bud;
  const std::size_t need = pl::Pipeline::required_bytes(pc, pb);
  ASSERT_GT(need, 0u);
  std::vector<unsigned char> mem(need + 2 * ss::kArenaAlignment);
  auto* base = static_cast<unsigned char*>(ss::align_up(mem.data(), ss::kArenaAlignment));
  ss::Status st = ss::Status::kOk;
  pl::SeamStagePart part;
  EXPECT_EQ(pl::Pipeline::create(pc, pb, base + 1, need, {}, &st), nullptr);
  EXPECT_EQ(st, ss::Status::kMisaligned);
  EXPECT_EQ(pl::Pipeline::create(pc, pb, base, need - 1, {}, &st), nullptr);
  EXPECT_EQ(st, ss::Status::kBufferTooSmall);
  pc.seam_cfg.tracker.window_mm = 0.5f * pc.seam_cfg.tracker.step_mm;  // a window under the step
  EXPECT_EQ(pl::Pipeline::create(pc, pb, base, need, {}, &st, &part), nullptr);
  EXPECT_EQ(st, ss::Status::kBadArgument);
  EXPECT_EQ(part, pl::SeamStagePart::kTracker);
  pc = pipeline_cfg(o, 1024);
  pc.seam_cfg.joint.travel_axis = 7;
  EXPECT_EQ(pl::Pipeline::create(pc, pb, base, need, {}, &st, &part), nullptr);
  EXPECT_EQ(part, pl::SeamStagePart::kJoint);
  pc = pipeline_cfg(o, 0);  // no room for a profile
  EXPECT_EQ(pl::Pipeline::required_bytes(pc, pb), 0u);
  pc = pipeline_cfg(o, 1024);
  EXPECT_NE(pl::Pipeline::create(pc, pb, base, need, {}, &st), nullptr);
  EXPECT_EQ(st, ss::Status::kOk);
  // The C ABI's unfiltered push and flush refuse a pipeline with the stream filter (they would skip it).
  pc.filter = true;
  pc.filter_cfg.sor_k = 8;
  std::vector<unsigned char> fmem(pl::Pipeline::required_bytes(pc, pb) + ss::kArenaAlignment);
  pl::Pipeline* f = pl::Pipeline::create(pc, pb, ss::align_up(fmem.data(), ss::kArenaAlignment), fmem.size() - ss::kArenaAlignment, {}, &st);
  ASSERT_NE(f, nullptr) << ss::status_name(st);
  const ss::Scanline empty{};
  EXPECT_EQ(f->push_unfiltered(empty), ss::Status::kBadState);
  EXPECT_EQ(f->flush_unfiltered(), ss::Status::kBadState);
  EXPECT_EQ(f->push(empty), ss::Status::kOk);
}

// host/seam_eval no longer discards the stage's configure status.
TEST(Pipeline, SeamEvalSaysWhenTheSeamStageRefuses) {
  ss::SimConfig c;
  c.length_mm = 20.0f;
  ss::SeamEvalOptions o;
  o.tracker.window_mm = 0.5f * o.tracker.step_mm;
  const ss::SeamEval bad = ss::evaluate_seam(c, o);
  EXPECT_EQ(bad.status, ss::Status::kBadArgument);
  EXPECT_EQ(bad.vertices, 0u);
  const ss::SeamEval good = ss::evaluate_seam(c, {});
  EXPECT_EQ(good.status, ss::Status::kOk);
  EXPECT_GT(good.vertices, 0u);
}
