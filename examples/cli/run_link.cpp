// The robot link of `seamstream run` (run_link.hpp).
#include "run_link.hpp"

#include <ctime>

namespace cli {

namespace {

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

}  // namespace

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
  link.own_enc = std::make_unique<pr::frame::Encoder>();
  link.enc = pl.enc = link.own_enc.get();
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
  link.ec = ec;
  pl.sink = link.sink.get();
}

void use_encoder(RobotLink& link, LivePipeline& pl, pr::frame::Encoder* enc) {
  link.enc = pl.enc = enc;
  link.own_enc.reset();
}

// End of scan on the link: the last frame out, the queue drained (at most about 2 s), its counters.
nlohmann::json close_link(RobotLink& link, LivePipeline& pl) {
  pr::frame::Encoder* enc = link.enc;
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

}  // namespace cli
