// The udp:// source of `seamstream run` (run_sources.hpp).
#include "run_sources.hpp"

namespace cli {

namespace {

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
                  {"kernel_drops", rx->stats().kernel_drops}, {"rcvbuf_granted", rx->stats().rcvbuf_granted}, {"rcvbuf_peak", rx->stats().rcvbuf_peak}};
  for (const auto& [k, v] : extra["ring"].items()) extra["udp"][k] = v;  // where they have always been
  return extra;
}

}  // namespace

extern const SourceAdapter kUdpSource{"udp://", "udp://ADDR:PORT", [](const std::string& spec, const SourceContext& c) {
  return receive_live(c.o, spec, c.r, c.pl);
}};

}  // namespace cli
