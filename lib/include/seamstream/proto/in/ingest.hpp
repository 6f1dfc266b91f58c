// The receive path shared by the live UDP socket and the pcap replay: source filter, datagram
// validation with a counter per failure, and reassembly. Pure code, no OS calls.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/proto/in/profile.hpp"
#include "seamstream/proto/in/reassembler.hpp"

namespace seamstream::proto {

struct IngestStats {
  std::uint64_t datagrams = 0;   ///< every datagram offered
  std::uint64_t bytes = 0;
  std::uint64_t stray = 0;       ///< from another source than the configured scanner
  std::uint64_t too_short = 0, bad_magic = 0, bad_version = 0, bad_crc = 0, bad_encoding = 0, bad_count = 0,
                bad_length = 0;
  std::uint64_t accepted = 0;    ///< valid datagrams handed to the reassembler
  std::uint64_t rejected() const {
    return too_short + bad_magic + bad_version + bad_crc + bad_encoding + bad_count + bad_length;
  }
};

/// A source address: IPv4 in host order and UDP port; 0 means any.
struct Endpoint {
  std::uint32_t ip = 0;
  std::uint16_t port = 0;
  bool matches(std::uint32_t a, std::uint16_t p) const { return (ip == 0 || ip == a) && (port == 0 || port == p); }
};

class Ingest {
 public:
  /// `reasm` must outlive the Ingest. `scanner` filters by source (0 fields: any).
  Ingest(Reassembler* reasm, Endpoint scanner) noexcept : reasm_(reasm), scanner_(scanner) {}

  /// One received datagram. O(len).
  void datagram(std::uint32_t src_ip, std::uint16_t src_port, const std::uint8_t* data, std::size_t len,
                std::uint64_t now_ns) noexcept;
  /// Time passes (timeouts of incomplete profiles).
  void tick(std::uint64_t now_ns) noexcept { reasm_->expire(now_ns); }
  void flush() noexcept { reasm_->flush(); }

  const IngestStats& stats() const noexcept { return st_; }
  const ReassemblyStats& reassembly() const noexcept { return reasm_->stats(); }

 private:
  Reassembler* reasm_;
  Endpoint scanner_;
  IngestStats st_;
};

}  // namespace seamstream::proto
