// seamstream record / run / sim --udp: the driver layer on the command line.
#include <signal.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/drivers/auth.hpp"
#include "seamstream/drivers/can_link.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/drivers/frame_sink.hpp"
#include "seamstream/proto/frame.hpp"
#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/drivers/scanline_ring.hpp"
#include "seamstream/drivers/udp.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/proto/ingest.hpp"
#include "seamstream/proto/link.hpp"
#include "seamstream/proto/vlp16.hpp"

namespace cli {

namespace dr = seamstream::drivers;
namespace pr = seamstream::proto;

namespace {

// Under a link budget flat cells are guaranteed only this share of what the link carries: the
// robot needs the weld zone first (bench-link shows what a CAN bus delivers).
constexpr float kLinkFlatShare = 0.05f;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }
void catch_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::uint64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

// Sleeps until the monotonic time t (ns): sleep while far, spin the last 50 us.
void wait_until(std::uint64_t t) {
  for (;;) {
    const std::uint64_t now = mono_ns();
    if (now >= t) return;
    if (t - now > 60000) {
      const std::uint64_t d = t - now - 50000;
      timespec ts{static_cast<time_t>(d / 1000000000ull), static_cast<long>(d % 1000000000ull)};
      nanosleep(&ts, nullptr);
    }
  }
}

dr::UdpReceiverConfig receiver_config(const Args& a, const std::string& spec) {
  dr::UdpReceiverConfig rc;
  std::string err;
  if (!dr::parse_endpoint(spec, &rc.bind, &err)) die("--source: " + err);
  rc.rcvbuf_bytes = static_cast<int>(num(a, "--rcvbuf", rc.rcvbuf_bytes));
  return rc;
}

// "can:IFACE[,fd]" -> interface and ISO-TP config (ids 0x6A0 data, 0x6A1 flow control).
bool can_spec(const std::string& s, std::string* iface, seamstream::proto::isotp::Config* c) {
  if (s.rfind("can:", 0) != 0) return false;
  std::string rest = s.substr(4);
  c->tx_id = 0x6A0;
  c->rx_id = 0x6A1;
  const auto comma = rest.find(',');
  if (comma != std::string::npos) {
    if (rest.substr(comma + 1) == "fd") {
      c->fd = true;
      c->tx_dl = 64;
    }
    rest = rest.substr(0, comma);
  }
  *iface = rest;
  return !rest.empty();
}

std::string strip(const std::string& s, const char* prefix) {
  const std::size_t n = std::strlen(prefix);
  return s.compare(0, n, prefix) == 0 ? s.substr(n) : std::string();
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// record: datagrams from a UDP port into a pcap file.

int cmd_record(const Args& a) {
  check_known(a, {"--source", "--out", "--seconds", "--count", "--idle-ms", "--rcvbuf", "--quiet"});
  const std::string spec = strip(a.get("--source"), "udp://");
  if (spec.empty() || !a.has("--out")) die("record needs --source udp://ADDR:PORT and --out FILE.pcap");
  const dr::UdpReceiverConfig rc = receiver_config(a, spec);
  std::string err;
  auto rx = dr::UdpReceiver::open(rc, &err);
  if (!rx) die(err, 1);
  auto w = dr::PcapWriter::create(a.get("--out"), &err);
  if (!w) die(err, 1);
  catch_signals();
  const double seconds = num(a, "--seconds", 0), count = num(a, "--count", 0), idle_ms = num(a, "--idle-ms", 0);
  struct Ctx {
    dr::PcapWriter* w;
    pr::Endpoint local;
    std::uint64_t n = 0;
  } ctx{w.get(), rc.bind};
  ctx.local.port = rx->local_port();
  if (ctx.local.ip == 0) ctx.local.ip = 0x7F000001;  // an unspecified bind address is recorded as loopback
  const std::uint64_t t0 = mono_ns();
  std::uint64_t last = t0;
  std::fprintf(stderr, "seamstream: recording %s to %s (receive buffer %d bytes)\n", dr::endpoint_string(ctx.local).c_str(),
               a.get("--out").c_str(), rx->stats().rcvbuf_granted);
  while (!g_stop) {
    const int got = rx->poll(50, [](void* c, std::uint32_t ip, std::uint16_t port, const std::uint8_t* d, std::size_t len,
                                    std::uint64_t rx_ns) {
      auto* x = static_cast<Ctx*>(c);
      dr::Datagram dg;
      dg.ts_ns = rx_ns;
      dg.src_ip = ip;
      dg.src_port = port;
      dg.dst_ip = x->local.ip;
      dg.dst_port = x->local.port;
      dg.data = d;
      dg.len = len;
      x->w->write(dg);
      ++x->n;
    }, &ctx, &err);
    if (got < 0) die(err, 1);
    const std::uint64_t now = mono_ns();
    if (got > 0) last = now;
    if (count > 0 && static_cast<double>(ctx.n) >= count) break;
    if (seconds > 0 && static_cast<double>(now - t0) >= seconds * 1e9) break;
    if (idle_ms > 0 && ctx.n > 0 && static_cast<double>(now - last) >= idle_ms * 1e6) break;
  }
  w->close();
  std::fprintf(stderr, "seamstream: recorded %llu datagrams (%llu truncated, %llu dropped by the kernel)\n",
               static_cast<unsigned long long>(ctx.n), static_cast<unsigned long long>(rx->stats().truncated),
               static_cast<unsigned long long>(rx->stats().kernel_drops));
  return 0;
}

// ------------------------------------------------------------------------------------------------
// sim --udp: the scanner emulator, the simulated scan as real packets at a real profile rate.

int cmd_sim_udp(const Args& a) {
  check_known(a, {SIM_OPTIONS, "--udp", "--rate", "--encoding", "--loops", "--quiet", "--intensity", "--mtu"});
  const ss::SimConfig sc = sim_config(a);
  std::string err;
  pr::Endpoint to;
  if (!dr::parse_endpoint(a.get("--udp"), &to, &err)) die("--udp: " + err);
  auto tx = dr::UdpSender::open(to, &err);
  if (!tx) die(err, 1);
  const double rate = num(a, "--rate", 1000);  // profiles per second per sensor
  const double loops = num(a, "--loops", 1);
  const std::string enc = a.get("--encoding", "int16");
  pr::ProfileHeader h;
  if (enc == "int16") {
    h.encoding = pr::Encoding::kProfileInt16;
    h.scale_nm = 10000;  // 10 um a step: +-327 mm
  } else if (enc == "xyz") {
    h.encoding = pr::Encoding::kXyzMicrometre;
  } else {
    die("--encoding: '" + enc + "' is not int16 or xyz");
  }
  if (a.has("--intensity")) h.flags |= pr::kFlagIntensity;
  const std::size_t mtu = static_cast<std::size_t>(num(a, "--mtu", 1500));
  const std::size_t per = pr::points_per_datagram(h.encoding, h.flags, mtu - 28);
  catch_signals();
  // One pass of the scan is simulated and encoded up front, so the send loop costs only a
  // restamp (sequence, travel, time, CRC) and a send: the emulator keeps real profile rates.
  struct Sent {
    std::size_t off, len;
    std::uint16_t sensor;
    std::uint32_t seq;
    std::int64_t travel_um;
    bool first;  // first datagram of a travel step (pacing point)
  };
  std::vector<std::uint8_t> pass;
  std::vector<Sent> dgs;
  std::uint32_t per_sensor[2] = {0, 0};
  {
    ss::ProfileSim sim(sc);
    std::vector<ss::Point> buf(sim.max_points());
    std::vector<std::uint8_t> dg(pr::kMaxDatagram + 64);
    ss::Scanline l;
    while (sim.next(buf.data(), &l)) {
      h.sensor_id = static_cast<std::uint16_t>(l.header.sensor_id);
      h.sequence = per_sensor[l.header.sensor_id & 1]++;
      h.travel_um = static_cast<std::int64_t>(std::llround(l.header.travel_mm * 1000.0));
      h.point_count = static_cast<std::uint32_t>(l.count);
      h.frag_count = static_cast<std::uint16_t>((l.count + per - 1) / per);
      for (std::uint16_t f = 0; f < h.frag_count; ++f) {
        h.frag_index = f;
        h.first_point = static_cast<std::uint32_t>(f * per);
        h.frag_points = static_cast<std::uint16_t>(std::min(per, l.count - f * per));
        const std::size_t n = pr::encode_packet(h, l.points + h.first_point, dg.data(), dg.size());
        dgs.push_back({pass.size(), n, h.sensor_id, h.sequence, h.travel_um, l.header.sensor_id == 0 && f == 0});
        pass.insert(pass.end(), dg.begin(), dg.begin() + static_cast<long>(n));
      }
    }
  }
  const std::uint64_t period = rate > 0 ? static_cast<std::uint64_t>(1e9 / rate) : 0;
  const std::int64_t loop_um = static_cast<std::int64_t>((sc.length_mm + 10.0f) * 1000.0f);
  std::uint64_t due = mono_ns();
  std::uint64_t profiles = 0, steps = 0;
  const std::uint64_t t_start = mono_ns();
  for (int loop = 0; loop < static_cast<int>(loops) && !g_stop; ++loop) {
    for (const Sent& s : dgs) {
      if (g_stop) break;
      if (s.first) {
        if (period) {
          wait_until(due);
          due += period;
        }
        ++steps;
      }
      std::uint8_t* d = pass.data() + s.off;
      pr::restamp_packet(d, s.len, s.seq + static_cast<std::uint32_t>(loop) * per_sensor[s.sensor & 1],
                         s.travel_um + loop * loop_um, mono_ns());
      tx->send(d, s.len);
      profiles += (d[pr::off::kFragIndex] | d[pr::off::kFragIndex + 1]) == 0;
    }
  }
  const double secs = static_cast<double>(mono_ns() - t_start) * 1e-9;
  std::fprintf(stderr, "seamstream: %.0f travel steps a second achieved (asked %.0f)\n", secs > 0 ? static_cast<double>(steps) / secs : 0.0, rate);
  std::fprintf(stderr, "seamstream: sent %llu profiles in %llu datagrams to %s (%llu refused by the kernel)\n",
               static_cast<unsigned long long>(profiles), static_cast<unsigned long long>(tx->sent()),
               dr::endpoint_string(to).c_str(), static_cast<unsigned long long>(tx->refused()));
  return 0;
}

// ------------------------------------------------------------------------------------------------
// run: live, replayed or file input through the core pipeline.

namespace {

struct UdpTransport : dr::FrameTransport {
  std::unique_ptr<dr::UdpSender> tx;
  bool send(const std::uint8_t* f, std::size_t n) override { return tx->send(f, n); }
};

struct Pipeline {
  ss::Simplifier* stage = nullptr;
  pr::frame::Encoder* enc = nullptr;
  dr::FrameSink* sink = nullptr;
  std::unique_ptr<pr::LinkController> ctl;  // with --budget-bps: steers the keep rate
  std::uint64_t line_ts = 0, frames_seen = 0;
  // Latency, scanline in to frame out: when each push began, by the input count before it.
  std::vector<std::pair<std::uint64_t, std::uint64_t>> entered;
  std::uint64_t oldest_in_frame = UINT64_MAX;
  std::vector<double> latency_us;
  static void on_frame(void* c, const std::uint8_t* f, std::size_t n) {
    auto* x = static_cast<Pipeline*>(c);
    const std::uint64_t now = mono_ns();
    if (x->oldest_in_frame != UINT64_MAX) x->latency_us.push_back(static_cast<double>(now - x->oldest_in_frame) * 1e-3);
    x->oldest_in_frame = UINT64_MAX;
    x->sink->offer(f, n, now);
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

  static void on_emit(void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
    auto* x = static_cast<Pipeline*>(c);
    if (x->enc) {
      // The push that brought the cell's first point.
      auto it = std::upper_bound(x->entered.begin(), x->entered.end(), std::make_pair(cell.born, UINT64_MAX));
      if (it != x->entered.begin()) x->oldest_in_frame = std::min(x->oldest_in_frame, std::prev(it)->second);
      x->enc->add_cell(p, n, cell.cls, x->line_ts, x->travel_axis);
    }
    if (!x->writer) return;
    x->out.insert(x->out.end(), p, p + n);
    x->cls.insert(x->cls.end(), n, static_cast<std::uint8_t>(cell.cls));
  }
  void push(const ss::Scanline& l) {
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
    if (enc) entered.emplace_back(stage->stats().points_in, mono_ns());
    const auto t0 = Clock::now();
    (void)stage->push(l);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    ++profiles;
    drain();
    if (sink) sink->pump(mono_ns());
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

}  // namespace


int cmd_run(const Args& a) {
  const std::string src = a.get("--source");
  if (src.rfind("file:", 0) == 0) {
    // Any cloud simplify reads: the same path, with --out as OUT.
    Args b = a;
    b.opt.erase("--source");
    b.opt.erase("--out");
    b.pos = {src.substr(5), a.get("--out", "/dev/null")};
    return cmd_simplify(b);
  }
  check_known(a, {"--source", "--out", "--stats", "--speed", "--seconds", "--idle-ms", "--rcvbuf", "--quiet",
                  "--deliver-incomplete", "--scanner", "--mode", "--cell-mm", "--sub-mm", "--flat-keep", "--steep-keep",
                  "--threshold", "--threshold-mode", "--target-keep", "--seed", "--travel-axis", "--dilate", "--ring",
                  "--ring-points", "--sink", "--key", "--budget-bps", "--frame-bytes", "--quantum-mm", "--queue"});
  if (src.empty()) die("run needs --source udp://ADDR:PORT | pcap:FILE | file:CLOUD");
  ss::Config cfg = stage_config(a);
  if (a.has("--budget-bps")) {
    // A link budget is hard: the weld first, and below one point per cell the plate may thin out.
    cfg.flat_share = kLinkFlatShare;
    cfg.cell_floor = false;
  }
  Pipeline pl;
  std::string err;
  auto harness = ss::Harness::make(cfg, ss::Budget{}, &err, &Pipeline::on_emit, &pl);
  if (!harness) die(err);
  pl.stage = &harness->stage();
  if (a.has("--out")) {
    pl.writer = ss::io::CloudWriter::create(a.get("--out"), {{"intensity", {'F', 4}, 0}, {"tag", {'U', 4}, 4}}, &err);
    if (!pl.writer) die(err, 1);
  }

  // The robot link: encoder -> bounded queue -> (budget) -> UDP.
  std::unique_ptr<dr::Key> key;
  if (a.has("--key")) {
    key = dr::Key::load(a.get("--key"), &err);
    if (!key) die(err, 1);
  }
  std::unique_ptr<pr::frame::Encoder> enc;
  std::unique_ptr<dr::FrameSink> sink;
  UdpTransport udp_tx;
  std::unique_ptr<dr::IsoTpTransport> can_tx;
  dr::FrameTransport* transport = &udp_tx;
  if (a.has("--sink")) {
    const std::string sk = a.get("--sink");
    pr::Endpoint to;
    std::string iface;
    pr::isotp::Config icfg;
    bool is_can = false;
    if (can_spec(sk, &iface, &icfg)) {
      auto sock = dr::CanSocket::open(iface, icfg.fd, &err);
      if (!sock) die("--sink " + sk + ": " + err, 1);
      can_tx = std::make_unique<dr::IsoTpTransport>(std::move(sock), icfg);
      transport = can_tx.get();
      is_can = true;
    } else if (sk.rfind("udp://", 0) == 0 && dr::parse_endpoint(sk.substr(6), &to, &err)) {
      udp_tx.tx = dr::UdpSender::open(to, &err);
      if (!udp_tx.tx) die(err, 1);
    } else {
      die("--sink: '" + sk + "' is not udp://HOST:PORT or can:IFACE[,fd]");
    }
    pr::frame::EncoderConfig ec;
    ec.max_frame_bytes = static_cast<std::size_t>(num(a, "--frame-bytes", is_can ? 1024 : 1400));
    ec.quantum_nm = static_cast<std::uint32_t>(std::llround(num(a, "--quantum-mm", 0.01) * 1e6));
    ec.scan_id = static_cast<std::uint32_t>(mono_ns() / 1000000000ull);
    ec.mac = key ? &key->mac() : nullptr;
    enc = std::make_unique<pr::frame::Encoder>();
    sink = std::make_unique<dr::FrameSink>(transport, static_cast<std::size_t>(num(a, "--queue", 256)), ec.max_frame_bytes,
                                           num(a, "--budget-bps", 0) / 8.0);
    if (a.has("--budget-bps")) {
      const double payload_share = is_can ? 1024.0 / pr::isotp_wire_bytes(1024, icfg.tx_dl) : 1400.0 / 1466.0;
      pl.ctl = std::make_unique<pr::LinkController>(num(a, "--budget-bps", 0) / 8.0 * payload_share);
    }
    if (!enc->init(ec, &Pipeline::on_frame, &pl))
      die("--frame-bytes must be 96..65535 and --quantum-mm positive");
    pl.enc = enc.get();
    pl.sink = sink.get();
  } else if (a.has("--key") || a.has("--budget-bps")) {
    die("--key and --budget-bps go with --sink");
  }
  pl.travel_axis = cfg.travel_axis;

  pr::ReassemblyConfig rcfg;
  rcfg.deliver_incomplete = a.has("--deliver-incomplete");
  std::vector<unsigned char> rmem(pr::Reassembler::required_bytes(rcfg) + 16);
  pr::Endpoint scanner;
  if (a.has("--scanner") && !dr::parse_endpoint(a.get("--scanner"), &scanner, &err)) die("--scanner: " + err);
  nlohmann::json extra = nlohmann::json::object();
  catch_signals();

  if (src.rfind("pcap:", 0) == 0) {
    auto rd = dr::PcapReader::open(src.substr(5), &err);
    if (!rd) die(err, 1);
    pr::Reassembler* re = pr::Reassembler::create(
        rcfg, ss::align_up(rmem.data(), 16), rmem.size() - 16,
        [](void* c, const ss::Scanline& l) { static_cast<Pipeline*>(c)->push(l); }, &pl);
    pr::Ingest ingest(re, scanner);
    const double speed = num(a, "--speed", 1.0);  // 0: as fast as possible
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
                              [](void* c, const ss::Scanline& l) { static_cast<Pipeline*>(c)->push(l); }, &pl) !=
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
    extra = driver_json(ingest.stats(), ingest.reassembly());
    extra["pcap"] = {{"frames", ps.frames}, {"not_ipv4", ps.not_ipv4}, {"not_udp", ps.not_udp},
                     {"truncated", ps.truncated}, {"ip_length_wrong", ps.ip_length_wrong}, {"ip_fragments", ps.ip_fragments},
                     {"ip_reassembled", ps.ip_reassembled}, {"ip_fragments_dropped", ps.ip_fragments_dropped},
                     {"datagrams", ps.datagrams}, {"vlp16_packets", vlp_packets}, {"vlp16_bad", vlp_bad},
                     {"position_packets", position_packets}, {"wall_seconds", wall},
                     {"profiles_per_s", wall > 0 ? static_cast<double>(pl.profiles) / wall : 0.0}};
  } else if (src.rfind("udp://", 0) == 0) {
    const dr::UdpReceiverConfig rc = receiver_config(a, src.substr(6));
    auto rx = dr::UdpReceiver::open(rc, &err);
    if (!rx) die(err, 1);
    std::size_t slots = 1;
    while (slots < static_cast<std::size_t>(num(a, "--ring", 4096))) slots <<= 1;
    dr::ScanlineRing ring(slots, static_cast<std::size_t>(num(a, "--ring-points", 2048)));
    struct RxCtx {
      dr::ScanlineRing* ring;
      std::uint64_t ring_full = 0;
    } rxc{&ring};
    pr::Reassembler* re = pr::Reassembler::create(
        rcfg, ss::align_up(rmem.data(), 16), rmem.size() - 16,
        [](void* c, const ss::Scanline& l) {
          auto* x = static_cast<RxCtx*>(c);
          if (!x->ring->try_push(l)) ++x->ring_full;
        },
        &rxc);
    pr::Ingest ingest(re, scanner);
    const double seconds = num(a, "--seconds", 0), idle_ms = num(a, "--idle-ms", 0);
    std::atomic<bool> rx_done{false};
    struct rusage ru0 {};
    std::uint64_t rx_cpu_ns = 0;
    std::thread rx_thread([&] {
      getrusage(RUSAGE_THREAD, &ru0);
      const std::uint64_t t0 = mono_ns();
      std::uint64_t last = t0;
      while (!g_stop) {
        const int got = rx->poll(20, [](void* c, std::uint32_t ip, std::uint16_t port, const std::uint8_t* d, std::size_t len,
                                        std::uint64_t rx_ns) { static_cast<pr::Ingest*>(c)->datagram(ip, port, d, len, rx_ns); },
                                 &ingest, &err);
        if (got < 0) break;
        const std::uint64_t now = mono_ns();
        timespec rt{};
        clock_gettime(CLOCK_REALTIME, &rt);
        ingest.tick(static_cast<std::uint64_t>(rt.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(rt.tv_nsec));
        if (got > 0) last = now;
        if (seconds > 0 && static_cast<double>(now - t0) >= seconds * 1e9) break;
        if (idle_ms > 0 && ingest.stats().datagrams > 0 && static_cast<double>(now - last) >= idle_ms * 1e6) break;
      }
      ingest.flush();
      struct rusage ru1 {};
      getrusage(RUSAGE_THREAD, &ru1);
      rx_cpu_ns = static_cast<std::uint64_t>((ru1.ru_utime.tv_sec - ru0.ru_utime.tv_sec + ru1.ru_stime.tv_sec - ru0.ru_stime.tv_sec) * 1000000000ll +
                                             (ru1.ru_utime.tv_usec - ru0.ru_utime.tv_usec + ru1.ru_stime.tv_usec - ru0.ru_stime.tv_usec) * 1000ll);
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
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    rx_thread.join();
    const double pts = static_cast<double>(ingest.reassembly().points_delivered);
    extra = driver_json(ingest.stats(), ingest.reassembly());
    extra["udp"] = {{"calls", rx->stats().calls}, {"datagrams", rx->stats().datagrams}, {"truncated", rx->stats().truncated},
                    {"kernel_drops", rx->stats().kernel_drops}, {"rcvbuf_granted", rx->stats().rcvbuf_granted},
                    {"ring_full", rxc.ring_full},
                    {"receive_cpu_ns_per_mpt", pts > 0 ? static_cast<double>(rx_cpu_ns) / (pts / 1e6) : 0.0}};
  } else {
    die("--source: '" + src + "' is not udp://ADDR:PORT, pcap:FILE or file:CLOUD");
  }
  {
    const auto t0 = Clock::now();
    (void)pl.stage->flush();
    pl.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    pl.drain();
  }
  if (enc) {
    enc->flush();
    for (int i = 0; i < 2000 && sink->queued() != 0; ++i) {  // drain, at most about 2 s
      sink->pump(mono_ns());
      if (sink->queued()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const auto& ss_ = sink->stats();
    const auto& es = enc->stats();
    std::sort(pl.latency_us.begin(), pl.latency_us.end());
    auto q = [&](double f) {
      return pl.latency_us.empty() ? 0.0 : pl.latency_us[static_cast<std::size_t>(f * static_cast<double>(pl.latency_us.size() - 1))];
    };
    extra["sink"] = {{"frames", ss_.frames_sent}, {"bytes", ss_.bytes_sent}, {"points", es.points},
                     {"bytes_per_point", es.points ? static_cast<double>(es.bytes) / static_cast<double>(es.points) : 0.0},
                     {"dropped", ss_.dropped}, {"retried", ss_.retried}, {"queue_peak", ss_.queue_peak},
                     {"left_in_queue", sink->queued()}, {"budget_bytes_per_s", sink->limiter().budget()},
                     {"peak_bytes_in_1s", sink->limiter().peak_window_bytes()}, {"authenticated", key != nullptr},
                     {"latency_us", {{"p50", q(0.5)}, {"p99", q(0.99)}, {"max", q(1.0)}}}};
  }
  if (pl.failed) die(pl.err, 1);
  if (pl.writer && !pl.writer->close(&err)) die(err, 1);
  if (!pl.stage->stats().balanced()) die("internal error: the counters do not add up", 3);
  if (a.has("--stats")) print_stats_json(stdout, pl.stage->stats(), pl.stage->derived(), cfg, pl.seconds, pl.stage->state_bytes(), extra);
  return 0;
}

// ------------------------------------------------------------------------------------------------
// bench-link: the simulated scan through the pipeline, the encoder and a modelled serial link of
// a given budget, in scan time. What the robot would receive, and how much of the weld zone.

namespace {
struct LinkRun {
  double budget_Bps = 0;        // wire bytes per second; 0: unconstrained
  unsigned tx_dl = 8;           // CAN frame size; 0: UDP (wire bytes = frame + 28 + 14 + 4 + 20)
  std::size_t frame_bytes = 1024;
  double profile_rate = 1000;
  ss::SimConfig sc;

  struct Result {
    std::uint64_t points_in = 0, kept = 0, delivered = 0, weld_in = 0, weld_delivered = 0, frames = 0, dropped = 0;
    double wire_bytes = 0, duration_s = 0, peak_1s = 0;
  };

  Result go() {
    Result res;
    struct Ctx {
      LinkRun* run;
      Result* res;
      pr::frame::Encoder enc;
      pr::LinkController ctl{0};
      std::vector<std::uint8_t> labels;  // of points handed to the encoder, in order
      std::size_t label_head = 0;
      struct Q {
        double wire;
        std::size_t points, weld;
      };
      std::vector<Q> queue;
      std::size_t qhead = 0;
      double t_free = 0, queued_wire = 0;
      dr::WindowLimiter limiter;
      std::uint64_t line_ts = 0;
    };
    Ctx ctx{this, &res, pr::frame::Encoder{}, pr::LinkController(0), {}, 0, {}, 0, 0, 0, dr::WindowLimiter(budget_Bps), 0};
    // The controller sees payload bytes; the link is counted in wire bytes (ISO-TP framing, CAN
    // bits): its budget is the payload share of the wire.
    const double payload_share = tx_dl ? 1024.0 / pr::isotp_wire_bytes(1024, tx_dl) : 1400.0 / 1466.0;
    ctx.ctl = pr::LinkController(budget_Bps * payload_share);
    pr::frame::EncoderConfig ec;
    ec.max_frame_bytes = frame_bytes;
    if (!ctx.enc.init(ec, [](void* c, const std::uint8_t* f, std::size_t n) {
          auto* x = static_cast<Ctx*>(c);
          pr::frame::FrameHeader h;
          (void)pr::frame::peek(f, n, &h);
          std::size_t weld = 0;
          for (std::size_t i = 0; i < h.points; ++i) weld += x->labels[x->label_head++] == 3;
          const double wire = x->run->tx_dl ? pr::isotp_wire_bytes(n, x->run->tx_dl) : static_cast<double>(n + 66);
          x->ctl.output(n, h.points);
          if (x->queue.size() - x->qhead >= 64) {  // bounded queue: the oldest frame goes
            x->queued_wire -= x->queue[x->qhead].wire;
            ++x->qhead;
            ++x->res->dropped;
          }
          x->queue.push_back({wire, h.points, weld});
          x->queued_wire += wire;
          ++x->res->frames;
        }, &ctx))
      die("bad frame size");
    std::string err;
    ss::Config lcfg;
    if (budget_Bps > 0) {  // as run --budget-bps does
      lcfg.flat_share = kLinkFlatShare;
      lcfg.cell_floor = false;
    }
    auto harness = ss::Harness::make(
        lcfg, ss::Budget{}, &err,
        [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
          auto* x = static_cast<Ctx*>(c);
          x->res->kept += n;
          for (std::size_t i = 0; i < n; ++i) x->labels.push_back(static_cast<std::uint8_t>(ss::sim_label(p[i].tag)));
          x->enc.add_cell(p, n, cell.cls, x->line_ts, 0);
        },
        &ctx);
    if (!harness) die(err);
    ss::Simplifier* s = &harness->stage();
    // The link as the sink drives it: a frame goes when the last second's bytes plus its own stay
    // within the budget (the one-second window of drivers/frame_sink.hpp).
    auto pump = [&](double t) {
      while (ctx.qhead < ctx.queue.size()) {
        const auto& q = ctx.queue[ctx.qhead];
        const auto now = static_cast<std::uint64_t>(t * 1e9);
        if (budget_Bps > 0 && !ctx.limiter.allows(now, static_cast<std::size_t>(q.wire + 0.5))) break;
        ctx.limiter.sent(now, static_cast<std::size_t>(q.wire + 0.5));
        ctx.t_free = t + (budget_Bps > 0 ? q.wire / budget_Bps : 0.0);  // when its last bit is on the wire
        res.wire_bytes += q.wire;
        res.delivered += q.points;
        res.weld_delivered += q.weld;
        ctx.queued_wire -= q.wire;
        ++ctx.qhead;
      }
    };
    ss::ProfileSim sim(sc);
    std::vector<ss::Point> buf(sim.max_points());
    ss::Scanline l;
    std::size_t step = 0;
    double t = 0;
    while (sim.next(buf.data(), &l)) {
      step = l.header.sequence / sc.sensors;
      t = static_cast<double>(step) / profile_rate;
      l.header.timestamp_ns = static_cast<std::uint64_t>(t * 1e9);
      ctx.line_ts = l.header.timestamp_ns;
      for (std::size_t i = 0; i < l.count; ++i) res.weld_in += ss::sim_label(buf[i].tag) == ss::SimLabel::kWeld;
      res.points_in += l.count;
      if (budget_Bps > 0) {
        ctx.ctl.input(l.count, l.header.timestamp_ns);
        ctx.ctl.backlog(static_cast<std::size_t>(ctx.queued_wire));
        s->set_target_keep(ctx.ctl.target());
      }
      (void)s->push(l);
      pump(t);
    }
    (void)s->flush();
    ctx.enc.flush();
    double t_end = t + 1.0 / profile_rate;
    pump(t_end);
    while (ctx.qhead < ctx.queue.size()) {  // the link drains what is queued, a millisecond at a time
      t_end += 0.001;
      pump(t_end);
    }
    res.duration_s = std::max(t_end, ctx.t_free);
    res.peak_1s = static_cast<double>(ctx.limiter.peak_window_bytes());
    return res;
  }
};
}  // namespace

int cmd_bench_link(const Args& a) {
  check_known(a, {SIM_OPTIONS, "--budget-bps", "--link", "--profile-rate", "--frame-bytes"});
  LinkRun lr;
  lr.sc = sim_config(a);
  const std::string link = a.get("--link", "can");
  lr.tx_dl = link == "can" ? 8u : link == "canfd" ? 64u : link == "udp" ? 0u : 1000u;
  if (lr.tx_dl == 1000u) die("--link: '" + link + "' is not can, canfd or udp");
  lr.profile_rate = num(a, "--profile-rate", 1000);
  lr.frame_bytes = static_cast<std::size_t>(num(a, "--frame-bytes", link == "udp" ? 1400 : 1024));
  const double bps = num(a, "--budget-bps", 500000);
  auto show = [&](const char* name, const LinkRun::Result& r) {
    std::printf("{\"run\":\"%s\",\"link\":\"%s\",\"budget_bps\":%.0f,\"profile_rate_hz\":%.0f,\"scan_seconds\":%.3f,"
                "\"points_in\":%llu,\"kept\":%llu,\"delivered\":%llu,\"frames\":%llu,\"dropped_frames\":%llu,"
                "\"weld_retention\":%.5f,\"wire_bps\":%.0f,\"peak_bps_in_1s\":%.0f}\n",
                name, link.c_str(), lr.budget_Bps * 8, lr.profile_rate, r.duration_s, (unsigned long long)r.points_in,
                (unsigned long long)r.kept, (unsigned long long)r.delivered, (unsigned long long)r.frames,
                (unsigned long long)r.dropped, r.weld_in ? static_cast<double>(r.weld_delivered) / static_cast<double>(r.weld_in) : 0.0,
                r.duration_s > 0 ? r.wire_bytes * 8 / r.duration_s : 0.0, r.peak_1s * 8);
  };
  lr.budget_Bps = 0;
  show("unconstrained", lr.go());
  lr.budget_Bps = bps / 8.0;
  show("budget", lr.go());
  return 0;
}

// ------------------------------------------------------------------------------------------------
// receive: the robot side.

int cmd_receive(const Args& a) {
  check_known(a, {"--source", "--out", "--key", "--stats", "--seconds", "--idle-ms", "--rcvbuf", "--quiet"});
  const std::string spec = strip(a.get("--source"), "udp://");
  std::string iface;
  pr::isotp::Config icfg;
  const bool is_can = can_spec(a.get("--source"), &iface, &icfg);
  if (spec.empty() && !is_can) die("receive needs --source udp://ADDR:PORT or can:IFACE[,fd]");
  std::string err;
  std::unique_ptr<dr::Key> key;
  if (a.has("--key")) {
    key = dr::Key::load(a.get("--key"), &err);
    if (!key) die(err, 1);
  }
  std::unique_ptr<dr::UdpReceiver> rx;
  std::unique_ptr<dr::IsoTpMessageReceiver> can_rx;
  if (is_can) {
    std::swap(icfg.tx_id, icfg.rx_id);  // we take the data frames and answer with flow control
  } else {
    dr::UdpReceiverConfig rc = receiver_config(a, spec);
    rx = dr::UdpReceiver::open(rc, &err);
    if (!rx) die(err, 1);
  }
  struct Ctx {
    std::unique_ptr<ss::io::CloudWriter> w;
    std::vector<std::uint8_t> cls;
    pr::frame::Receiver fr;
    std::uint16_t seen_key_check = 0;
    bool failed = false;
    std::string err;
  } ctx;
  if (a.has("--out")) {
    ctx.w = ss::io::CloudWriter::create(a.get("--out"), {}, &err);
    if (!ctx.w) die(err, 1);
  }
  ctx.fr.init(key ? &key->mac() : nullptr,
              [](void* c, const pr::frame::FrameHeader&, const ss::Point* p, std::size_t n, ss::PointClass k) {
                auto* x = static_cast<Ctx*>(c);
                if (!x->w || x->failed) return;
                x->cls.assign(n, static_cast<std::uint8_t>(k));
                if (!x->w->write(p, x->cls.data(), nullptr, n, &x->err)) x->failed = true;
              },
              &ctx);
  catch_signals();
  const double seconds = num(a, "--seconds", 0), idle_ms = num(a, "--idle-ms", 0);
  const std::uint64_t t0 = mono_ns();
  std::uint64_t last = t0, datagrams = 0;
  auto on_frame = [](void* c, const std::uint8_t* d, std::size_t len) {
    auto* x = static_cast<Ctx*>(c);
    pr::frame::FrameHeader h;
    if (pr::frame::peek(d, len, &h) == pr::frame::Result::kOk) x->seen_key_check = h.key_check;
    (void)x->fr.receive(d, len);
  };
  if (is_can) {
    auto sock = dr::CanSocket::open(iface, icfg.fd, &err);
    if (!sock) die("--source " + a.get("--source") + ": " + err, 1);
    can_rx = std::make_unique<dr::IsoTpMessageReceiver>(std::move(sock), icfg, 1 << 20, on_frame, &ctx);
  }
  while (!g_stop) {
    const int got = is_can ? can_rx->poll(20)
                           : rx->poll(20, [](void* c, std::uint32_t, std::uint16_t, const std::uint8_t* d, std::size_t len,
                                             std::uint64_t) {
                               auto* x = static_cast<Ctx*>(c);
                               pr::frame::FrameHeader h;
                               if (pr::frame::peek(d, len, &h) == pr::frame::Result::kOk) x->seen_key_check = h.key_check;
                               (void)x->fr.receive(d, len);
                             }, &ctx, &err);
    if (got < 0) die(err, 1);
    const std::uint64_t now = mono_ns();
    if (got > 0) {
      last = now;
      datagrams += static_cast<std::uint64_t>(got);
    }
    if (seconds > 0 && static_cast<double>(now - t0) >= seconds * 1e9) break;
    if (idle_ms > 0 && datagrams > 0 && static_cast<double>(now - last) >= idle_ms * 1e6) break;
  }
  if (ctx.failed) die(ctx.err, 1);
  if (ctx.w && !ctx.w->close(&err)) die(err, 1);
  const auto& s = ctx.fr.stats();
  if (a.has("--stats"))
    std::printf("{\"frames\":%llu,\"accepted\":%llu,\"points\":%llu,\"bad_crc\":%llu,\"bad_format\":%llu,\"too_short\":%llu,"
                "\"bad_magic\":%llu,\"bad_version\":%llu,\"forged\":%llu,\"replayed\":%llu,\"key_mismatch\":%llu,"
                "\"not_authenticated\":%llu,\"lost\":%llu,\"kernel_drops\":%llu}\n",
                (unsigned long long)s.frames, (unsigned long long)s.accepted, (unsigned long long)s.points,
                (unsigned long long)s.bad_crc, (unsigned long long)s.bad_format, (unsigned long long)s.too_short,
                (unsigned long long)s.bad_magic, (unsigned long long)s.bad_version, (unsigned long long)s.forged,
                (unsigned long long)s.replayed, (unsigned long long)s.key_mismatch, (unsigned long long)s.unexpected_auth,
                (unsigned long long)s.lost, (unsigned long long)(rx ? rx->stats().kernel_drops : 0));
  if (s.frames > 0 && s.key_mismatch == s.frames) {
    char b[200];
    if (key)
      std::snprintf(b, sizeof b, "every frame was authenticated with another key (key check %04x, ours %04x): check --key",
                    ctx.seen_key_check, key->mac().key_check);
    else
      std::snprintf(b, sizeof b, "the frames are authenticated (key check %04x): give the link's key with --key", ctx.seen_key_check);
    die(b, 1);
  }
  if (s.frames > 0 && s.unexpected_auth == s.frames) die("the frames are not authenticated, but --key was given", 1);
  return 0;
}

int cmd_keygen(const Args& a) {
  check_known(a, {});
  if (a.pos.size() != 1) die("keygen needs FILE");
  std::string err;
  if (!dr::Key::generate(a.pos[0], &err)) die(err, 1);
  std::fprintf(stderr, "seamstream: wrote a 32-byte key to %s (keep it secret; give the same file to both ends)\n", a.pos[0].c_str());
  return 0;
}

}  // namespace cli
