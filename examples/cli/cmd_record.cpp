// seamstream record --source udp://ADDR:PORT --out FILE.pcap: datagrams into a classic pcap file.
#include "net_common.hpp"

namespace cli {

namespace {
struct RecordOptions {
  ListenOptions listen;
  std::string out;
  std::uint64_t count = 0;
};

int record(const RecordOptions& o) {
  const std::string spec = strip(o.listen.source, "udp://");
  if (spec.empty()) die("record needs --source udp://ADDR:PORT");
  const dr::UdpReceiverConfig rc = receiver_config(o.listen, spec);
  std::string err;
  auto rx = dr::UdpReceiver::open(rc, &err);
  if (!rx) die(err, 1);
  auto w = dr::PcapWriter::create(o.out, &err);
  if (!w) die(err, 1);
  catch_signals();
  const double seconds = o.listen.seconds, idle_ms = o.listen.idle_ms;
  const std::uint64_t count = o.count;
  struct Ctx {
    dr::PcapWriter* w;
    pr::Endpoint local;
    std::uint64_t n = 0;
    bool failed = false;
  } ctx{w.get(), rc.bind};
  ctx.local.port = rx->local_port();
  if (ctx.local.ip == 0) ctx.local.ip = 0x7F000001;  // an unspecified bind address is recorded as loopback
  const std::uint64_t t0 = mono_ns();
  std::uint64_t last = t0;
  std::fprintf(stderr, "seamstream: receiving on udp://%s, recording to %s (receive buffer %d bytes)\n", dr::endpoint_string(ctx.local).c_str(),
               o.out.c_str(), rx->stats().rcvbuf_granted);
  while (!g_stop && !ctx.failed) {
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
      if (x->failed || !x->w->write(dg)) {
        x->failed = true;
        return;
      }
      ++x->n;
    }, &ctx, &err);
    if (got < 0) die(err, 1);
    const std::uint64_t now = mono_ns();
    if (got > 0) last = now;
    if (count > 0 && ctx.n >= count) break;
    if (seconds > 0 && static_cast<double>(now - t0) >= seconds * 1e9) break;
    if (idle_ms > 0 && static_cast<double>(now - last) >= idle_ms * 1e6) break;  // counted from the start
  }
  if (!w->close(&err))
    die(err + " (" + std::to_string(ctx.n) + " datagrams were written before; the file ends there or earlier)", 1);
  std::fprintf(stderr, "seamstream: recorded %llu datagrams (%llu truncated, %llu dropped by the kernel)\n",
               static_cast<unsigned long long>(ctx.n), static_cast<unsigned long long>(rx->stats().truncated),
               static_cast<unsigned long long>(rx->stats().kernel_drops));
  return 0;
}
}  // namespace

Command add_record(CLI::App& app) {
  auto o = std::make_shared<RecordOptions>();
  CLI::App* c = app.add_subcommand("record", "record datagrams into a classic pcap file");
  add_listen_options(c, &o->listen, "udp://ADDR:PORT to listen on");
  c->add_option("--out", o->out, "the pcap file")->required();
  c->add_option("--count", o->count, "stop after N datagrams; 0: no limit")->check(zero_or_within(1, 1e15, true))
      ->capture_default_str();
  return {c, [o] { return record(*o); }};
}

}  // namespace cli
