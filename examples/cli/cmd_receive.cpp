// seamstream receive: the robot side (frames checked, authenticated, decoded).
#include "net_common.hpp"

namespace cli {

namespace {
// The receiver's counters as one JSON object on stdout.
void print_receive_stats(const pr::frame::ReceiverStats& s, std::uint64_t kernel_drops) {
  const nlohmann::json j = {{"frames", s.frames}, {"accepted", s.accepted}, {"points", s.points},
                            {"bad_crc", s.bad_crc}, {"bad_format", s.bad_format}, {"too_short", s.too_short},
                            {"bad_magic", s.bad_magic}, {"bad_version", s.bad_version}, {"forged", s.forged},
                            {"replayed", s.replayed}, {"key_mismatch", s.key_mismatch},
                            {"not_authenticated", s.unexpected_auth}, {"lost", s.lost}, {"kernel_drops", kernel_drops}};
  std::printf("%s\n", j.dump().c_str());
}

struct ReceiveOptions {
  ListenOptions listen;
  std::string out, key;
  bool stats = false;
};

int receive(const ReceiveOptions& o) {
  const std::string spec = strip(o.listen.source, "udp://");
  std::string iface;
  pr::isotp::Config icfg;
  const bool is_can = can_spec(o.listen.source, &iface, &icfg);
  if (spec.empty() && !is_can) die("receive needs --source udp://ADDR:PORT or can:IFACE[,fd]");
  std::string err;
  std::unique_ptr<dr::Key> key;
  if (!o.key.empty()) {
    key = dr::Key::load(o.key, &err);
    if (!key) die(err, 1);
  }
  std::unique_ptr<dr::UdpReceiver> rx;
  std::unique_ptr<dr::IsoTpMessageReceiver> can_rx;
  if (is_can) {
    std::swap(icfg.tx_id, icfg.rx_id);  // we take the data frames and answer with flow control
  } else {
    dr::UdpReceiverConfig rc = receiver_config(o.listen, spec);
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
  if (!o.out.empty()) {
    ctx.w = ss::io::CloudWriter::create(o.out, {}, &err);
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
  const double seconds = o.listen.seconds, idle_ms = o.listen.idle_ms;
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
    if (!sock) die("--source " + o.listen.source + ": " + err, 1);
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
  if (o.stats) print_receive_stats(s, rx ? rx->stats().kernel_drops : 0);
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
}  // namespace

Command add_receive(CLI::App& app) {
  auto o = std::make_shared<ReceiveOptions>();
  CLI::App* c = app.add_subcommand("receive", "the robot side: frames checked, authenticated, decoded");
  add_listen_options(c, &o->listen, "udp://ADDR:PORT or can:IFACE[,fd] to receive on");
  c->add_option("--key", o->key, "the link's pre-shared key file (seamstream keygen)");
  c->add_option("--out", o->out, "the received cloud (.ply or .pcd)");
  c->add_flag("--stats", o->stats, "the receiver's counters as JSON on stdout");
  return {c, [o] { return receive(*o); }};
}

}  // namespace cli
