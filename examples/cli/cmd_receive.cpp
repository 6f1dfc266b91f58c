// seamstream receive: the robot side (frames checked, authenticated, decoded).
#include "net_common.hpp"
#include "seam_common.hpp"

namespace cli {

namespace {
// The receiver's counters as one JSON object on stdout.
void print_receive_stats(const pr::frame::ReceiverStats& s, std::uint64_t kernel_drops, std::uint64_t oversize) {
  const nlohmann::json j = {{"frames", s.frames}, {"accepted", s.accepted}, {"points", s.points},
                            {"bad_crc", s.bad_crc}, {"bad_format", s.bad_format}, {"too_short", s.too_short},
                            {"bad_magic", s.bad_magic}, {"bad_version", s.bad_version}, {"forged", s.forged},
                            {"replayed", s.replayed}, {"key_mismatch", s.key_mismatch},
                            {"not_authenticated", s.unexpected_auth}, {"lost", s.lost}, {"kernel_drops", kernel_drops},
                            {"oversize", oversize}, {"seam_frames", s.seam_frames}, {"seam_vertices", s.seam_vertices},
                            {"heartbeats", s.heartbeats}, {"unknown_kind", s.unknown_kind}, {"reordered", s.reordered}};
  std::printf("%s\n", j.dump().c_str());
}

struct ReceiveOptions {
  ListenOptions listen;
  std::string out, key, state, seam_out;
  bool stats = false, insecure = false;
};

// The robot side's state: the frame receiver, the output file, the persisted freshness.
struct Ctx {
  std::unique_ptr<ss::io::CloudWriter> w;
  std::FILE* seam = nullptr;  // --seam-out
  std::vector<std::uint8_t> cls;
  pr::frame::Receiver fr;
  std::uint16_t seen_key_check = 0;
  bool failed = false;
  std::string err;
  std::string state_path;           // with a key: the last accepted freshness value, on disk
  const dr::Key* key = nullptr;     // the state's MAC key
  std::uint64_t persisted = 0;
  std::uint64_t seen = 0, unsaved = 0, unsaved_since = 0;  // accepted progress not yet on disk: frames, since when

  // The replay window after a SIGKILL: at most this many accepted frames, or this long of them,
  // whichever is less, are not on disk (docs/robot_link.md).
  static constexpr std::uint64_t kSaveFrames = 100;
  static constexpr std::uint64_t kSaveNs = 500000000ull;

