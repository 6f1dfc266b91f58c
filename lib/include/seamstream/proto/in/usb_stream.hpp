// The USB profiler's byte stream (docs/usb_protocol.md): SSPF profile datagrams framed as records
// for a bulk endpoint, several to a transfer, each with its trigger and encoder counts. Pure code:
// the device side encodes (firmware, the emulator), the host side deframes and resynchronises.
//
//   offset  size  field
//   0       4     magic "SSUB" (0x53 0x53 0x55 0x42)
//   4       2     payload length (<= kMaxPayload)
//   6       2     flags (bit 0: the payload is an SSPF datagram; others 0)
//   8       4     record sequence (+1 a record, wraps)
//   12      4     trigger count (the profile's trigger, from the device)
//   16      4     encoder count (signed)
//   20      len   payload
//   20+len  4     CRC-32C over bytes [0, 20 + len)
// Little endian. A receiver that loses bytes (a lost or truncated transfer) finds the next record by
// its magic, and only a record whose length and CRC check out is delivered.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/proto/in/profile.hpp"

namespace seamstream::proto::usb {

inline constexpr std::uint8_t kMagic[4] = {0x53, 0x53, 0x55, 0x42};
inline constexpr std::size_t kHeader = 20, kTrailer = 4;
inline constexpr std::size_t kMaxPayload = kMaxDatagram;  ///< one SSPF datagram
inline constexpr std::size_t kMaxRecord = kHeader + kMaxPayload + kTrailer;
inline constexpr std::uint16_t kFlagSspf = 1u << 0;

struct RecordHeader {
  std::uint32_t sequence = 0;
  std::uint32_t trigger = 0;
  std::int32_t encoder = 0;
  std::uint16_t flags = kFlagSspf;
};

/// Encodes one record around payload[0, len) into out (cap bytes). Returns its length (24 + len),
/// or 0 when len > kMaxPayload or cap is too small. O(len).
std::size_t encode_record(const RecordHeader& h, const std::uint8_t* payload, std::size_t len, std::uint8_t* out,
                          std::size_t cap) noexcept;

struct DeframerStats {
  std::uint64_t records = 0;        ///< delivered (length and CRC good)
  std::uint64_t bytes = 0;          ///< pushed in
  std::uint64_t bytes_skipped = 0;  ///< not part of any good record (garbage, the rest of a broken one)
  std::uint64_t resyncs = 0;        ///< times the stream was lost and searched for the next magic
  std::uint64_t crc_errors = 0;     ///< a header that looked right, a CRC that did not
  std::uint64_t bad_length = 0;     ///< a header claiming more than kMaxPayload
  std::uint64_t records_lost = 0;   ///< gaps in the record sequence
};

/// Host side: bytes in any slicing (transfers of any size, cut anywhere), records out. Holds at
/// most one record's bytes; nothing allocates.
class Deframer {
 public:
  using RecordFn = void (*)(void* ctx, const RecordHeader& h, const std::uint8_t* payload, std::size_t len);
  Deframer(RecordFn fn, void* ctx) noexcept : fn_(fn), ctx_(ctx) {}
  /// The next bytes of the stream. O(n) (each byte copied once into the record buffer).
  void push(const std::uint8_t* d, std::size_t n) noexcept;
  /// The stream broke (the device went away): what is held is dropped and counted as skipped.
  void reset() noexcept;
  const DeframerStats& stats() const noexcept { return st_; }

 private:
  void drop_to_next_magic(std::size_t from) noexcept;
  RecordFn fn_;
  void* ctx_;
  std::uint8_t buf_[kMaxRecord] = {};
  std::size_t have_ = 0, need_ = 4;
  bool synced_ = true, have_seq_ = false;
  std::uint32_t last_seq_ = 0;
  DeframerStats st_{};
};

}  // namespace seamstream::proto::usb
