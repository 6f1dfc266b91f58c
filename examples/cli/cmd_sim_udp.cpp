// seamstream sim --udp HOST:PORT --rate HZ: the scanner emulator (the simulated scan as SSPF packets).
#include "net_common.hpp"
#include "seamstream/host/sim_wire.hpp"

namespace cli {

// One pass of the scan is simulated and encoded up front (sim_datagrams), so the send loop costs
// only a restamp (sequence, travel, time, CRC) and a send: the emulator keeps real profile rates.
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
  ss::SimWire ps = ss::sim_datagrams(sc, h, mtu - 28);
  std::vector<std::uint8_t>& pass = ps.bytes;
  const std::vector<ss::SimDatagram>& dgs = ps.dgs;
  const std::uint32_t* per_sensor = ps.per_sensor;
  const std::uint64_t period = rate > 0 ? static_cast<std::uint64_t>(1e9 / rate) : 0;
  const std::int64_t loop_um = static_cast<std::int64_t>((sc.length_mm + 10.0f) * 1000.0f);
  std::uint64_t due = mono_ns();
  std::uint64_t profiles = 0, steps = 0;
  const std::uint64_t t_start = mono_ns();
  for (std::uint32_t loop = 0; loop < loops && !g_stop; ++loop) {
    for (const ss::SimDatagram& s : dgs) {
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
