// The simulated scan as SSPF datagrams (docs/profile_protocol.md), encoded up front: what the UDP
// scanner emulator (`sim --udp`) sends and the emulated USB profiler's records carry.
#pragma once

#include <cstdint>
#include <vector>

#include "seamstream/host/sim.hpp"
#include "seamstream/proto/in/profile.hpp"

namespace seamstream {

struct SimDatagram {
  std::size_t off, len;     ///< where it lies in SimWire::bytes
  std::uint16_t sensor;
  std::uint32_t seq;        ///< the profile's sequence number (per sensor)
  std::int64_t travel_um;
  bool first;               ///< first datagram of a travel step (the pacing point)
};

struct SimWire {
  std::vector<std::uint8_t> bytes;
  std::vector<SimDatagram> dgs;
  std::uint32_t per_sensor[2] = {0, 0};  ///< profiles of each sensor
};

/// Every profile of the scan, fragmented into datagrams of at most max_datagram bytes, with the
/// encoding and flags of h (its other fields are set per profile).
SimWire sim_datagrams(const SimConfig& sc, proto::ProfileHeader h, std::size_t max_datagram);

}  // namespace seamstream
