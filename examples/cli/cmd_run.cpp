// seamstream run --source udp://|pcap:|file: [--sink udp://|can:]: scanlines through the pipeline,
// the reduced cloud to a file and to the robot.
#include "net_common.hpp"
#include "run_robot.hpp"
#include "seam_common.hpp"
#include "pgm.hpp"
#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/drivers/frame_profiler.hpp"
#include <fstream>
#include <map>

#include "camera_common.hpp"
#include "seamstream/drivers/usb_source.hpp"
#include "seamstream/drivers/usbmon_io.hpp"
#include "seamstream/drivers/v4l2_capture.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace cli {

namespace {

struct UdpTransport : dr::FrameTransport {
  std::unique_ptr<dr::UdpSender> tx;
  bool send(const std::uint8_t* f, std::size_t n) override { return tx->send(f, n); }
};

struct LivePipeline {
  ss::Simplifier* stage = nullptr;
  std::unique_ptr<StreamFilterStage> filter;  // --pass-through, --sor: in front of the stage
  pr::frame::Encoder* enc = nullptr;
  dr::FrameSink* sink = nullptr;
  std::unique_ptr<pr::LinkController> ctl;  // with --budget-bps: steers the keep rate
  std::uint64_t line_ts = 0, frames_seen = 0;
  // Latency, scanline in to frame out, in fixed memory (a live run may last for days).
  PushTimes entered;
  std::uint64_t oldest_in_frame = UINT64_MAX;
  LatencyHistogram latency_us;
  // With a key: the start counter on disk, raised again before a frame of a new scan id goes
  // (the sequence wrapped after 2^32 frames).
  std::string state_path;
  std::uint64_t persisted_id = 0;
  // --seam: the seam of the raw profiles, to the robot in seam frames and to --seam-out.
  std::unique_ptr<SeamStage> seam;
  std::FILE* seam_csv = nullptr;
  std::uint64_t last_frame_ns = 0;
  double last_travel_mm = 0;
  static constexpr std::uint64_t kHeartbeatNs = 100000000;  // a frame at least every 100 ms
  RobotRun* robot = nullptr;  // --robot: the robot's own interface
  void on_vertex(const ss::seam::SeamVertex& v) {
    if (robot) robot->vertex(v);
    if (enc) enc->add_seam(v);
    if (seam_csv) write_seam_row(seam_csv, v);
  }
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
  unsigned travel_axis = 0;
  std::unique_ptr<ss::io::CloudWriter> writer;
  std::vector<ss::Point> out;
  std::vector<std::uint8_t> cls;
  std::vector<unsigned char> ex;
  double seconds = 0;
  std::uint64_t profiles = 0;
  std::string err;
  bool failed = false;

