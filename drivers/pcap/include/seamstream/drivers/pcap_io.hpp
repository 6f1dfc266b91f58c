// Captures: the classic libpcap format (Ethernet, IPv4, UDP), readable by tshark and Wireshark.
// The reader turns frames back into UDP datagrams, reassembling IPv4 fragments in fixed slots
// (or counting them where it cannot); the writer records datagrams as frames with synthetic
// Ethernet/IPv4/UDP headers, fragmenting at a given MTU.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace seamstream::drivers {

struct Datagram {
  std::uint64_t ts_ns = 0;  ///< capture time
  std::uint32_t src_ip = 0, dst_ip = 0;
  std::uint16_t src_port = 0, dst_port = 0;
  const std::uint8_t* data = nullptr;
  std::size_t len = 0;
};

struct PcapReadStats {
  std::uint64_t frames = 0;
  std::uint64_t not_ipv4 = 0;          ///< other ethertypes (ARP, IPv6, ...)
  std::uint64_t not_udp = 0;
  std::uint64_t truncated = 0;         ///< captured shorter than the packet, or headers that lie
  std::uint64_t ip_length_wrong = 0;   ///< IPv4 total length past the frame, UDP length sound: accepted
  /// IPv4 fragments: once the capture has been read to its end, every one is used, dropped or bad:
  /// ip_fragments = ip_fragments_used + ip_fragments_dropped + ip_fragments_bad.
  std::uint64_t ip_fragments = 0;
  std::uint64_t ip_reassembled = 0;        ///< datagrams rebuilt from fragments
  std::uint64_t ip_fragments_used = 0;     ///< fragments of those datagrams
  std::uint64_t ip_fragments_dropped = 0;  ///< of datagrams never completed: expired (30 s), evicted, or at the end
  std::uint64_t ip_fragments_bad = 0;      ///< against RFC 791: past 64 KiB, or not the last and not 8-byte units
  std::uint64_t datagrams = 0;         ///< UDP datagrams delivered
};

class PcapReader {
 public:
  static std::unique_ptr<PcapReader> open(const std::string& path, std::string* err);
  ~PcapReader();
  /// The next UDP datagram; false at the end of the file (or on a read error, with *err set).
  /// The data stays valid until the next call.
  bool next(Datagram* out, std::string* err);
  const PcapReadStats& stats() const { return st_; }

 private:
  PcapReader() = default;
  struct Frag;
  bool handle_ipv4(const std::uint8_t* ip, std::size_t len, std::uint64_t ts, Datagram* out);
  // handle_ipv4's fragments: one into its reassembly (true with *payload, *plen the whole datagram
  // once every byte is in), and the reassembly a fragment belongs to (a fresh one, the oldest
  // evicted when all are busy).
  bool add_fragment(const std::uint8_t* ip, std::size_t ihl, std::uint64_t ts, const std::uint8_t** payload, std::size_t* plen);
  Frag* fragment_slot(std::uint32_t src, std::uint32_t dst, std::uint16_t id, std::uint64_t ts);
  void drop_incomplete(std::uint64_t now, std::uint64_t max_age);
  void* pcap_ = nullptr;
  PcapReadStats st_;
  std::vector<std::uint8_t> whole_;
  std::vector<Frag> frags_;
};

class PcapWriter {
 public:
  static std::unique_ptr<PcapWriter> create(const std::string& path, std::string* err);
  ~PcapWriter();
  /// Writes one datagram as one frame, or as IPv4 fragments when it does not fit in `mtu`. False
  /// when the file could not take it (a full disk: error() says why); nothing more is written then.
  bool write(const Datagram& d, std::size_t mtu = 1500);
  /// Flushes and closes; false with *err when anything written was lost. Idempotent.
  bool close(std::string* err = nullptr);
  const std::string& error() const { return error_; }
  std::uint64_t frames() const { return frames_; }

 private:
  PcapWriter() = default;
  void frame(const Datagram& d, const std::uint8_t* ip_payload, std::size_t len, std::uint16_t frag_field);
  void* pcap_ = nullptr;
  void* dumper_ = nullptr;
  std::uint16_t ip_id_ = 1;
  std::uint64_t frames_ = 0;
  std::vector<std::uint8_t> buf_;
  std::string path_, error_;
};

}  // namespace seamstream::drivers
