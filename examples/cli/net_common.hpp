// Shared by the network commands (record, sim --udp, run, receive, bench-link, keygen): the
// driver and protocol headers, monotonic time, signals, endpoint and CAN specs.
#pragma once

#include <signal.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/core/ring.hpp"
#include "seamstream/drivers/auth.hpp"
#include "seamstream/drivers/can_link.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/drivers/frame_sink.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/drivers/scanline_ring.hpp"
#include "seamstream/drivers/udp.hpp"
#include "seamstream/drivers/usb_source.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/proto/in/ingest.hpp"
#include "seamstream/proto/out/link.hpp"
#include "seamstream/proto/in/vlp16.hpp"

namespace cli {

namespace dr = seamstream::drivers;
namespace pr = seamstream::proto;

/// Under a link budget flat cells are guaranteed only this share of what the link carries: the
/// robot needs the weld zone first (bench-link shows what a CAN bus delivers).
inline constexpr float kLinkFlatShare = 0.05f;

/// Latencies in a fixed log-scale histogram (1 us to about 1000 s, 20 bins a decade): constant
/// memory however long a run lasts; a quantile is its bin's upper edge (within 12%), max exact.
class LatencyHistogram {
 public:
  void add(double us);
  double quantile(double q) const;
  double max() const { return max_; }
  std::uint64_t count() const { return n_; }

 private:
  static constexpr int kPerDecade = 20, kBins = 9 * kPerDecade + 1;
  std::uint64_t bins_[kBins] = {};
  std::uint64_t n_ = 0;
  double max_ = 0;
};

/// When each of the last kCap pushes began, by the input point count before it: which push brought
/// a cell's first point (a fixed ring: a cell born before the oldest entry gets the oldest time).
class PushTimes {
 public:
  static constexpr std::size_t kCap = 65536;
  void add(std::uint64_t points_before, std::uint64_t t_ns);
  /// The time of the last push that began at or before `points` (the cell's birth); UINT64_MAX if none.
  std::uint64_t at(std::uint64_t points) const;

 private:
  std::vector<std::pair<std::uint64_t, std::uint64_t>> mem_ = std::vector<std::pair<std::uint64_t, std::uint64_t>>(kCap);
  seamstream::Ring<std::pair<std::uint64_t, std::uint64_t>> ring_{mem_.data(), mem_.size()};
};

/// Set by SIGINT / SIGTERM once catch_signals() ran: the commands stop cleanly and write their files.
extern std::atomic<bool> g_stop;
void catch_signals();
/// CLOCK_MONOTONIC in ns.
std::uint64_t mono_ns();
/// Sleeps until the monotonic time t (ns): sleep while far, spin the last 50 us.
void wait_until(std::uint64_t t);
/// The options of a command that listens: --source, how long, the socket's receive buffer.
/// ADDR:PORT as the command line takes it: an address given (0.0.0.0 for every interface), the port
/// in parse_count's grammar (":047960", ":+47960" refused). False with *err.
bool strict_endpoint(const std::string& spec, std::string* err);

struct ListenOptions {
  std::string source;
  double seconds = 0, idle_ms = 0;
  std::uint32_t rcvbuf = 32 << 20;
};
void add_listen_options(CLI::App* app, ListenOptions* o, const char* source_help);

/// The listeners' loop: poll() until it returns < 0 (the source ended), Ctrl-C, done(), --seconds, or
/// --idle-ms without data (counted from the start: a listener never waits forever). poll(): > 0 data
/// came, 0 none yet.
template <class Poll, class Done>
void listen_loop(const ListenOptions& l, Poll poll, Done done) {
  const std::uint64_t t0 = mono_ns();
  std::uint64_t last = t0;
  while (!g_stop && !done()) {
    const int got = poll();
    if (got < 0) return;
    const std::uint64_t now = mono_ns();
    if (got > 0) last = now;
    if (l.seconds > 0 && static_cast<double>(now - t0) >= l.seconds * 1e9) return;
    if (l.idle_ms > 0 && static_cast<double>(now - last) >= l.idle_ms * 1e6) return;
  }
}
template <class Poll>
void listen_loop(const ListenOptions& l, Poll poll) {
  listen_loop(l, poll, [] { return false; });
}
/// udp://ADDR:PORT (spec without the scheme) and --rcvbuf.
dr::UdpReceiverConfig receiver_config(const ListenOptions& o, const std::string& spec);
/// "can:IFACE[,fd]" -> interface and ISO-TP config (proto::isotp::link_config: 0x6A0/0x6A1, FD 0x6A2/0x6A3).
bool can_spec(const std::string& s, std::string* iface, seamstream::proto::isotp::Config* c);
/// s without prefix, or "" when it does not start with it.
std::string strip(const std::string& s, const char* prefix);

/// "VID:PID[,serial=S]" (hex) of --source usb:; dies naming the form.
dr::UsbSourceConfig usb_config(const std::string& spec);

}  // namespace cli
