// Reassembly of fragmented profiles in fixed memory, with loss / duplicate / reorder / late
// detection by sequence number (serial arithmetic, wrap-around included). Pure code: the UDP
// socket and the pcap replay both feed it parsed datagrams and a clock.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/proto/in/profile.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::proto {

/// ScanlineHeader::flags bit: the profile was delivered with fragments missing.
inline constexpr std::uint32_t kScanlineIncomplete = 1u << 0;

struct ReassemblyConfig {
  std::uint32_t slots = 16;              ///< profiles in flight at once
  std::uint32_t max_points = 4096;       ///< points of one profile, at most
  std::uint64_t timeout_ns = 20000000;   ///< an incomplete profile is given up after this (20 ms)
  bool deliver_incomplete = false;       ///< deliver what arrived (flagged) instead of dropping it
  std::uint32_t sensors = 4;             ///< sensor ids 0 .. sensors-1 are tracked; others are stray
};

struct ReassemblyStats {
  std::uint64_t fragments = 0;              ///< accepted fragments
  std::uint64_t fragments_duplicate = 0;    ///< a fragment already held, or of a delivered profile
  std::uint64_t fragments_inconsistent = 0; ///< header disagrees with the profile's other fragments
  std::uint64_t fragments_bad_sensor = 0;   ///< sensor id outside the tracked range
  std::uint64_t fragments_oversize = 0;     ///< profile larger than max_points
  std::uint64_t profiles_complete = 0;
  std::uint64_t profiles_incomplete_dropped = 0;
  std::uint64_t profiles_incomplete_delivered = 0;
  std::uint64_t profiles_lost = 0;          ///< sequence numbers never seen (no fragment at all)
  std::uint64_t profiles_reordered = 0;     ///< first seen after a newer profile
  std::uint64_t fragments_late = 0;         ///< of a profile older than the 64-profile window: dropped
  std::uint64_t profiles_evicted = 0;       ///< incomplete profiles pushed out by a full slot table
  std::uint64_t points_delivered = 0;
  std::uint64_t points_missing = 0;         ///< points of incomplete profiles that never arrived
};

/// Receives each reassembled profile; the points are valid during the call only.
using ProfileFn = void (*)(void* ctx, const Scanline& line);

class Reassembler {
 public:
  [[nodiscard]] static std::size_t required_bytes(const ReassemblyConfig& cfg) noexcept;
  /// Places an instance in caller memory (16-aligned, required_bytes() long); null on bad input.
  [[nodiscard]] static Reassembler* create(const ReassemblyConfig& cfg, void* arena, std::size_t bytes,
                                           ProfileFn fn, void* ctx) noexcept;

  /// One parsed datagram received at now_ns. Delivers the profile when it completes.
  /// Cost: O(fragment points) plus O(slots) to find the profile's slot.
  void feed(const PacketView& v, std::uint64_t now_ns) noexcept;
  /// Gives up (drops or delivers) profiles older than the timeout. O(slots).
  void expire(std::uint64_t now_ns) noexcept;
  /// End of stream: every held profile is given up, and unseen sequence numbers count as lost.
  void flush() noexcept;

  const ReassemblyStats& stats() const noexcept;

  Reassembler(const Reassembler&) = delete;
  Reassembler& operator=(const Reassembler&) = delete;

 private:
  Reassembler() = default;
  static std::size_t lay(void* base, const ReassemblyConfig& c, Reassembler** self) noexcept;
  struct Impl;
  Impl* impl_ = nullptr;
};

}  // namespace seamstream::proto
