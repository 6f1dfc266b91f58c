// Helpers of the network commands. See net_common.hpp.
#include "net_common.hpp"

namespace cli {

std::atomic<bool> g_stop{false};
namespace {
void on_signal(int) { g_stop = true; }
}  // namespace
void catch_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void LatencyHistogram::add(double us) {
  const double l = us > 1.0 ? std::log10(us) * kPerDecade : 0.0;
  const int b = std::min(kBins - 1, static_cast<int>(std::ceil(l)));
  ++bins_[b];
  ++n_;
  max_ = std::max(max_, us);
}

double LatencyHistogram::quantile(double q) const {
  if (n_ == 0) return 0.0;
  const auto want = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n_)));
  std::uint64_t seen = 0;
  for (int b = 0; b < kBins; ++b) {
    seen += bins_[b];
    if (seen >= std::max<std::uint64_t>(want, 1)) return std::min(max_, std::pow(10.0, static_cast<double>(b) / kPerDecade));
  }
  return max_;
}

void PushTimes::add(std::uint64_t points_before, std::uint64_t t_ns) {
  (void)ring_.push_overwrite({points_before, t_ns});
}

std::uint64_t PushTimes::at(std::uint64_t points) const {
  if (ring_.empty()) return UINT64_MAX;
  // The entries are in increasing point order: binary search for the last one <= points.
  std::size_t lo = 0, hi = ring_.size();
  while (lo < hi) {
    const std::size_t mid = (lo + hi) / 2;
    if (ring_.at(mid).first <= points) lo = mid + 1;
    else hi = mid;
  }
  return ring_.at(lo == 0 ? 0 : lo - 1).second;
}

std::uint64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

// Sleeps until the monotonic time t (ns): sleep while far, spin the last 50 us.
void wait_until(std::uint64_t t) {
  for (;;) {
    const std::uint64_t now = mono_ns();
    if (now >= t) return;
    if (t - now > 60000) {
      const std::uint64_t d = t - now - 50000;
      timespec ts{static_cast<time_t>(d / 1000000000ull), static_cast<long>(d % 1000000000ull)};
      nanosleep(&ts, nullptr);
    }
  }
}

void add_listen_options(CLI::App* app, ListenOptions* o, const char* source_help) {
  app->add_option("--source", o->source, source_help)->required();
  app->add_option("--seconds", o->seconds, "stop after S seconds; 0: no limit")->check(zero_or_within(0.001, 1e7))
      ->capture_default_str();
  app->add_option("--idle-ms", o->idle_ms, "stop when nothing came for MS (counted from the start); 0: never")
      ->check(zero_or_within(1, 1e9))->capture_default_str();
  app->add_option("--rcvbuf", o->rcvbuf, "socket receive buffer asked for, bytes")->check(within(4096, 1 << 30, true))
      ->capture_default_str();
}

bool strict_endpoint(const std::string& spec, std::string* err) {
  const auto colon = spec.rfind(':');
  std::uint64_t port = 0;
  if (colon == std::string::npos || colon == 0) {
    *err = "'" + spec + "' is not ADDR:PORT (give the address: 0.0.0.0 listens on every interface)";
    return false;
  }
  if (!parse_count(spec.substr(colon + 1), 65535, &port)) {
    *err = "'" + spec.substr(colon + 1) + "' is not a UDP port (decimal digits, 0..65535, no sign or leading zero)";
    return false;
  }
  return true;
}

dr::UdpReceiverConfig receiver_config(const ListenOptions& o, const std::string& spec) {
  dr::UdpReceiverConfig rc;
  std::string err;
  if (!strict_endpoint(spec, &err) || !dr::parse_endpoint(spec, &rc.bind, &err)) die("--source: " + err);
  rc.rcvbuf_bytes = static_cast<int>(o.rcvbuf);
  return rc;
}

// "can:IFACE[,fd]" -> interface and ISO-TP config (proto::isotp::link_config: the DBC's ids).
bool can_spec(const std::string& s, std::string* iface, seamstream::proto::isotp::Config* c) {
  if (s.rfind("can:", 0) != 0) return false;
  std::string rest = s.substr(4);
  const auto comma = rest.find(',');
  bool fd = false;
  if (comma != std::string::npos) {
    if (rest.substr(comma + 1) != "fd") die("'" + s + "': after the interface only ',fd' (CAN FD) may follow");
    fd = true;
    rest = rest.substr(0, comma);
  }
  *c = seamstream::proto::isotp::link_config(fd);
  *iface = rest;
  return !rest.empty();
}

std::string strip(const std::string& s, const char* prefix) {
  const std::size_t n = std::strlen(prefix);
  return s.compare(0, n, prefix) == 0 ? s.substr(n) : std::string();
}

// "VID:PID[,serial=S]" in hex.
dr::UsbSourceConfig usb_config(const std::string& spec) {
  dr::UsbSourceConfig c;
  const auto comma = spec.find(',');
  const std::string ids = spec.substr(0, comma), rest = comma == std::string::npos ? "" : spec.substr(comma + 1);
  unsigned vid = 0, pid = 0;
  char tail = 0;
  if (std::sscanf(ids.c_str(), "%x:%x%c", &vid, &pid, &tail) != 2 || vid > 0xFFFF || pid > 0xFFFF)
    die("--source usb:" + spec + ": give the device as usb:VID:PID in hex (usb:1209:5353), optionally ,serial=S");
  // ,KEY=VALUE settings (docs/usb_protocol.md): serial=S, timeout-ms=N, give-up=N, reconnect=off|MS.
  for (std::size_t at = 0; !rest.empty() && at <= rest.size();) {
    const auto end = std::min(rest.find(',', at), rest.size());
    const std::string kv = rest.substr(at, end - at), key = kv.substr(0, kv.find('=')),
                      val = kv.find('=') == std::string::npos ? "" : kv.substr(kv.find('=') + 1);
    std::uint64_t n = 0;
    const auto number = [&](std::uint64_t lo, std::uint64_t hi) {
      if (!parse_count(val, hi, &n) || n < lo)
        die("--source usb:" + spec + ": " + key + "=" + val + " is not an integer within " + std::to_string(lo) + ".." + std::to_string(hi));
      return static_cast<std::uint32_t>(n);
    };
    if (key == "serial" && kv.size() > 7) c.serial = val;
    else if (key == "timeout-ms") c.timeout_ms = number(10, 600000);
    else if (key == "give-up") c.give_up_after = number(1, 1000000);
    else if (key == "reconnect" && val == "off") c.reconnect = false;
    else if (key == "reconnect") c.reconnect_give_up_ms = number(0, 86400000);
    else
      die("--source usb:" + spec + ": '" + kv + "' is not serial=S, timeout-ms=N, give-up=N or reconnect=off|MS");
    at = end + 1;
  }
  c.vid = static_cast<std::uint16_t>(vid);
  c.pid = static_cast<std::uint16_t>(pid);
  return c;
}

}  // namespace cli
