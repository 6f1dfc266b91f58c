// seamstream sim --udp HOST:PORT --rate HZ: the scanner emulator (the simulated scan as SSPF packets).
#include "net_common.hpp"

namespace cli {

namespace {
// One pass of the scan is simulated and encoded up front, so the send loop costs only a restamp
// (sequence, travel, time, CRC) and a send: the emulator keeps real profile rates.
struct Sent {
  std::size_t off, len;
  std::uint16_t sensor;
  std::uint32_t seq;
  std::int64_t travel_um;
  bool first;  // first datagram of a travel step (pacing point)
};
struct Pass {
  std::vector<std::uint8_t> bytes;
  std::vector<Sent> dgs;
  std::uint32_t per_sensor[2] = {0, 0};
};

Pass encode_pass(const ss::SimConfig& sc, pr::ProfileHeader h, std::size_t mtu) {
  Pass p;
  const std::size_t per = pr::points_per_datagram(h.encoding, h.flags, mtu - 28);
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<std::uint8_t> dg(mtu);
  ss::Scanline l;
  while (sim.next(buf.data(), &l)) {
    h.sensor_id = static_cast<std::uint16_t>(l.header.sensor_id);
    h.sequence = p.per_sensor[l.header.sensor_id & 1]++;
    h.travel_um = static_cast<std::int64_t>(std::llround(l.header.travel_mm * 1000.0));
    h.point_count = static_cast<std::uint32_t>(l.count);
    h.frag_count = static_cast<std::uint16_t>((l.count + per - 1) / per);
    for (std::uint16_t f = 0; f < h.frag_count; ++f) {
      h.frag_index = f;
      h.first_point = static_cast<std::uint32_t>(f * per);
      h.frag_points = static_cast<std::uint16_t>(std::min(per, l.count - f * per));
      const std::size_t n = pr::encode_packet(h, l.points + h.first_point, dg.data(), dg.size());
      p.dgs.push_back({p.bytes.size(), n, h.sensor_id, h.sequence, h.travel_um, l.header.sensor_id == 0 && f == 0});
      p.bytes.insert(p.bytes.end(), dg.begin(), dg.begin() + static_cast<long>(n));
    }
  }
  return p;
}
}  // namespace

int sim_udp(const SimUdpOptions& o, const ss::SimConfig& sc) {
  std::string err;
  pr::Endpoint to;
  if (!dr::parse_endpoint(o.udp, &to, &err) || to.port == 0) die("--udp: " + (err.empty() ? "port 0 is no destination" : err));
  auto tx = dr::UdpSender::open(to, &err);
  if (!tx) die(err, 1);
  const double rate = o.rate;  // profiles per second per sensor
  const std::uint32_t loops = o.loops;
  pr::ProfileHeader h;
  if (o.encoding == "int16") {
    h.encoding = pr::Encoding::kProfileInt16;
    h.scale_nm = 10000;  // 10 um a step: +-327 mm
  } else {
    h.encoding = pr::Encoding::kXyzMicrometre;
  }
  if (o.intensity) h.flags |= pr::kFlagIntensity;
  const std::size_t mtu = static_cast<std::size_t>(o.mtu);
  catch_signals();
  Pass ps = encode_pass(sc, h, mtu);
  std::vector<std::uint8_t>& pass = ps.bytes;
  const std::vector<Sent>& dgs = ps.dgs;
  const std::uint32_t* per_sensor = ps.per_sensor;
  const std::uint64_t period = rate > 0 ? static_cast<std::uint64_t>(1e9 / rate) : 0;
  const std::int64_t loop_um = static_cast<std::int64_t>((sc.length_mm + 10.0f) * 1000.0f);
  std::uint64_t due = mono_ns();
  std::uint64_t profiles = 0, steps = 0;
  const std::uint64_t t_start = mono_ns();
  for (std::uint32_t loop = 0; loop < loops && !g_stop; ++loop) {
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

}  // namespace cli
