#include "seamstream/proto/in/ingest.hpp"

namespace seamstream::proto {

void Ingest::datagram(std::uint32_t src_ip, std::uint16_t src_port, const std::uint8_t* data, std::size_t len,
                      std::uint64_t now_ns) noexcept {
  ++st_.datagrams;
  st_.bytes += len;
  if (!scanner_.matches(src_ip, src_port)) {
    ++st_.stray;
    return;
  }
  PacketView v;
  switch (parse_packet(data, len, &v)) {
    case ParseResult::kOk:
      ++st_.accepted;
      reasm_->feed(v, now_ns);
      return;
    case ParseResult::kTooShort: ++st_.too_short; return;
    case ParseResult::kBadMagic: ++st_.bad_magic; return;
    case ParseResult::kBadVersion: ++st_.bad_version; return;
    case ParseResult::kBadCrc: ++st_.bad_crc; return;
    case ParseResult::kBadEncoding: ++st_.bad_encoding; return;
    case ParseResult::kBadCount: ++st_.bad_count; return;
    case ParseResult::kBadLength: ++st_.bad_length; return;
  }
}

}  // namespace seamstream::proto