  static void on_points(void* c, const pr::frame::FrameHeader&, const ss::Point* p, std::size_t n, ss::PointClass k) {
    auto* x = static_cast<Ctx*>(c);
    if (!x->w || x->failed) return;
    x->cls.assign(n, static_cast<std::uint8_t>(k));
    if (!x->w->write(p, x->cls.data(), nullptr, n, &x->err)) x->failed = true;
  }
  static void on_seam(void* c, const pr::frame::FrameHeader&, const ss::seam::SeamVertex& v) {
    auto* x = static_cast<Ctx*>(c);
    if (x->seam) write_seam_row(x->seam, v);
  }
  static void on_frame(void* c, const std::uint8_t* d, std::size_t len) {
    auto* x = static_cast<Ctx*>(c);
    pr::frame::FrameHeader h;
    if (pr::frame::peek(d, len, &h) == pr::frame::Result::kOk) x->seen_key_check = h.key_check;
    (void)x->fr.receive(d, len);
    x->note_progress();
    x->persist(false);
  }
  static void on_datagram(void* c, std::uint32_t, std::uint16_t, const std::uint8_t* d, std::size_t len, std::uint64_t) {
    on_frame(c, d, len);
  }
  void note_progress() {
    const std::uint64_t fv = fr.freshness();
    if (fv == seen) return;
    seen = fv;
    if (unsaved++ == 0) unsaved_since = mono_ns();
  }
  // A new scan id is written at once (an earlier run can then never come back, whatever happens
  // next); progress within a run when kSaveFrames frames or kSaveNs of them are unsaved (checked
  // on every frame and on the listen loop's idle ticks, so a run's tail is saved without a next
  // frame), and at the end.
  void persist(bool now) {
    const std::uint64_t fv = fr.freshness();
    if (state_path.empty() || fv == persisted || failed) return;
    if (!now && (fv >> 32) == (persisted >> 32) && unsaved < kSaveFrames && mono_ns() - unsaved_since < kSaveNs) return;
    if (!dr::FreshnessFile::write(state_path, fv, &err, key)) failed = true;
    persisted = fv;
    unsaved = 0;
  }
};

// The end of a run: the file closed, the counters, and a clear error when nothing could be accepted.
int finish(const ReceiveOptions& o, Ctx& ctx, const dr::Key* key, const dr::UdpReceiver* rx) {
  std::string err;
  ctx.persist(true);
  if (ctx.failed) die(ctx.err, 1);
  if (ctx.w && !ctx.w->close(&err)) die(err, 1);
  if (ctx.seam && std::fclose(ctx.seam) != 0) die("receive: cannot write --seam-out " + o.seam_out, 1);
  const auto& s = ctx.fr.stats();
  const std::uint64_t oversize = rx ? rx->stats().truncated : 0;
  if (o.stats) print_receive_stats(s, rx ? rx->stats().kernel_drops : 0, oversize);
  if (oversize != 0)
    std::fprintf(stderr, "seamstream: warning: %llu datagrams were larger than the largest frame (%zu bytes) and dropped\n",
                 static_cast<unsigned long long>(oversize), pr::frame::kMaxFrame);
  if (s.replayed != 0)
    std::fprintf(stderr, "seamstream: warning: %llu frames were rejected as replayed (not newer than what %s accepted)\n",
                 static_cast<unsigned long long>(s.replayed), ctx.state_path.empty() ? "this run" : ctx.state_path.c_str());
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

int receive(const ReceiveOptions& o) {
  const std::string spec = strip(o.listen.source, "udp://");
  std::string iface;
  pr::isotp::Config icfg;
  const bool is_can = can_spec(o.listen.source, &iface, &icfg);
  if (spec.empty() && !is_can) die("receive needs --source udp://ADDR:PORT or can:IFACE[,fd]");
  if (o.key.empty() && !o.insecure)
    die("receive needs --key FILE (the sender's), or --insecure to accept unauthenticated frames anyone can forge");
  std::string err;
  Ctx ctx;
  const std::string state = o.key.empty() ? o.state : o.state.empty() ? dr::FreshnessFile::beside(o.key, false) : o.state;
  refuse_outputs_over_inputs("receive", {{"--key", o.key}, {"--state", state}}, {{"--out", o.out}, {"--seam-out", o.seam_out}});
  std::unique_ptr<dr::Key> key;
  if (!o.key.empty()) {
    key = dr::Key::load(o.key, &err);
    if (!key) die(err, 1);
    ctx.state_path = state;
    ctx.key = key.get();
    if (!dr::FreshnessFile::read(ctx.state_path, &ctx.persisted, &err, ctx.key)) die(err, 1);
    // Written back at once: a state that cannot be written is refused now, not at the first frame.
    if (!dr::FreshnessFile::write(ctx.state_path, ctx.persisted, &err, ctx.key)) die(err, 1);
    ctx.seen = ctx.persisted;
  }
  if (!o.out.empty()) {
    ctx.w = ss::io::CloudWriter::create(o.out, {}, &err);
    if (!ctx.w) die(err, 1);
  }
  ctx.fr.init(key ? &key->mac() : nullptr, &Ctx::on_points, &ctx);
  ctx.fr.set_freshness_floor(ctx.persisted);
  if (!o.seam_out.empty()) {
    ctx.seam = std::fopen(o.seam_out.c_str(), "w");
    if (ctx.seam == nullptr) die("receive: cannot write --seam-out " + o.seam_out, 1);
    write_seam_header(ctx.seam);
    ctx.fr.set_seam_callback(&Ctx::on_seam, &ctx);
  }
  std::unique_ptr<dr::UdpReceiver> rx;
  std::unique_ptr<dr::IsoTpMessageReceiver> can_rx;
  if (is_can) {
    std::swap(icfg.tx_id, icfg.rx_id);  // we take the data frames and answer with flow control
    auto sock = dr::CanSocket::open(iface, icfg.fd, &err);
    if (!sock) die("--source " + o.listen.source + ": " + err, 1);
    can_rx = std::make_unique<dr::IsoTpMessageReceiver>(std::move(sock), icfg, 1 << 20, &Ctx::on_frame, &ctx);
  } else {
    dr::UdpReceiverConfig rc = receiver_config(o.listen, spec);
    rc.max_datagram = pr::frame::kMaxFrame + 1;  // the largest legal frame fits; anything larger is counted
    rc.batch = 16;
    rx = dr::UdpReceiver::open(rc, &err);
    if (!rx) die(err, 1);
  }
  catch_signals();
  std::fprintf(stderr, "seamstream: receiving on %s\n", o.listen.source.c_str());
  listen_loop(o.listen, [&] {
    const int got = is_can ? can_rx->poll(20) : rx->poll(20, &Ctx::on_datagram, &ctx, &err);
    if (got < 0) die(err, 1);
    ctx.persist(false);  // the idle tick: a run's tail is saved though no frame follows
    return got;
  }, [&] { return ctx.failed; });
  return finish(o, ctx, key.get(), rx.get());
}
}  // namespace

Command add_receive(CLI::App& app) {
  auto o = std::make_shared<ReceiveOptions>();
  CLI::App* c = app.add_subcommand("receive", "the robot side: frames checked, authenticated, decoded");
  add_listen_options(c, &o->listen, "udp://ADDR:PORT or can:IFACE[,fd] to receive on");
  c->add_option("--key", o->key, "the link's pre-shared key file (seamstream keygen); needed unless --insecure");
  c->add_option("--state", o->state, "the last accepted freshness value (default KEY.rx-state beside the key)");
  c->add_flag("--insecure", o->insecure, "accept unauthenticated frames (anyone on the link can forge them)");
  c->add_option("--out", o->out, "the received cloud (.ply or .pcd)");
  c->add_option("--seam-out", o->seam_out, "FILE.csv: the received seam vertices (docs/seam.md)");
  c->add_flag("--stats", o->stats, "the receiver's counters as JSON on stdout");
  return {c, [o] { return receive(*o); }};
}

}  // namespace cli
