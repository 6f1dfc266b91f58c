// seamstream record --source udp://ADDR:PORT --out FILE.pcap: datagrams into a classic pcap file.
#include "net_common.hpp"

namespace cli {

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

}  // namespace cli
