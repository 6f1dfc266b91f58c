// UDP: the profiler source (non-blocking socket, recvmmsg batches into a preallocated ring of
// datagram buffers, kernel timestamps, a configurable receive buffer) and a plain sender used
// by the scanner emulator. File descriptors are injectable, so tests can hand in a socketpair.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/proto/in/ingest.hpp"

struct mmsghdr;

namespace seamstream::drivers {

/// "HOST:PORT" (IPv4 dotted quad or a name) to an endpoint; false with *err set.
bool parse_endpoint(const std::string& s, proto::Endpoint* out, std::string* err);
std::string endpoint_string(const proto::Endpoint& e);

struct UdpReceiverConfig {
  proto::Endpoint bind;              ///< address and port to listen on
  int rcvbuf_bytes = 32 << 20;       ///< SO_RCVBUF asked for; over rmem_max SO_RCVBUFFORCE is tried
  std::size_t batch = 64;            ///< datagrams per recvmmsg call
  std::size_t max_datagram = 2048;   ///< larger datagrams are truncated and counted
};

struct UdpReceiverStats {
  std::uint64_t calls = 0;            ///< recvmmsg calls
  std::uint64_t datagrams = 0;
  std::uint64_t truncated = 0;        ///< larger than max_datagram (MSG_TRUNC)
  std::uint64_t kernel_drops = 0;     ///< SO_RXQ_OVFL: dropped by the kernel, receive buffer full
  int rcvbuf_granted = 0;             ///< what SO_RCVBUF reads back
  /// The fullest the receive queue was seen, bytes as the kernel charges them against
  /// rcvbuf_granted (SO_MEMINFO's rmem_alloc, datagram overhead included), sampled at each poll()
  /// that found data, before draining: a lower bound of the true peak. 0 where SO_MEMINFO is missing.
  std::uint64_t rcvbuf_peak = 0;
};

/// Called for each datagram: source (host order), payload, kernel receive time in ns (CLOCK_REALTIME).
using DatagramFn = void (*)(void* ctx, std::uint32_t src_ip, std::uint16_t src_port, const std::uint8_t* data,
                            std::size_t len, std::uint64_t rx_ns);

class UdpReceiver {
 public:
  /// Binds a non-blocking UDP socket. Null with *err set on failure.
  static std::unique_ptr<UdpReceiver> open(const UdpReceiverConfig& cfg, std::string* err);
  /// Adopts an existing socket (any datagram socket: a socketpair in tests). Takes ownership.
  static std::unique_ptr<UdpReceiver> adopt(int fd, const UdpReceiverConfig& cfg);
  ~UdpReceiver();

  /// Waits up to timeout_ms for data, then drains what is there in batches. Returns datagrams
  /// handled, or -1 with *err on a socket error. Allocates nothing.
  int poll(int timeout_ms, DatagramFn fn, void* ctx, std::string* err);
  const UdpReceiverStats& stats() const { return st_; }
  int fd() const { return fd_; }
  /// The port actually bound (when the config asked for port 0).
  std::uint16_t local_port() const;

 private:
  UdpReceiver() = default;
  void prepare();
  void sample_queue();
  int fd_ = -1;
  UdpReceiverConfig cfg_;
  UdpReceiverStats st_;
  std::vector<std::uint8_t> bufs_;
  std::vector<unsigned char> msgs_, iovs_, addrs_, ctrls_;
};

class UdpSender {
 public:
  static std::unique_ptr<UdpSender> open(const proto::Endpoint& to, std::string* err);
  static std::unique_ptr<UdpSender> adopt(int fd);
  ~UdpSender();
  /// Sends one datagram without blocking; false when the kernel refused it (counted).
  bool send(const std::uint8_t* data, std::size_t len);
  /// Collects an error the peer reported after the last send (ICMP port unreachable arrives
  /// after the datagram it answers); call at the end before reading peer_refused().
  void settle();
  std::uint64_t sent() const { return sent_; }
  std::uint64_t refused() const { return refused_; }
  /// Sends that failed with ECONNREFUSED: each means an earlier datagram reached a host where
  /// nothing listened on the port. Those datagrams are lost (UDP has no other receipt).
  std::uint64_t peer_refused() const { return peer_refused_; }
  int fd() const { return fd_; }

 private:
  UdpSender() = default;
  int fd_ = -1;
  std::uint64_t sent_ = 0, refused_ = 0, peer_refused_ = 0;
};

}  // namespace seamstream::drivers
