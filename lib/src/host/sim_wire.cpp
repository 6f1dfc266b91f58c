// The simulated scan as datagrams. See sim_wire.hpp.
#include "seamstream/host/sim_wire.hpp"

#include <algorithm>
#include <cmath>

namespace seamstream {

SimWire sim_datagrams(const SimConfig& sc, proto::ProfileHeader h, std::size_t max_datagram) {
  SimWire p;
  const std::size_t per = proto::points_per_datagram(h.encoding, h.flags, max_datagram);
  ProfileSim sim(sc);
  std::vector<Point> buf(sim.max_points());
  std::vector<std::uint8_t> dg(max_datagram);
  Scanline l;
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
      const std::size_t n = proto::encode_packet(h, l.points + h.first_point, dg.data(), dg.size());
      p.dgs.push_back({p.bytes.size(), n, h.sensor_id, h.sequence, h.travel_um, l.header.sensor_id == 0 && f == 0});
      p.bytes.insert(p.bytes.end(), dg.begin(), dg.begin() + static_cast<long>(n));
    }
  }
  return p;
}

}  // namespace seamstream
