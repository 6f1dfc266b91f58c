// The pcap: source of `seamstream run` (run_sources.hpp).
#include "run_sources.hpp"

namespace cli {

namespace {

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

}  // namespace

extern const SourceAdapter kPcapSource{"pcap:", "pcap:FILE", [](const std::string& spec, const SourceContext& c) {
  return replay_pcap(c.o, spec, c.r, c.pl);
}};

}  // namespace cli
