// What `seamstream run` is made of: its options, the live pipeline a source feeds (scanline in,
// reduced cloud, seam and robot-link frames out), and the counters and warnings every source shares.
// The sources are in run_sources.hpp, the robot link in run_link.hpp.
#pragma once

#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "net_common.hpp"
#include "run_robot.hpp"
#include "seam_common.hpp"
#include "seamstream/drivers/frame_profiler.hpp"
#include "seamstream/pipeline/pipeline.hpp"
#include "split_stage.hpp"

namespace cli {

struct RunOptions {
  ListenOptions listen;
  StageOptions stage;
  StreamFilterOptions filt;
  std::string out, raw_out, scanner, sink, key, state, frame_coding = "packed";
  bool insecure = false;
  double speed = 1, budget_bps = 0, quantum_mm = 0.01;
  std::uint32_t ring = 4096, ring_points = 2048, frame_bytes = 0, queue = 256;
  bool stats = false, quiet = false, deliver_incomplete = false;
  bool seam = false;
  // --seam-thread on|off|auto: a live source's seam on a thread of its own, or on the stage thread (as
  // before 2026-12-25); auto: on with 4 or more hardware threads (receiving, seam, stage and one more).
  std::string seam_thread = "auto";
  std::uint32_t threads = 1;  // --threads: the stage split by sensor (SplitStage; file: simplify_file's)
  std::string seam_out, transform;
  ss::seam::TrackerConfig seam_tc;
  RobotRunOptions robot;  // --robot, --robot-idle-ms (run_robot.hpp)
};

// What both sources need to reassemble SSPF profiles.
struct Reassembly {
  pr::ReassemblyConfig cfg;
  std::vector<unsigned char> mem;
  pr::Endpoint scanner;
};

/// The scanline consumer every source feeds: stream filters, the simplifier, the seam stage, the
/// writers and the robot link's encoder and sink.
struct LivePipeline {
  // lib's scanner-side pipeline (pipeline/pipeline.hpp): stream filter, simplifier, seam stage,
  // encoder, in `arena`; what leaves goes to on_emit, on_frame and on_vertex.
  std::vector<unsigned char> arena;
  ss::pipeline::Pipeline* pipe = nullptr;
  ss::Simplifier* stage = nullptr;   // pipe's
  pr::frame::Encoder* enc = nullptr;  // pipe's, with --sink
  dr::FrameSink* sink = nullptr;
  std::unique_ptr<pr::LinkController> ctl;  // with --budget-bps: steers the keep rate
  std::uint64_t frames_seen = 0;
  // Latency, scanline in to frame out, in fixed memory (a live run may last for days).
  PushTimes entered;
  std::uint64_t oldest_in_frame = UINT64_MAX;
  LatencyHistogram latency_us;
  // With a key: the start counter on disk, raised again before a frame of a new scan id goes
  // (the sequence wrapped after 2^32 frames).
  std::string state_path;
  std::uint64_t persisted_id = 0;
  // --seam: the seam of the raw profiles (seam_stage, or pipe's with --sink), to the robot in seam frames and to --seam-out.
  bool seam = false;
  std::FILE* seam_csv = nullptr;
  std::uint64_t last_frame_ns = 0;
  double last_travel_mm = 0;
  static constexpr std::uint64_t kHeartbeatNs = 100000000;  // a frame at least every 100 ms
  // Each seam vertex, as the tracker gives it (in the robot's base frame with --transform), after
  // the link's encoder took it: to --seam-out, then to every consumer in `vertex_consumers`.
  static void on_vertex(void* c, const ss::seam::SeamVertex& v) {
    auto* x = static_cast<LivePipeline*>(c);
    if (x->seam_csv) write_seam_row(x->seam_csv, v);
    for (const auto& consume : x->vertex_consumers) consume(v);
  }
  // The place for a per-vertex consumer of the seam (a robot correction interface, say): called in
  // the thread that runs the seam (a live source's own seam thread, else the simplifying thread),
  // once a vertex, in order; it must not block.
  std::vector<std::function<void(const ss::seam::SeamVertex&)>> vertex_consumers;
  // The link is never silent for longer than kHeartbeatNs: a quiet scanner from a dead one.
  void tick(std::uint64_t now) {
    if (!enc) return;
    if (last_frame_ns == 0) last_frame_ns = now;
    if (now - last_frame_ns >= kHeartbeatNs) enc->heartbeat(now, last_travel_mm);
  }
  static void on_frame(void* c, const std::uint8_t* f, std::size_t n) {
    auto* x = static_cast<LivePipeline*>(c);
    x->last_frame_ns = mono_ns();
    if (!x->state_path.empty() && (x->enc->freshness() >> 32) > x->persisted_id) {
      x->persisted_id = x->enc->freshness() >> 32;
      if (!dr::FreshnessFile::write(x->state_path, x->persisted_id, &x->err)) x->failed = true;
    }
    const std::uint64_t now = mono_ns();
    if (x->oldest_in_frame != UINT64_MAX) x->latency_us.add(static_cast<double>(now - x->oldest_in_frame) * 1e-3);
    // Seam frames and heartbeats go before queued cloud frames (pr::frame::Kind in flags bits 1-2).
    const bool cloud = pr::frame::is_cloud_frame(f, n);
    if (cloud) x->oldest_in_frame = UINT64_MAX;
    x->sink->offer(f, n, now, !cloud);
  }
  std::unique_ptr<ss::io::CloudWriter> writer;
  std::vector<ss::Point> out;
  std::vector<std::uint8_t> cls;
  std::vector<unsigned char> ex;
  double seconds = 0;
  std::uint64_t profiles = 0;
  std::string err;
  bool failed = false;

