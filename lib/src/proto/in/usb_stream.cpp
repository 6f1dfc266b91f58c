// The USB profiler's byte stream. See usb_stream.hpp and docs/usb_protocol.md.
#include "seamstream/proto/in/usb_stream.hpp"

#include <cstring>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"

namespace seamstream::proto::usb {

using le::put16;
using le::put32;
using le::u16;
using le::u32;

std::size_t encode_record(const RecordHeader& h, const std::uint8_t* payload, std::size_t len, std::uint8_t* out,
                          std::size_t cap) noexcept {
  if (len > kMaxPayload || cap < kHeader + len + kTrailer || (payload == nullptr && len != 0)) return 0;
  std::memcpy(out, kMagic, 4);
  put16(out + 4, static_cast<std::uint16_t>(len));
  put16(out + 6, h.flags);
  put32(out + 8, h.sequence);
  put32(out + 12, h.trigger);
  put32(out + 16, static_cast<std::uint32_t>(h.encoder));
  if (len != 0) std::memcpy(out + kHeader, payload, len);
  put32(out + kHeader + len, crc32c(out, kHeader + len));
  return kHeader + len + kTrailer;
}

// Keeps buf_[from, have_) from the first place a magic could start (a whole one, or a prefix of
// one at the end); everything before it is skipped.
void Deframer::drop_to_next_magic(std::size_t from) noexcept {
  std::size_t at = from;
  for (; at < have_; ++at) {
    const std::size_t k = have_ - at < 4 ? have_ - at : 4;
    if (std::memcmp(buf_ + at, kMagic, k) == 0) break;
  }
  st_.bytes_skipped += at;
  std::memmove(buf_, buf_ + at, have_ - at);
  have_ -= at;
  need_ = 4;
}

void Deframer::push(const std::uint8_t* d, std::size_t n) noexcept {
  st_.bytes += n;
  for (;;) {
    if (have_ < need_) {
      const std::size_t take = need_ - have_ < n ? need_ - have_ : n;
      std::memcpy(buf_ + have_, d, take);
      have_ += take;
      d += take;
      n -= take;
      if (have_ < need_) return;  // all of the input is held
    }
    if (need_ == 4) {
      if (std::memcmp(buf_, kMagic, 4) != 0) {
        if (synced_) ++st_.resyncs;
        synced_ = false;
        drop_to_next_magic(1);
        continue;
      }
      need_ = kHeader;
      continue;
    }
    if (need_ == kHeader) {
      const std::size_t len = u16(buf_ + 4);
      if (len > kMaxPayload) {
        ++st_.bad_length;
        if (synced_) ++st_.resyncs;
        synced_ = false;
        drop_to_next_magic(1);
        continue;
      }
      need_ = kHeader + len + kTrailer;
      continue;
    }
    const std::size_t len = need_ - kHeader - kTrailer;
    if (crc32c(buf_, kHeader + len) != u32(buf_ + kHeader + len)) {
      ++st_.crc_errors;
      if (synced_) ++st_.resyncs;
      synced_ = false;
      drop_to_next_magic(1);
      continue;
    }
    RecordHeader h;
    h.flags = u16(buf_ + 6);
    h.sequence = u32(buf_ + 8);
    h.trigger = u32(buf_ + 12);
    h.encoder = static_cast<std::int32_t>(u32(buf_ + 16));
    if (have_seq_ && h.sequence != last_seq_ + 1) st_.records_lost += static_cast<std::uint32_t>(h.sequence - last_seq_ - 1);
    have_seq_ = true;
    last_seq_ = h.sequence;
    synced_ = true;
    ++st_.records;
    if (fn_ != nullptr) fn_(ctx_, h, buf_ + kHeader, len);
    have_ = 0;
    need_ = 4;
  }
}

void Deframer::reset() noexcept {
  st_.bytes_skipped += have_;
  have_ = 0;
  need_ = 4;
  synced_ = true;
}

}  // namespace seamstream::proto::usb