  std::vector<float> xf;          // --transform: the hand-eye result, applied to what leaves
  std::vector<ss::Point> moved;
  static void on_emit(void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
    auto* x = static_cast<LivePipeline*>(c);
    if (!x->xf.empty()) {
      const float* m = x->xf.data();
      x->moved.assign(p, p + n);
      for (ss::Point& q : x->moved) {
        const float a = q.x_mm, b = q.y_mm, d = q.z_mm;
        q.x_mm = m[0] * a + m[1] * b + m[2] * d + m[3];
        q.y_mm = m[4] * a + m[5] * b + m[6] * d + m[7];
        q.z_mm = m[8] * a + m[9] * b + m[10] * d + m[11];
      }
      p = x->moved.data();
    }
    if (x->enc) {
      // The push that brought the cell's first point.
      x->oldest_in_frame = std::min(x->oldest_in_frame, x->entered.at(cell.born));
      x->enc->add_cell(p, n, cell.cls, x->line_ts, x->travel_axis);
    }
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
  void push(const ss::Scanline& l) {
    if (raw && !failed) write_raw(l);
    line_ts = l.header.timestamp_ns;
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
    if (seam) seam->profile(l.points, l.count, l.header.timestamp_ns);  // the raw profile
    if (filter && filter->active()) filter->push(l, [this](const ss::Scanline& f) { (void)stage->push(f); });
    else (void)stage->push(l);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    ++profiles;
    last_travel_mm = l.header.travel_mm;
    drain();
    if (enc && seam) enc->flush_seam();  // a vertex waits for nothing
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

nlohmann::json driver_json(const pr::IngestStats& in, const pr::ReassemblyStats& r) {
  return {{"driver",
           {{"datagrams", in.datagrams}, {"accepted", in.accepted}, {"stray", in.stray}, {"too_short", in.too_short},
            {"bad_magic", in.bad_magic}, {"bad_version", in.bad_version}, {"bad_crc", in.bad_crc},
            {"bad_encoding", in.bad_encoding}, {"bad_count", in.bad_count}, {"bad_length", in.bad_length},
            {"profiles_complete", r.profiles_complete}, {"profiles_incomplete", r.profiles_incomplete_dropped},
            {"profiles_incomplete_delivered", r.profiles_incomplete_delivered}, {"lost", r.profiles_lost},
            {"duplicated", r.fragments_duplicate}, {"reordered", r.profiles_reordered}, {"late", r.fragments_late},
            {"evicted", r.profiles_evicted}, {"fragments_inconsistent", r.fragments_inconsistent},
            {"bad_sensor", r.fragments_bad_sensor}, {"oversize", r.fragments_oversize},
            {"points_missing", r.points_missing}}}};
}

// What the scanner sent and the pipeline never got whole, said on stderr (the counters alone are
// only in --stats): profiles lost or cut short in transit, datagrams refused as damaged, and, for
// a capture, frames cut short and IPv4 fragments never reassembled. Duplicates, reordering and
// datagrams from other sources lose nothing and are not mentioned.
void warn_transport_loss(const std::string& source, const pr::IngestStats& in, const pr::ReassemblyStats& r,
                         const dr::PcapReadStats* pcap = nullptr) {
  // Appends "N text" to a comma-separated list when N is not 0; a "~" in `text` becomes "s" unless N is 1.
  const auto append = [](std::string* list, std::uint64_t n, const char* text) {
    if (n == 0) return;
    std::string t = text;
    const auto at = t.find('~');
    if (at != std::string::npos) t.replace(at, 1, n == 1 ? "" : "s");
    *list += (list->empty() ? "" : ", ") + std::to_string(n) + " " + t;
  };
  std::string what;
  const auto add = [&](std::uint64_t n, const char* text) { append(&what, n, text); };
  add(r.profiles_lost, "profile~ lost (never arrived)");
  add(r.profiles_incomplete_dropped, "incomplete profile~ dropped");
  add(r.profiles_incomplete_delivered, "incomplete profile~ delivered with gaps");
  add(r.profiles_evicted, "incomplete profile~ evicted (slot table full)");
  if (r.points_missing != 0) what += " (" + std::to_string(r.points_missing) + " points missing)";
  add(r.fragments_late, "fragment~ too late (over 64 profiles behind)");
  add(r.fragments_inconsistent + r.fragments_bad_sensor + r.fragments_oversize, "fragment~ refused (inconsistent, unknown sensor or oversize)");
  add(in.rejected(), "datagram~ refused as damaged");
  if (in.rejected() != 0) {
    std::string why;
    const auto part = [&](std::uint64_t n, const char* text) { append(&why, n, text); };
    part(in.too_short, "too short");
    part(in.bad_magic, "bad magic");
    part(in.bad_version, "bad version");
    part(in.bad_crc, "bad CRC");
    part(in.bad_encoding, "bad encoding");
    part(in.bad_count, "bad count");
    part(in.bad_length, "bad length");
    what += " (" + why + ")";
  }
  if (pcap != nullptr) {
    add(pcap->truncated, "capture frame~ cut short or with lying headers");
    add(pcap->ip_fragments_dropped, "IPv4 fragment~ never reassembled");
    add(pcap->ip_fragments_bad, "IPv4 fragment~ against RFC 791");
  }
  if (what.empty()) return;
  std::fprintf(stderr, "seamstream: warning: %s: %s; --stats lists every counter\n", source.c_str(), what.c_str());
}

}  // namespace


namespace {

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
  std::string seam_out, transform;
  ss::seam::TrackerConfig seam_tc;
  RobotRunOptions robot;
};

// What both sources need to reassemble SSPF profiles.
struct Reassembly {
  pr::ReassemblyConfig cfg;
  std::vector<unsigned char> mem;
  pr::Endpoint scanner;
};

// The robot link: encoder -> bounded queue -> (budget) -> UDP or ISO-TP on CAN.
struct RobotLink {
  std::string to;  // the --sink spec
  std::unique_ptr<dr::Key> key;
  std::unique_ptr<pr::frame::Encoder> enc;
  std::unique_ptr<dr::FrameSink> sink;
  UdpTransport udp_tx;
  std::unique_ptr<dr::IsoTpTransport> can_tx;
};

// The sender's scan id: its start counter, persisted beside the key and raised before any frame
// goes, so every run's freshness values lie above the last run's (docs/robot_link.md).
std::uint32_t next_scan_id(const std::string& state, LivePipeline& pl) {
  std::string err;
  std::uint64_t last = 0;
  if (!dr::FreshnessFile::read(state, &last, &err)) die(err, 1);
  if (last >= 0xFFFFFFFFull) die(state + ": the start counter is exhausted: make a new key for both ends", 1);
  const std::uint64_t id = last + 1;
  if (!dr::FreshnessFile::write(state, id, &err)) die(err, 1);
  pl.state_path = state;
  pl.persisted_id = id;
  return static_cast<std::uint32_t>(id);
}

void open_link(const RunOptions& o, LivePipeline& pl, RobotLink& link) {
  std::string err;
  if (o.sink.empty()) {
    if (!o.key.empty() || o.budget_bps > 0 || o.insecure || o.frame_bytes > 0 || o.frame_coding != "packed")
      die("--key, --insecure, --budget-bps and --frame-bytes go with --sink");
    return;
  }
  const std::string& sk = o.sink;
  pr::Endpoint to;
  std::string iface;
  pr::isotp::Config icfg;
  const bool is_can = can_spec(sk, &iface, &icfg);
  if (!is_can && !(sk.rfind("udp://", 0) == 0 && dr::parse_endpoint(sk.substr(6), &to, &err) && to.port != 0))
    die("--sink: '" + sk + "' is not udp://HOST:PORT or can:IFACE[,fd]" + (err.empty() ? "" : ": " + err));
  if (o.key.empty() && !o.insecure)
    die("--sink needs --key FILE (make one with 'seamstream keygen FILE' and give the robot the same), or --insecure "
        "to send frames anyone on the link can forge or replay");
  if (!o.key.empty()) {
    link.key = dr::Key::load(o.key, &err);
    if (!link.key) die(err, 1);
  }
  dr::FrameTransport* transport = &link.udp_tx;
  if (is_can) {
    auto sock = dr::CanSocket::open(iface, icfg.fd, &err);
    if (!sock) die("--sink " + sk + ": " + err, 1);
    link.can_tx = std::make_unique<dr::IsoTpTransport>(std::move(sock), icfg);
    transport = link.can_tx.get();
  } else {
    link.udp_tx.tx = dr::UdpSender::open(to, &err);
    if (!link.udp_tx.tx) die(err, 1);
  }
  link.to = sk;
  pr::frame::EncoderConfig ec;
  ec.max_frame_bytes = static_cast<std::size_t>(o.frame_bytes > 0 ? o.frame_bytes : is_can ? 1024 : 1400);
  ec.quantum_nm = static_cast<std::uint32_t>(std::llround(o.quantum_mm * 1e6));
  ec.coding = o.frame_coding == "varint" ? pr::frame::Coding::kVarint : pr::frame::Coding::kPacked;
  ec.mac = link.key ? &link.key->mac() : nullptr;
  link.enc = std::make_unique<pr::frame::Encoder>();
  pl.enc = link.enc.get();
  // Insecure frames carry the time in seconds as their scan id: nothing is checked against it.
  ec.scan_id = link.key ? next_scan_id(o.state.empty() ? dr::FreshnessFile::beside(o.key, true) : o.state, pl)
                        : static_cast<std::uint32_t>(std::time(nullptr));
  link.sink = std::make_unique<dr::FrameSink>(transport, static_cast<std::size_t>(o.queue), ec.max_frame_bytes,
                                              o.budget_bps / 8.0);
  if (o.budget_bps > 0) {
    const double payload_share = is_can ? 1024.0 / pr::isotp_wire_bytes(1024, icfg.tx_dl) : 1400.0 / 1466.0;
    pl.ctl = std::make_unique<pr::LinkController>(o.budget_bps / 8.0 * payload_share);
  }
  if (!link.enc->init(ec, &LivePipeline::on_frame, &pl)) die("--frame-bytes must be 96..65535 and --quantum-mm positive");
  pl.sink = link.sink.get();
}

// A capture replayed at its recorded timing (times --speed; 0: as fast as possible); VLP-16 packets
// decoded, SSPF ones reassembled. Returns the driver's counters.
nlohmann::json replay_pcap(const RunOptions& o, const std::string& file, Reassembly& r, LivePipeline& pl) {
  std::string err;
  auto rd = dr::PcapReader::open(file, &err);
  if (!rd) die(err, 1);
  pr::Reassembler* re = pr::Reassembler::create(
      r.cfg, ss::align_up(r.mem.data(), 16), r.mem.size() - 16,
      [](void* c, const ss::Scanline& l) { static_cast<LivePipeline*>(c)->push(l); }, &pl);
  pr::Ingest ingest(re, r.scanner);
  const double speed = o.speed;  // 0: as fast as possible
  std::uint64_t first_ts = 0, t0 = mono_ns(), vlp_packets = 0, vlp_bad = 0, position_packets = 0;
  std::uint32_t vlp_seq = 0;
  dr::Datagram dg;
  const auto wall0 = Clock::now();
  while (!g_stop && rd->next(&dg, &err)) {
    if (first_ts == 0) first_ts = dg.ts_ns;
    if (speed > 0) wait_until(t0 + static_cast<std::uint64_t>(static_cast<double>(dg.ts_ns - first_ts) / speed));
    if (dg.dst_port == pr::vlp16::kPositionPort) {
      ++position_packets;
      continue;
    }
    if (dg.dst_port == pr::vlp16::kDataPort && dg.len == pr::vlp16::kPacketBytes) {
      ++vlp_packets;
      pr::vlp16::PacketInfo info;
      if (pr::vlp16::decode(dg.data, dg.len, &vlp_seq, &info,
                            [](void* c, const ss::Scanline& l) { static_cast<LivePipeline*>(c)->push(l); }, &pl) !=
          pr::vlp16::Result::kOk)
        ++vlp_bad;
      continue;
    }
    ingest.datagram(dg.src_ip, dg.src_port, dg.data, dg.len, dg.ts_ns);
    ingest.tick(dg.ts_ns);
    if (pl.failed) die(pl.err, 1);
  }
  if (!err.empty()) die(err, 1);
  ingest.flush();
  const double wall = std::chrono::duration<double>(Clock::now() - wall0).count();
  const auto& ps = rd->stats();
  warn_transport_loss("pcap:" + file, ingest.stats(), ingest.reassembly(), &ps);
  nlohmann::json extra = driver_json(ingest.stats(), ingest.reassembly());
  extra["pcap"] = {{"frames", ps.frames}, {"not_ipv4", ps.not_ipv4}, {"not_udp", ps.not_udp},
                   {"truncated", ps.truncated}, {"ip_length_wrong", ps.ip_length_wrong}, {"ip_fragments", ps.ip_fragments},
                   {"ip_reassembled", ps.ip_reassembled}, {"ip_fragments_used", ps.ip_fragments_used},
                   {"ip_fragments_dropped", ps.ip_fragments_dropped}, {"ip_fragments_bad", ps.ip_fragments_bad},
                   {"datagrams", ps.datagrams}, {"vlp16_packets", vlp_packets}, {"vlp16_bad", vlp_bad},
                   {"position_packets", position_packets}, {"wall_seconds", wall},
                   {"profiles_per_s", wall > 0 ? static_cast<double>(pl.profiles) / wall : 0.0}};
  return extra;
}

// CPU time of the calling thread, ns.
std::uint64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

// Profiles dropped between the receiving and the simplifying thread: said on stderr.
void warn_ring_drops(std::uint64_t ring_full, std::uint64_t ring_full_points, std::uint64_t too_long,
                     std::uint64_t too_long_points) {
  if (ring_full != 0)
    std::fprintf(stderr,
                 "seamstream: warning: %llu profiles (%llu points) were dropped because the simplifying thread fell "
                 "behind (the ring between the threads was full): try a larger --ring, a lower profile rate, or a "
                 "core of its own for each thread\n",
                 static_cast<unsigned long long>(ring_full), static_cast<unsigned long long>(ring_full_points));
  if (too_long != 0)
    std::fprintf(stderr, "seamstream: warning: %llu profiles (%llu points) were longer than --ring-points and dropped\n",
                 static_cast<unsigned long long>(too_long), static_cast<unsigned long long>(too_long_points));
}

nlohmann::json camera_json(const dr::FrameProfiler& fp, std::uint64_t frames, const std::string& calib) {
  const auto& st = fp.lines();
  return {{"frames", frames}, {"columns", st.columns}, {"valid", st.valid}, {"saturated", st.saturated},
          {"double_peak", st.double_peak}, {"too_wide", st.too_wide}, {"too_weak", st.too_weak},
          {"triangulation_failed", fp.triangulation_failed()}, {"frames_refused", fp.frames_refused()}, {"calibration", calib}};
}

// A USB packet dump (record --source usb:, or tcpdump -i usbmonN): the bulk IN transfers' bytes
// through the deframer and the same ingest as a live USB profiler, paced at --speed.
nlohmann::json replay_usbcap(const RunOptions& o, const std::string& file, Reassembly& r, LivePipeline& pl) {
  pr::Reassembler* re = pr::Reassembler::create(
      r.cfg, ss::align_up(r.mem.data(), 16), r.mem.size() - 16,
      [](void* c, const ss::Scanline& l) { static_cast<LivePipeline*>(c)->push(l); }, &pl);
  pr::Ingest ingest(re, r.scanner);
  struct Ctx {
    pr::Ingest* ingest;
    LivePipeline* pl;
    double speed;
    std::uint64_t first = 0, t0 = 0, now = 0;
  } ctx{&ingest, &pl, o.speed, 0, mono_ns()};
  pr::usb::Deframer deframer([](void* c, const pr::usb::RecordHeader&, const std::uint8_t* d, std::size_t n) {
    auto* x = static_cast<Ctx*>(c);
    x->ingest->datagram(0, 0, d, n, x->now);
    x->ingest->tick(x->now);
  }, &ctx);
  struct Both {
    Ctx* ctx;
    pr::usb::Deframer* d;
  } both{&ctx, &deframer};
  dr::UsbmonReadStats st;
  std::string err;
  if (!dr::read_usbmon(file, [](void* c, const dr::UsbmonEvent& e) {
        auto* b = static_cast<Both*>(c);
        if (g_stop) return;
        if (b->ctx->first == 0) b->ctx->first = e.ts_ns;
        if (b->ctx->speed > 0)
          wait_until(b->ctx->t0 + static_cast<std::uint64_t>(static_cast<double>(e.ts_ns - b->ctx->first) / b->ctx->speed));
        b->ctx->now = e.ts_ns;
        b->d->push(e.data, e.len);
      }, &both, &st, &err))
    die(err, 1);
  if (pl.failed) die(pl.err, 1);
  ingest.flush();
  const auto& ds = deframer.stats();
  if (ds.records_lost + ds.resyncs != 0)
    std::fprintf(stderr, "seamstream: warning: usbcap: %llu records lost, %llu resynchronisations in the capture\n",
                 static_cast<unsigned long long>(ds.records_lost), static_cast<unsigned long long>(ds.resyncs));
  warn_transport_loss("usbcap:" + file, ingest.stats(), ingest.reassembly());
  nlohmann::json extra = driver_json(ingest.stats(), ingest.reassembly());
  extra["usbcap"] = {{"frames", st.frames}, {"bulk_in", st.bulk_in}, {"other", st.other}, {"short_frames", st.short_frames},
                     {"records", ds.records}, {"resyncs", ds.resyncs}, {"crc_errors", ds.crc_errors},
                     {"records_lost", ds.records_lost}, {"bytes_skipped", ds.bytes_skipped}};
  return extra;
}

// Camera frames (PGM) of a line-laser profiler, in name order, one scanline a frame
// (drivers::FrameProfiler), the travel from the calibration (drivers::FrameTravel).
nlohmann::json replay_frames(const std::string& spec, LivePipeline& pl) {
  const CameraSpec cs = camera_spec("frames:", spec, false);
  std::string err;
  dr::Calibration cal;
  if (!dr::read_calibration(cs.calib, &cal, &err)) die(err, 1);
  const std::vector<std::string> names = pgm_files(cs.path);
  if (names.empty()) die("--source frames:" + cs.path + ": no .pgm frames there", 1);
  // A recorded session (record --source v4l2:) says where its frames sit on the sensor, and each
  // frame's sequence number and timestamp.
  std::uint32_t origin[2] = {0, 0};
  std::map<std::string, std::pair<std::uint32_t, std::uint64_t>> when;
  std::ifstream index(cs.path + "/frames.csv");
  std::string line;
  while (index && std::getline(index, line)) {
    if (line.rfind("# origin ", 0) == 0) {
      if (std::sscanf(line.c_str(), "# origin %u %u", &origin[0], &origin[1]) != 2)
        die(cs.path + "/frames.csv: '" + line + "' is not '# origin X Y'", 1);
      continue;
    }
    char name[256];
    unsigned seq;
    unsigned long long ts;
    if (std::sscanf(line.c_str(), "%255[^,],%u,%llu", name, &seq, &ts) == 3) when[cs.path + "/" + name] = {seq, ts};
  }
  dr::FrameTravel travel(cal);
  if (travel.needs_timestamps() && when.empty())
    die(cs.calib + ": travel_speed_mm_s needs the frames' timestamps, and " + cs.path + " has no frames.csv", 1);
  std::unique_ptr<dr::FrameProfiler> fp;
  for (std::size_t k = 0; k < names.size() && !g_stop; ++k) {
    const Pgm f = read_pgm(names[k]);
    if (!fp) {
      fp = std::make_unique<dr::FrameProfiler>(cal, std::max<std::uint32_t>(f.width, 1));
      fp->set_origin(origin[0], origin[1]);
    }
    const std::uint8_t bpp = f.maxval > 255 ? 2 : 1;
    const ss::optics::Image img{f.data.data(), f.width, f.height, std::size_t{f.width} * bpp, bpp, 1};
    const auto w = when.find(names[k]);
    const std::uint32_t seq = w != when.end() ? w->second.first : static_cast<std::uint32_t>(k);
    const std::uint64_t ts = w != when.end() ? w->second.second : 0;
    pl.push(fp->profile(img, seq, ts, travel.at(seq, ts), f.maxval));
    if (pl.failed) die(pl.err, 1);
  }
  return {{"frames", camera_json(*fp, names.size(), cs.calib)}};
}

// A V4L2 camera, live: frames until --seconds, --idle-ms without a frame, Ctrl-C, or the end of
// the stream (unplugged: said, exit 1 after the files are written).
nlohmann::json capture_v4l2(const RunOptions& o, const std::string& spec, LivePipeline& pl) {
  const CameraSpec cs = camera_spec("v4l2:", spec, true);
  std::string err;
  dr::Calibration cal;
  if (!dr::read_calibration(cs.calib, &cal, &err)) die(err, 1);
  auto cam = open_camera(cs);
  const dr::V4l2Setup& su = cam->setup();
  dr::FrameProfiler fp(cal, cam->width());
  fp.set_origin(su.origin_x, su.origin_y);
  struct Ctx {
    dr::FrameProfiler* fp;
    LivePipeline* pl;
    std::uint32_t max;
    dr::FrameTravel travel;
  } ctx{&fp, &pl, cam->max_value(), dr::FrameTravel(cal)};
  std::string end;
  listen_loop(o.listen, [&] {
    return cam->next(100, [](void* c, const ss::optics::Image& img, std::uint32_t seq, std::uint64_t ts) {
      auto* x = static_cast<Ctx*>(c);
      x->pl->push(x->fp->profile(img, seq, ts, x->travel.at(seq, ts), x->max));
    }, &ctx, &end);
  });
  const auto& vs = cam->stats();
  if (!end.empty()) std::fprintf(stderr, "seamstream: warning: v4l2:%s: %s\n", cs.path.c_str(), end.c_str());
  if (vs.dropped + vs.error_flagged != 0)
    std::fprintf(stderr, "seamstream: warning: v4l2:%s: %llu frames dropped by the camera, %llu flagged as errors\n",
                 cs.path.c_str(), static_cast<unsigned long long>(vs.dropped), static_cast<unsigned long long>(vs.error_flagged));
  nlohmann::json j = camera_json(fp, vs.frames, cs.calib);
  j["v4l2"] = {{"error_flagged", vs.error_flagged}, {"dropped", vs.dropped}, {"timeouts", vs.timeouts},
               {"restarts", vs.restarts}, {"ended", end}, {"crop", su.crop}, {"origin", {su.origin_x, su.origin_y}},
               {"fps", su.fps}, {"memory", su.memory}, {"notes", su.notes}};
  return {{"frames", j}};
}

// Live: a receiving thread polls the source into the ingest (reassembly into a fixed SPSC ring),
// this thread simplifies. poll(ingest, err): > 0 data came, 0 none, < 0 the source ended (said).
// Returns the driver's counters and the ring's; *rx_cpu_ns the receiving thread's CPU.
template <class Poll>
nlohmann::json receive_threaded(const RunOptions& o, const std::string& source, Reassembly& r, LivePipeline& pl, Poll poll,
                                std::uint64_t* rx_cpu_ns) {
  std::size_t slots = 1;
  while (slots < static_cast<std::size_t>(o.ring)) slots <<= 1;
  dr::ScanlineRing ring(slots, static_cast<std::size_t>(o.ring_points));
  struct RxCtx {
    dr::ScanlineRing* ring;
    std::size_t ring_points;
    std::uint64_t ring_full = 0, ring_full_points = 0, too_long = 0, too_long_points = 0;
  } rxc{&ring, static_cast<std::size_t>(o.ring_points)};
  pr::Reassembler* re = pr::Reassembler::create(
      r.cfg, ss::align_up(r.mem.data(), 16), r.mem.size() - 16,
      [](void* c, const ss::Scanline& l) {
        auto* x = static_cast<RxCtx*>(c);
        if (x->ring->try_push(l)) return;
        // Dropped before the core: counted, and said on stderr at the end.
        if (l.count > x->ring_points) {
          ++x->too_long;
          x->too_long_points += l.count;
        } else {
          ++x->ring_full;
          x->ring_full_points += l.count;
        }
      },
      &rxc);
  pr::Ingest ingest(re, r.scanner);
  std::atomic<bool> rx_done{false};
  std::string end;
  std::thread rx_thread([&] {
    const std::uint64_t cpu0 = thread_cpu_ns();
    listen_loop(o.listen, [&] {
      const int got = poll(ingest, &end);
      timespec rt{};
      clock_gettime(CLOCK_REALTIME, &rt);
      ingest.tick(static_cast<std::uint64_t>(rt.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(rt.tv_nsec));
      return got;
    });
    ingest.flush();
    *rx_cpu_ns = thread_cpu_ns() - cpu0;
    rx_done = true;
  });
  ss::Scanline l;
  for (;;) {
    if (ring.front(&l)) {
      pl.push(l);
      ring.pop();
      continue;
    }
    if (rx_done) {
      if (!ring.front(&l)) break;
      continue;
    }
    if (pl.sink) {  // nothing came: the link still hears from us (heartbeats)
      pl.tick(mono_ns());
      pl.sink->pump(mono_ns());
    }
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  rx_thread.join();
  if (!end.empty()) std::fprintf(stderr, "seamstream: warning: the source ended: %s\n", end.c_str());
  warn_ring_drops(rxc.ring_full, rxc.ring_full_points, rxc.too_long, rxc.too_long_points);
  const double pts = static_cast<double>(ingest.reassembly().points_delivered);
  warn_transport_loss(source, ingest.stats(), ingest.reassembly());
  nlohmann::json extra = driver_json(ingest.stats(), ingest.reassembly());
  extra["ring"] = {{"ring_full", rxc.ring_full}, {"ring_full_points", rxc.ring_full_points}, {"too_long_for_ring", rxc.too_long},
                   {"too_long_points", rxc.too_long_points},
                   {"receive_cpu_ns_per_mpt", pts > 0 ? static_cast<double>(*rx_cpu_ns) / (pts / 1e6) : 0.0}};
  extra["ended"] = end;
  return extra;
}

nlohmann::json receive_live(const RunOptions& o, const std::string& spec, Reassembly& r, LivePipeline& pl) {
  std::string err;
  const dr::UdpReceiverConfig rc = receiver_config(o.listen, spec);
  auto rx = dr::UdpReceiver::open(rc, &err);
  if (!rx) die(err, 1);
  std::fprintf(stderr, "seamstream: receiving on udp://%s\n", spec.c_str());
  std::uint64_t cpu = 0;
  nlohmann::json extra = receive_threaded(o, "udp://" + spec, r, pl, [&](pr::Ingest& ingest, std::string* end) {
    return rx->poll(20, [](void* c, std::uint32_t ip, std::uint16_t port, const std::uint8_t* d, std::size_t len,
                           std::uint64_t rx_ns) { static_cast<pr::Ingest*>(c)->datagram(ip, port, d, len, rx_ns); },
                    &ingest, end);
  }, &cpu);
  extra["udp"] = {{"calls", rx->stats().calls}, {"datagrams", rx->stats().datagrams}, {"truncated", rx->stats().truncated},
                  {"kernel_drops", rx->stats().kernel_drops}, {"rcvbuf_granted", rx->stats().rcvbuf_granted}};
  for (const auto& [k, v] : extra["ring"].items()) extra["udp"][k] = v;  // where they have always been
  return extra;
}


// A USB profiler (docs/usb_protocol.md): records' datagrams into the same ingest as UDP's.
nlohmann::json receive_usb(const RunOptions& o, const std::string& spec, Reassembly& r, LivePipeline& pl) {
  std::string err;
  auto src = dr::UsbSource::open(usb_config(spec), &err);
  if (!src) die(err, 1);
  const dr::UsbDeviceInfo& in = src->info();
  std::fprintf(stderr, "seamstream: receiving on usb:%04x:%04x (bus %u device %u, serial %s, %u transfers of %zu bytes in flight)\n",
               in.vid, in.pid, in.bus, in.address, in.serial.c_str(), src->transfers(), src->transfer_bytes());
  std::uint64_t cpu = 0;
  nlohmann::json extra = receive_threaded(o, "usb:" + spec, r, pl, [&](pr::Ingest& ingest, std::string* end) {
    return src->poll(20, [](void* c, const pr::usb::RecordHeader&, const std::uint8_t* d, std::size_t len) {
      // The wall clock, as the UDP receiver's kernel timestamps and the ingest's tick are.
      timespec rt{};
      clock_gettime(CLOCK_REALTIME, &rt);
      static_cast<pr::Ingest*>(c)->datagram(0, 0, d, len, static_cast<std::uint64_t>(rt.tv_sec) * 1000000000ull +
                                                             static_cast<std::uint64_t>(rt.tv_nsec));
    }, &ingest, end);
  }, &cpu);
  const dr::UsbStats st = src->stats();
  extra["usb"] = {{"transfers", st.transfers}, {"bytes", st.bytes}, {"zero_length", st.zero_length}, {"timeouts", st.timeouts},
                  {"stalls", st.stalls}, {"overflows", st.overflows}, {"errors", st.errors}, {"resubmits", st.resubmits},
                  {"reconnects", st.reconnects}, {"records", st.stream.records}, {"resyncs", st.stream.resyncs},
                  {"crc_errors", st.stream.crc_errors}, {"records_lost", st.stream.records_lost},
                  {"bytes_skipped", st.stream.bytes_skipped}, {"pool_bytes", src->pool_bytes()}};
  if (st.stream.records_lost + st.stream.resyncs + st.overflows != 0)
    std::fprintf(stderr, "seamstream: warning: usb: %llu records lost, %llu resynchronisations, %llu overflows\n",
                 static_cast<unsigned long long>(st.stream.records_lost), static_cast<unsigned long long>(st.stream.resyncs),
                 static_cast<unsigned long long>(st.overflows));
  return extra;
}

// End of scan on the link: the last frame out, the queue drained (at most about 2 s), its counters.
nlohmann::json close_link(RobotLink& link, LivePipeline& pl) {
  auto& enc = link.enc;
  auto& sink = link.sink;
  enc->flush();
  for (int i = 0; i < 2000 && sink->queued() != 0; ++i) {  // drain, at most about 2 s
    sink->pump(mono_ns());
    if (sink->queued()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const auto& ss_ = sink->stats();
  const auto& es = enc->stats();
  // Frames the link lost after the sink let them go: refused by the peer host (UDP), or never
  // answered with flow control (ISO-TP N_Bs timeouts).
  std::uint64_t lost = 0;
  if (link.udp_tx.tx) {
    link.udp_tx.tx->settle();
    lost = link.udp_tx.tx->peer_refused();
  } else if (link.can_tx) {
    lost = link.can_tx->isotp().timeouts;
  }
  if (lost + ss_.dropped + sink->queued() != 0)
    std::fprintf(stderr,
                 "seamstream: warning: the robot did not get %llu of %llu frames: %llu refused or unanswered by %s "
                 "(is the robot listening?), %llu dropped from a full queue, %llu left in it at the end\n",
                 static_cast<unsigned long long>(lost + ss_.dropped + sink->queued()),
                 static_cast<unsigned long long>(ss_.frames_offered), static_cast<unsigned long long>(lost),
                 link.to.c_str(), static_cast<unsigned long long>(ss_.dropped),
                 static_cast<unsigned long long>(sink->queued()));
  if (es.seam_dropped != 0)
    std::fprintf(stderr, "seamstream: warning: %llu seam vertices were not sent: --frame-bytes is under the %zu a seam frame needs\n",
                 static_cast<unsigned long long>(es.seam_dropped), pr::frame::kMinSeamFrame);
  const LatencyHistogram& lat = pl.latency_us;
  return {{"frames", ss_.frames_sent}, {"bytes", ss_.bytes_sent}, {"points", es.points},
          {"bytes_per_point", es.points ? static_cast<double>(es.bytes) / static_cast<double>(es.points) : 0.0},
          {"dropped", ss_.dropped}, {"lost", lost}, {"retried", ss_.retried}, {"queue_peak", ss_.queue_peak},
          {"left_in_queue", sink->queued()}, {"budget_bytes_per_s", sink->limiter().budget()},
          {"peak_bytes_in_1s", sink->limiter().peak_window_bytes()}, {"authenticated", link.key != nullptr},
          {"scan_id", enc->freshness() >> 32}, {"seam_frames", es.seam_frames}, {"seam_dropped", es.seam_dropped}, {"heartbeats", es.heartbeats},
          {"urgent_sent", ss_.urgent_sent},
          {"latency_us", {{"p50", lat.quantile(0.5)}, {"p99", lat.quantile(0.99)}, {"max", lat.max()}}}};
}

// A cloud file (anything simplify reads), with --out as OUT; with --sink its cells also go to the
// robot. A file has no deadline, so the link sets the pace: when the sink's queue is full the
// reader waits for it (with --budget-bps, at the budget) and nothing is dropped.
int run_file(const RunOptions& o) {
  if (!o.robot.spec.empty()) {
    SeamFileOptions so;
    so.in = o.listen.source.substr(5);
    if (o.stage.axis_given()) so.travel_axis = o.stage.travel_axis;
    so.transform = o.transform;
    so.tc = o.seam_tc;
    so.quiet = o.quiet;
    return run_file_robot(o.robot, so, o.stats);
  }
  SimplifyOptions so;
  so.in = o.listen.source.substr(5);
  so.out = o.out.empty() ? "/dev/null" : o.out;
  so.stage = o.stage;
  so.filt = o.filt;
  so.stats = o.stats;
  so.quiet = o.quiet;
  if (!o.raw_out.empty()) die("--raw-out goes with udp:// and pcap: (a file is its own raw cloud)");
  LivePipeline pl;
  RobotLink link;
  open_link(o, pl, link);
  if (!link.enc) return simplify_file(so);
  pl.travel_axis = so.stage.c.travel_axis;
  so.also_emit = [&](const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
    pl.enc->add_cell(p, n, cell.cls, mono_ns(), pl.travel_axis);
    for (;;) {
      pl.sink->pump(mono_ns());
      if (pl.sink->queued() + 1 < o.queue) break;
      std::this_thread::sleep_for(std::chrono::microseconds(200));  // the link's pace, not a race
    }
    if (pl.failed) die(pl.err, 1);
  };
  so.finish = [&] {
    nlohmann::json extra;
    extra["sink"] = close_link(link, pl);
    if (pl.failed) die(pl.err, 1);
    return extra;
  };
  return simplify_file(so);
}

int run(const RunOptions& o) {
  const std::string& src = o.listen.source;
  if (src.rfind("file:", 0) == 0) return run_file(o);
  ss::Config cfg = o.stage.config();
  if (o.budget_bps > 0) {
    // A link budget is hard: the weld first, and below one point per cell the plate may thin out.
    cfg.flat_share = kLinkFlatShare;
    cfg.cell_floor = false;
  }
  LivePipeline pl;
  std::string err;
  ss::Budget bud;
  // The feature mode's line rings hold 13 lines of max_scanline points a sensor: profiles of up to
  // 8,192 points (longer ones are cut there, counted as oversize) keep them at 16 MB.
  if (cfg.mode == ss::Mode::kFeature) bud.max_scanline = 8192;
  auto harness = ss::Harness::make(cfg, bud, &err, &LivePipeline::on_emit, &pl);
  if (!harness) die(err);
  pl.stage = &harness->stage();
  pl.filter = std::make_unique<StreamFilterStage>(o.filt, std::max<std::uint32_t>(ss::Budget{}.max_scanline, o.ring_points));
  if (!o.out.empty()) {
    pl.writer = ss::io::CloudWriter::create(o.out, {{"intensity", {'F', 4}, 0}, {"tag", {'U', 4}, 4}}, &err);
    if (!pl.writer) die(err, 1);
  }
  if (!o.raw_out.empty()) {
    // The decoded cloud as it reached the core, one scanline property per line (simplify reads it back).
    pl.raw = ss::io::CloudWriter::create(o.raw_out, {{"intensity", {'F', 4}, 0}, {"tag", {'U', 4}, 4}, {"scanline", {'U', 4}, 8}},
                                         &err, false);
    if (!pl.raw) die(err, 1);
  }
  RobotLink link;
  open_link(o, pl, link);
  pl.travel_axis = cfg.travel_axis;
  if (!o.transform.empty()) pl.xf = read_transform(o.transform, "run");
  if (o.seam || !o.seam_out.empty()) {
    ss::seam::JointConfig jc;
    jc.travel_axis = cfg.travel_axis;
    ss::seam::TrackerConfig tc = o.seam_tc;
    tc.travel_axis = cfg.travel_axis;
    pl.seam = std::make_unique<SeamStage>(jc, tc, 65536, [&pl](const ss::seam::SeamVertex& v) { pl.on_vertex(v); });
    if (!pl.xf.empty()) pl.seam->set_transform(pl.xf.data());
    if (!o.seam_out.empty()) {
      pl.seam_csv = std::fopen(o.seam_out.c_str(), "w");
      if (pl.seam_csv == nullptr) die("run: cannot write --seam-out " + o.seam_out, 1);
      write_seam_header(pl.seam_csv);
    }
  }
  std::unique_ptr<RobotRun> robot;
  if (!o.robot.spec.empty()) {
    if (!pl.seam) die("--robot needs --seam: the correction follows the seam");
    robot = std::make_unique<RobotRun>(o.robot);
    pl.robot = robot.get();
  }

  Reassembly r;
  r.cfg.deliver_incomplete = o.deliver_incomplete;
  r.mem.resize(pr::Reassembler::required_bytes(r.cfg) + 16);
  if (!o.scanner.empty() && !dr::parse_endpoint(o.scanner, &r.scanner, &err)) die("--scanner: " + err);
  catch_signals();
  nlohmann::json extra;
  if (src.rfind("pcap:", 0) == 0) extra = replay_pcap(o, src.substr(5), r, pl);
  else if (src.rfind("usbcap:", 0) == 0) extra = replay_usbcap(o, src.substr(7), r, pl);
  else if (src.rfind("udp://", 0) == 0) extra = receive_live(o, src.substr(6), r, pl);
  else if (src.rfind("usb:", 0) == 0) extra = receive_usb(o, src.substr(4), r, pl);
  else if (src.rfind("frames:", 0) == 0) extra = replay_frames(src.substr(7), pl);
  else if (src.rfind("v4l2:", 0) == 0) extra = capture_v4l2(o, src.substr(5), pl);
  else die("--source: '" + src + "' is not udp://ADDR:PORT, usb:VID:PID, pcap:FILE, usbcap:FILE, frames:DIR, v4l2:DEVICE or file:CLOUD");
  {
    const auto t0 = Clock::now();
    if (pl.filter && pl.filter->active()) pl.filter->flush([&](const ss::Scanline& f) { (void)pl.stage->push(f); });
    (void)pl.stage->flush();
    pl.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    pl.drain();
  }
  if (pl.seam) {
    pl.seam->flush();
    if (link.enc) link.enc->flush_seam();
    const auto& ts = pl.seam->stats();
    extra["seam"] = {{"profiles", pl.seam->profiles}, {"profiles_with_joint", pl.seam->with_joint}, {"joints", ts.joints},
                     {"vertices", ts.vertices}, {"lost", ts.lost}, {"tacks", ts.tacks}, {"gaps", ts.gaps},
                     {"joints_outliers", ts.joints_outliers},
                     {"extract_us_per_profile", pl.seam->profiles ? 1e6 * pl.seam->extract_seconds / static_cast<double>(pl.seam->profiles) : 0.0}};
    if (pl.seam_csv && std::fclose(pl.seam_csv) != 0) die("run: cannot write --seam-out " + o.seam_out, 1);
    if (ts.vertices == 0)
      std::fprintf(stderr, "seamstream: warning: --seam: no T-joint in %llu profiles: no seam vertices sent\n",
                   static_cast<unsigned long long>(pl.seam->profiles));
  }
  if (robot) extra["robot"] = robot->finish();
  if (link.enc) extra["sink"] = close_link(link, pl);
  if (pl.failed) die(pl.err, 1);
  if (pl.writer && !pl.writer->close(&err)) die(err, 1);
  if (pl.raw && !pl.raw->close(&err)) die(err, 1);
  if (!pl.stage->stats().balanced()) die("internal error: the counters do not add up", 3);
  // A stream's travel axis is not detected (the core needs it before the first scanline): a scan
  // that does not advance along it loses points as late, and the user must hear it.
  warn_on_loss(pl.stage->stats(), src,
               std::string("with the scanner taken to move along ") + "xyz"[cfg.travel_axis] +
                   "; give the axis it moves along with --travel-axis x|y|z; a sensor that does not travel (a spinning lidar, a "
                   "camera frame) is better recorded with --raw-out FILE and reduced by `seamstream simplify FILE OUT --slice-mm S`");
  warn_on_target(pl.stage->stats(), cfg.target_keep, src);
  warn_on_full_cells(pl.stage->stats(), pl.stage->derived().cell_mm, bud.points_per_cell, src, "try a smaller --cell-mm");
  if (pl.filter) extra.update(pl.filter->stats());
  if (o.stats) print_stats_json(stdout, pl.stage->stats(), pl.stage->derived(), cfg, pl.seconds, pl.stage->state_bytes(), extra);
  return 0;
}
}  // namespace

Command add_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* c = app.add_subcommand("run", "live (udp://), replayed (pcap:) or file (file:) input through the pipeline");
  add_listen_options(c, &o->listen,
                     "udp://ADDR:PORT, usb:VID:PID[,serial=S] (a USB profiler), pcap:FILE, usbcap:FILE (a USB dump), frames:DIR[?calib=FILE] (camera frames), "
                     "v4l2:/dev/videoN?calib=FILE[&format=GREY] (a camera) or file:CLOUD");
  add_stage_options(c, &o->stage);
  o->stage.travel_axis_opt->description("axis the scanner moves along (default: x; detected from the cloud for file:)");
  add_stream_filter_options(c, &o->filt);
  c->add_option("--out", o->out, "the reduced cloud (.ply or .pcd)");
  c->add_option("--raw-out", o->raw_out, "every decoded point as it reached the core (.ply or .pcd; udp:// and pcap:)");
  c->add_flag("--stats", o->stats, "the counters (the driver's too) as JSON on stdout");
  c->add_flag("--quiet", o->quiet, "no progress line");
  c->add_option("--speed", o->speed, "replay pace, times the recorded timing; 0: as fast as possible")
      ->check(zero_or_within(0.001, 1000))->capture_default_str();
  c->add_option("--scanner", o->scanner, "IP:PORT: accept SSPF datagrams from this source only");
  c->add_flag("--deliver-incomplete", o->deliver_incomplete, "pass on profiles with fragments missing (counted)");
  c->add_option("--ring", o->ring, "profiles between the receiving and the simplifying thread (rounded up to a power of 2)")
      ->check(within(2, 1 << 20, true))->capture_default_str();
  c->add_option("--ring-points", o->ring_points, "largest profile the ring carries")->check(within(16, 65536, true))
      ->capture_default_str();
  c->add_option("--sink", o->sink, "udp://HOST:PORT or can:IFACE[,fd]: send the reduced cloud to the robot");
  c->add_option("--key", o->key, "the link's pre-shared key file (seamstream keygen); --sink needs it or --insecure");
  c->add_option("--state", o->state, "the sender's start counter (default KEY.tx-state beside the key)");
  c->add_flag("--insecure", o->insecure, "send unauthenticated frames (anyone on the link can forge or replay them)");
  c->add_option("--budget-bps", o->budget_bps, "never more than N bit/s on the link (default: no budget)")
      ->check(within(1000, 1e10));
  c->add_option("--frame-bytes", o->frame_bytes, "largest robot-link frame (default 1024 on CAN, 1400 on UDP)")
      ->check(within(96, 65507, true));
  c->add_option("--quantum-mm", o->quantum_mm, "coordinate step of the robot-link frames")->check(within(0.000001, 1))
      ->capture_default_str();
  c->add_option("--frame-coding", o->frame_coding, "cloud frames packed (range-coded along the scanlines, about half the bytes) "
                "or varint (for a robot whose decoder predates seamstream 0.4)")
      ->check(CLI::IsMember({"packed", "varint"}))->capture_default_str();
  c->add_option("--queue", o->queue, "frames the sink holds before the oldest goes")->check(within(1, 65536, true))
      ->capture_default_str();
  c->add_flag("--seam", o->seam, "extract the weld seam from the raw profiles: seam frames to the robot, before the cloud's");
  c->add_option("--seam-out", o->seam_out, "FILE.csv: the seam vertices (docs/seam.md); implies --seam");
  c->add_option("--transform", o->transform, "FILE: a 4 x 4 rigid transform (row-major), the hand-eye result: the reduced cloud and "
                "the seam leave in the robot's base frame");
  c->add_option("--seam-step-mm", o->seam_tc.step_mm, "a seam vertex every this much travel and side")->check(within(0.01, 1000))
      ->capture_default_str();
  add_robot_options(c, &o->robot);
  return {c, [o] {
            if (o->listen.source.rfind("file:", 0) == 0 && !o->robot.spec.empty()) {
              if (!o->seam) die("--robot needs --seam: the correction follows the seam");
              if (!o->seam_out.empty() || !o->out.empty() || !o->sink.empty())
                die("run --source file: --robot serves the robot from the file's seam: --seam-out, --out and --sink go without --robot (or use 'seamstream seam')");
            } else if ((o->seam || !o->seam_out.empty() || !o->transform.empty()) && o->listen.source.rfind("file:", 0) == 0)
              die("--seam, --seam-out and --transform go with live and replayed sources; for a file use 'seamstream seam'");
            return run(*o);
          }};
}

}  // namespace cli