  std::vector<float> xf;          // --transform: the hand-eye result, applied by pipe to what leaves
  // A finished cell's points (transformed), before pipe's encoder takes them.
  static void on_emit(void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
    auto* x = static_cast<LivePipeline*>(c);
    // The push that brought the cell's first point.
    if (x->enc) x->oldest_in_frame = std::min(x->oldest_in_frame, x->entered.at(cell.born));
    if (!x->writer) return;
    x->out.insert(x->out.end(), p, p + n);
    x->cls.insert(x->cls.end(), n, static_cast<std::uint8_t>(cell.cls));
  }
  std::unique_ptr<ss::io::CloudWriter> raw;  // --raw-out: every decoded point, before the core
  std::vector<unsigned char> raw_ex;
  void write_raw(const ss::Scanline& l) {
    raw_ex.resize(l.count * 12);
    for (std::size_t i = 0; i < l.count; ++i) {
      const std::uint32_t line = l.header.sequence;
      std::memcpy(raw_ex.data() + i * 12, &l.points[i].intensity, 4);
      std::memcpy(raw_ex.data() + i * 12 + 4, &l.points[i].tag, 4);
      std::memcpy(raw_ex.data() + i * 12 + 8, &line, 4);
    }
    if (!raw->write(l.points, nullptr, raw_ex.data(), l.count, &err)) failed = true;
  }
  // --threads N > 1 (a live or replayed source): instead of pipe, the stream filter (CLI's), the
  // reduction split by sensor over N lane threads (SplitStage) and the seam stage, on this thread, on
  // the raw profiles in input order, as pipe's is (docs/algorithm.md, "More than one core").
  std::unique_ptr<StreamFilterStage> filter;
  std::unique_ptr<SplitStage> split;
  std::unique_ptr<BusyClock> busy = std::make_unique<BusyClock>();  // with split: the union of the lanes' busy intervals
  std::vector<unsigned char> seam_arena;     // --seam without --sink: seam_stage's memory
  ss::pipeline::SeamStage* seam_stage = nullptr;
  std::uint64_t seam_ns = 0;
  std::vector<ss::Point> moved;  // --transform with split: a cell's points in the robot's frame (sized once)
  static void on_split_emit(void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
    auto* x = static_cast<LivePipeline*>(c);
    if (x->xf.empty()) return on_emit(c, p, n, cell);
    for (std::size_t at = 0; at < n;) {  // in pieces of moved's size, as pipe's on_cell does
      const std::size_t k = std::min(n - at, x->moved.size());
      const float* m = x->xf.data();
      for (std::size_t i = 0; i < k; ++i) x->moved[i] = ss::pipeline::transformed(m, p[at + i]);
      on_emit(c, x->moved.data(), k, cell);
      at += k;
    }
  }
  // The seam stage (seam_stage: every --seam run without --sink) on one raw profile, timed. Called
  // by push() on the stage thread, or by the seam's own thread when seam_elsewhere (a live source,
  // receive_threaded: the ring's second reader); in input order either way.
  bool seam_elsewhere = false;
  void push_seam(const ss::Scanline& l) {
    const std::uint64_t t0 = mono_ns();
    (void)seam_stage->profile(l.points, l.count, l.header.timestamp_ns);
    seam_ns += mono_ns() - t0;
  }
  void push_split(const ss::Scanline& l) {
    if (filter->active()) filter->push(l, [this](const ss::Scanline& f) { split->push(f, [this] { drain(); }); });
    else split->push(l, [this] { drain(); });
    ++profiles;
    last_travel_mm = l.header.travel_mm;
    drain();
  }
  /// The end of the scan: the filter's held line, every lane's cells, the seam's last vertices.
  void flush() {
    const auto t0 = Clock::now();
    if (split) {
      if (filter->active()) filter->flush([this](const ss::Scanline& f) { split->push(f, [this] { drain(); }); });
      split->flush([this] { drain(); });
    } else {
      (void)pipe->flush();  // no point queue: never kOutputFull
      seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    }
    if (seam_stage) seam_stage->flush();
    drain();
  }
  // The stage's counters, whichever runs it (split: every lane's added, after flush()).
  ss::Stats stage_stats() const { return split ? split->split().total_stats() : stage->stats(); }
  const ss::Derived& stage_derived() const { return split ? split->split().derived(0) : stage->derived(); }
  std::size_t stage_bytes() const { return split ? split->split().state_bytes() : stage->state_bytes(); }
  double stage_seconds() const { return split ? busy->seconds() : seconds; }
  const ss::pipeline::SeamStage* seam_of() const { return seam_stage ? seam_stage : pipe->seam(); }
  std::uint64_t seam_time_ns() const { return seam_stage ? seam_ns : pipe->stats().seam_ns; }
  void push(const ss::Scanline& l) {
    if (raw && !failed) write_raw(l);
    if (seam_stage && !seam_elsewhere) push_seam(l);
    if (split) return push_split(l);
    if (ctl) {
      ctl->input(l.count, mono_ns());
      ctl->backlog(sink->queued() * 1024);
      if (enc->stats().frames != frames_seen) {
        frames_seen = enc->stats().frames;
        ctl->output(static_cast<std::size_t>(enc->stats().bytes), static_cast<std::size_t>(enc->stats().points));
      }
      stage->set_target_keep(ctl->target());
    }
    if (enc) entered.add(stage->stats().points_in, mono_ns());
    const auto t0 = Clock::now();
    const std::uint64_t seam0 = pipe->stats().seam_ns;
    (void)pipe->push(l);  // no point queue: never kOutputFull
    seconds += std::chrono::duration<double>(Clock::now() - t0).count() - 1e-9 * static_cast<double>(pipe->stats().seam_ns - seam0);
    ++profiles;
    last_travel_mm = l.header.travel_mm;
    drain();
    if (sink) {
      tick(mono_ns());
      sink->pump(mono_ns());
    }
  }
  void drain() {
    if (out.empty()) return;
    if (writer && !failed) {
      ex.resize(out.size() * 8);
      for (std::size_t i = 0; i < out.size(); ++i) {
        std::memcpy(ex.data() + i * 8, &out[i].intensity, 4);
        std::memcpy(ex.data() + i * 8 + 4, &out[i].tag, 4);
      }
      if (!writer->write(out.data(), cls.data(), ex.data(), out.size(), &err)) failed = true;
    }
    out.clear();
    cls.clear();
  }
};

/// The driver's counters (ingest and reassembly) as `run --stats` prints them.
nlohmann::json driver_json(const pr::IngestStats& in, const pr::ReassemblyStats& r);
/// What the scanner sent and the pipeline never got whole, said on stderr.
void warn_transport_loss(const std::string& source, const pr::IngestStats& in, const pr::ReassemblyStats& r,
                         const dr::PcapReadStats* pcap = nullptr);
/// Profiles dropped between the receiving and the simplifying thread: said on stderr.
/// `ring_full_seam` of `ring_full` were refused while the seam's own thread was the reader behind.
void warn_ring_drops(std::uint64_t ring_full, std::uint64_t ring_full_points, std::uint64_t too_long,
                     std::uint64_t too_long_points, std::uint64_t ring_full_seam = 0);
/// A camera source's counters.
nlohmann::json camera_json(const dr::FrameProfiler& fp, std::uint64_t frames, const std::string& calib);
/// CPU time of the calling thread, ns.
std::uint64_t thread_cpu_ns();

}  // namespace cli
