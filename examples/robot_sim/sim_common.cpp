#include "sim_common.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include <arpa/inet.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

namespace robot_sim {

double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double norm(V3 a) { return std::sqrt(dot(a, a)); }

static constexpr double kRadToDeg = 57.29577951308232;

std::array<double, 3> PathFrame::kuka_abc() const {
  // R columns are ex, ey, ez. R = Rz(A) Ry(B) Rx(C):
  // r20 = -sin B, r21 = cos B sin C, r22 = cos B cos C, r10 = sin A cos B, r00 = cos A cos B.
  const double r00 = ex.x, r10 = ex.y, r20 = ex.z, r21 = ey.z, r22 = ez.z, r01 = ey.x, r11 = ey.y;
  double a, b, c;
  b = std::atan2(-r20, std::sqrt(r00 * r00 + r10 * r10));
  if (std::sqrt(r00 * r00 + r10 * r10) > 1e-9) {
    a = std::atan2(r10, r00);
    c = std::atan2(r21, r22);
  } else {  // gimbal lock: put everything in A
    a = std::atan2(-r01, r11);
    c = 0.0;
  }
  return {a * kRadToDeg + 0.0, b * kRadToDeg + 0.0, c * kRadToDeg + 0.0};  // + 0.0: no negative zeros
}

std::array<double, 4> PathFrame::quaternion() const {
  const double m00 = ex.x, m01 = ey.x, m02 = ez.x;
  const double m10 = ex.y, m11 = ey.y, m12 = ez.y;
  const double m20 = ex.z, m21 = ey.z, m22 = ez.z;
  const double tr = m00 + m11 + m22;
  double w, x, y, z;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    w = 0.25 * s; x = (m21 - m12) / s; y = (m02 - m20) / s; z = (m10 - m01) / s;
  } else if (m00 > m11 && m00 > m22) {
    const double s = std::sqrt(1.0 + m00 - m11 - m22) * 2;
    w = (m21 - m12) / s; x = 0.25 * s; y = (m01 + m10) / s; z = (m02 + m20) / s;
  } else if (m11 > m22) {
    const double s = std::sqrt(1.0 + m11 - m00 - m22) * 2;
    w = (m02 - m20) / s; x = (m01 + m10) / s; y = 0.25 * s; z = (m12 + m21) / s;
  } else {
    const double s = std::sqrt(1.0 + m22 - m00 - m11) * 2;
    w = (m10 - m01) / s; x = (m02 + m20) / s; y = (m12 + m21) / s; z = 0.25 * s;
  }
  if (w < 0) { w = -w; x = -x; y = -y; z = -z; }
  return {w, x, y, z};
}

bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (errno != 0 || end == s.c_str() || *end != '\0' || !std::isfinite(v)) return false;
  out = v;
  return true;
}

static bool parse_long(const std::string& s, long& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return false;
  out = v;
  return true;
}

static bool parse_v3(const std::string& s, V3& out) {
  std::vector<std::string> parts;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) parts.push_back(item);
  if (parts.size() != 3) return false;
  double v[3];
  for (int i = 0; i < 3; ++i)
    if (!parse_double(parts[static_cast<size_t>(i)], v[i])) return false;
  out = {v[0], v[1], v[2]};
  return true;
}

// Only loopback (127.0.0.0/8) destinations are accepted.
static bool parse_loopback_ip(const std::string& host, in_addr& out) {
  std::string h = host == "localhost" ? "127.0.0.1" : host;
  if (inet_pton(AF_INET, h.c_str(), &out) != 1) return false;
  return (ntohl(out.s_addr) >> 24) == 127;
}

static bool parse_sensor(const std::string& text, sockaddr_in& out) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos) return false;
  in_addr ip{};
  if (!parse_loopback_ip(text.substr(0, colon), ip)) return false;
  long port = 0;
  if (!parse_long(text.substr(colon + 1), port) || port < 1 || port > 65535) return false;
  out = {};
  out.sin_family = AF_INET;
  out.sin_addr = ip;
  out.sin_port = htons(static_cast<uint16_t>(port));
  return true;
}

std::optional<Options> parse_options(int argc, char** argv, const std::string& sim,
                                     const std::string& default_sensor, int default_cycle_ms,
                                     const std::vector<std::string>& extra_names, const ExtraOption& extra,
                                     const std::string& usage) {
  Options o;
  o.sim = sim;
  o.cycle_ms = default_cycle_ms;
  std::string sensor = default_sensor;
  static const std::set<std::string> flags = {"--verbose", "--help", "-h"};
  auto fail = [&](const std::string& msg) -> std::optional<Options> {
    std::fprintf(stderr, "%s: %s\n(see --help)\n", argv[0], msg.c_str());
    return std::nullopt;
  };
  for (int i = 1; i < argc; ++i) {
    std::string name = argv[i];
    std::string value;
    const auto eq = name.find('=');
    bool has_inline = false;
    if (name.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_inline = true;
    }
    if (name == "--help" || name == "-h") {
      std::fputs(usage.c_str(), stdout);
      std::exit(0);
    }
    if (name == "--verbose") { o.verbose = true; continue; }
    if (!has_inline) {
      if (i + 1 >= argc) return fail("option " + name + " needs a value");
      value = argv[++i];
    }
    double d = 0;
    long l = 0;
    if (name == "--sensor") {
      sensor = value;
    } else if (name == "--start") {
      if (!parse_v3(value, o.start)) return fail("--start wants X,Y,Z");
    } else if (name == "--dir") {
      if (!parse_v3(value, o.dir)) return fail("--dir wants DX,DY,DZ");
    } else if (name == "--tool-dir") {
      if (!parse_v3(value, o.tool_dir)) return fail("--tool-dir wants TX,TY,TZ");
    } else if (name == "--speed") {
      if (!parse_double(value, d) || d < 10 || d > 100) return fail("--speed wants 10..100 mm/s");
      o.speed = d;
    } else if (name == "--cycles") {
      if (!parse_long(value, l) || l < 1) return fail("--cycles wants a positive integer");
      o.cycles = l;
    } else if (name == "--length") {
      if (!parse_double(value, d) || d <= 0) return fail("--length wants a positive number of mm");
      o.length = d;
    } else if (name == "--lag") {
      if (!parse_long(value, l) || l < 0 || l > 5) return fail("--lag wants 0..5 cycles");
      o.lag = static_cast<int>(l);
    } else if (name == "--cycle-ms") {
      if (!parse_long(value, l)) return fail("--cycle-ms wants an integer");
      if (sim == "rsi" && l != 4 && l != 12) return fail("--cycle-ms for RSI is 4 or 12");
      if (sim == "egm" && (l < 4 || l % 4 != 0 || l > 4000)) return fail("--cycle-ms for EGM is a multiple of 4 ms");
      o.cycle_ms = static_cast<int>(l);
    } else if (name == "--time-scale") {
      if (!parse_double(value, d) || d <= 0 || d > 1000) return fail("--time-scale wants a positive factor");
      o.time_scale = d;
    } else if (name == "--max-late") {
      if (!parse_long(value, l) || l < 1) return fail("--max-late wants a positive integer");
      o.max_late = l;
    } else if (name == "--log") {
      o.log_path = value;
    } else if (name == "--garbage-every") {
      if (!parse_long(value, l) || l < 0) return fail("--garbage-every wants N >= 0");
      o.garbage_every = l;
    } else if (name == "--garbage-order") {
      if (value != "before" && value != "after") return fail("--garbage-order is before or after");
      o.garbage_before = value == "before";
    } else if (name == "--silent-at") {
      if (!parse_long(value, l) || l < 0) return fail("--silent-at wants a cycle index");
      o.silent_at = l;
    } else if (name == "--silent-for") {
      if (!parse_long(value, l) || l < 0) return fail("--silent-for wants a number of cycles");
      o.silent_for = l;
    } else if (name == "--restart-at") {
      if (!parse_long(value, l) || l < 1) return fail("--restart-at wants a cycle index >= 1");
      o.restart_at = l;
    } else if (name == "--restart-counter") {
      if (value != "continue" && value != "reset") return fail("--restart-counter is continue or reset");
      o.restart_reset = value == "reset";
    } else if (name == "--second-source-every") {
      if (!parse_long(value, l) || l < 0) return fail("--second-source-every wants N >= 0");
      o.second_source_every = l;
    } else if (name == "--second-source-ip") {
      in_addr ip{};
      if (!parse_loopback_ip(value, ip)) return fail("--second-source-ip must be in 127.0.0.0/8");
      o.second_source_ip = value;
    } else if (name == "--truth") {
      o.truth_path = value;
    } else if (name == "--settle-mm") {
      if (!parse_double(value, d) || d < 0) return fail("--settle-mm wants mm >= 0");
      o.settle_mm = d;
    } else if (name == "--corr-limit") {
      if (!parse_double(value, d) || d < 0) return fail("--corr-limit wants mm >= 0 (0: no limit)");
      o.corr_limit = d;
    } else if (std::find(extra_names.begin(), extra_names.end(), name) != extra_names.end()) {
      if (!extra(name, value)) return fail("bad value for " + name + ": " + value);
    } else {
      return fail("unknown option " + name);
    }
  }
  if (!parse_sensor(sensor, o.sensor))
    return fail("--sensor must be HOST:PORT with HOST in 127.0.0.0/8 (this simulator sends to loopback only): " + sensor);
  o.sensor_text = sensor;
  if (o.cycles > 0 && o.length > 0) return fail("give --cycles or --length, not both");
  const double step = o.speed * o.cycle_ms / 1000.0;
  if (o.cycles < 0) {
    const double len = o.length > 0 ? o.length : 100.0;
    o.cycles = static_cast<long>(std::ceil(len / step - 1e-9)) + 1;
  }
  // Path frame.
  const double nd = norm(o.dir);
  if (nd < 1e-9) return fail("--dir must not be zero");
  V3 x = (1.0 / nd) * o.dir;
  V3 t = o.tool_dir;
  if (norm(t) < 1e-9) return fail("--tool-dir must not be zero");
  t = t - dot(t, x) * x;
  if (norm(t) < 1e-6) return fail("--tool-dir must not be parallel to --dir");
  V3 z = (1.0 / norm(t)) * t;
  o.frame = {x, cross(z, x), z};
  o.dir = x;
  return o;
}

namespace {

int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

int open_udp(const std::string& ip, uint16_t port = 0) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  int big = 1 << 20;
  setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &big, sizeof big);
  setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  inet_pton(AF_INET, ip.c_str(), &a.sin_addr);
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

uint16_t local_port(int fd) {
  sockaddr_in a{};
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  return ntohs(a.sin_port);
}

struct TruthPoint {
  double s, y, z;
};

bool load_truth(const std::string& path, std::vector<TruthPoint>& out, std::string& err) {
  std::ifstream in(path);
  if (!in) { err = "cannot open " + path; return false; }
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string a, b, c;
    if (!std::getline(ss, a, ',') || !std::getline(ss, b, ',') || !std::getline(ss, c, ',')) {
      err = path + ":" + std::to_string(lineno) + ": want travel_mm,y,z";
      return false;
    }
    TruthPoint p{};
    if (!parse_double(a, p.s) || !parse_double(b, p.y) || !parse_double(c, p.z)) {
      if (out.empty() && lineno == 1) continue;  // header row
      err = path + ":" + std::to_string(lineno) + ": not numbers";
      return false;
    }
    if (!out.empty() && p.s <= out.back().s) {
      err = path + ":" + std::to_string(lineno) + ": travel_mm must increase";
      return false;
    }
    out.push_back(p);
  }
  if (out.empty()) { err = path + ": no points"; return false; }
  return true;
}

// Linear interpolation in the travel coordinate; held constant beyond the ends.
void truth_at(const std::vector<TruthPoint>& t, double s, double& y, double& z, bool& outside) {
  outside = s < t.front().s || s > t.back().s;
  if (s <= t.front().s) { y = t.front().y; z = t.front().z; return; }
  if (s >= t.back().s) { y = t.back().y; z = t.back().z; return; }
  const auto it = std::upper_bound(t.begin(), t.end(), s, [](double v, const TruthPoint& p) { return v < p.s; });
  const TruthPoint& b = *it;
  const TruthPoint& a = *(it - 1);
  const double f = (s - a.s) / (b.s - a.s);
  y = a.y + f * (b.y - a.y);
  z = a.z + f * (b.z - a.z);
}

std::string fmt3(V3 v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "[%.6f, %.6f, %.6f]", v.x, v.y, v.z);
  return buf;
}

std::string jstr(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') { r += '\\'; r += c; }
    else if (static_cast<unsigned char>(c) < 0x20) r += ' ';
    else r += c;
  }
  return r + "\"";
}

}  // namespace

int run(const Options& o, Protocol& p) {
  std::vector<TruthPoint> truth;
  if (!o.truth_path.empty()) {
    std::string err;
    if (!load_truth(o.truth_path, truth, err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      return 2;
    }
    if (std::fabs(o.dir.x) < 1e-6) {
      std::fprintf(stderr, "--truth needs a --dir with a non-zero X component (its y,z are base Y,Z)\n");
      return 2;
    }
  }
  FILE* log = nullptr;
  if (!o.log_path.empty()) {
    log = std::fopen(o.log_path.c_str(), "w");
    if (!log) {
      std::fprintf(stderr, "cannot write %s: %s\n", o.log_path.c_str(), std::strerror(errno));
      return 2;
    }
    std::fputs("cycle,ipoc_or_tm,prog_x,prog_y,prog_z,tcp_x,tcp_y,tcp_z,corr_x,corr_y,corr_z,answered,late,dropped\n", log);
  }
  int fd = open_udp("127.0.0.1");
  if (fd < 0) {
    std::fprintf(stderr, "cannot open a UDP socket: %s\n", std::strerror(errno));
    return 2;
  }
  int fd2 = -1;
  if (o.second_source_every > 0) {
    fd2 = open_udp(o.second_source_ip);
    if (fd2 < 0) {
      std::fprintf(stderr, "cannot bind the second source on %s: %s\n", o.second_source_ip.c_str(), std::strerror(errno));
      return 2;
    }
  }
  if (o.verbose)
    std::fprintf(stderr, "%s sim: %ld cycles of %d ms (x%.3g), to %s from port %u\n", p.name().c_str(), o.cycles,
                 o.cycle_ms, o.time_scale, o.sensor_text.c_str(), local_port(fd));

  const int64_t period = static_cast<int64_t>(std::llround(o.cycle_ms * 1e6 / o.time_scale));
  const double step_mm = o.speed * o.cycle_ms / 1000.0;
  const std::vector<std::string> kinds = p.garbage_kinds();

  std::vector<V3> total_after(static_cast<size_t>(o.cycles));  // total correction after cycle n's window
  V3 total{};
  uint64_t counter_base = o.sim == "rsi" ? 4096000u : 1000u;
  long seq_offset = 0;

  long sent = 0, answers = 0, late = 0, dropped = 0, stale = 0, garbage_echo = 0, extra = 0, foreign = 0;
  long late_run = 0, max_late_run = 0, silent_cycles = 0, restarts = 0;
  long second_sent = 0, second_answers = 0, garbage_total = 0;
  std::map<std::string, long> garbage_sent;
  for (const auto& k : kinds) garbage_sent[k] = 0;
  std::map<std::string, long> drop_reasons;
  long cycles_run = 0;
  int status = 0;
  std::string stop_reason;
  V3 last_prog{}, last_tcp{}, last_corr{};
  double sum_sq = 0, max_d = 0;
  long truth_samples = 0, truth_outside = 0;
  std::vector<uint16_t> ports{local_port(fd)};

  std::vector<char> buf(70 * 1024);
  const int64_t t0 = now_ns() + 1000000;  // first send 1 ms from now
  for (long n = 0; n < o.cycles; ++n) {
    // Wait for this cycle's send time (answers of the previous window were taken already).
    const int64_t t_send = t0 + n * period;
    while (true) {
      const int64_t left = t_send - now_ns();
      if (left <= 0) break;
      timespec ts{left / 1000000000LL, left % 1000000000LL};
      nanosleep(&ts, nullptr);
    }
    if (n == o.restart_at) {
      const int nfd = open_udp("127.0.0.1");  // opened before the old one closes: another port
      if (nfd < 0) {
        std::fprintf(stderr, "restart: cannot open a new socket: %s\n", std::strerror(errno));
        status = 2;
        stop_reason = "socket";
        break;
      }
      close(fd);
      fd = nfd;
      ports.push_back(local_port(fd));
      ++restarts;
      if (o.restart_reset) {
        counter_base = o.sim == "rsi" ? 90000000u : 500u;
        counter_base -= static_cast<uint64_t>(n) * static_cast<uint64_t>(o.cycle_ms);
        seq_offset = n;
      }
      if (o.verbose) std::fprintf(stderr, "cycle %ld: restarted on port %u\n", n, ports.back());
    }
    CycleState s;
    s.cycle = n;
    s.counter = counter_base + static_cast<uint64_t>(n) * static_cast<uint64_t>(o.cycle_ms);
    s.seqno = static_cast<uint32_t>(n - seq_offset);
    s.programmed = o.start + (step_mm * static_cast<double>(n)) * o.dir;
    const long lag_index = n - 1 - o.lag;
    const V3 applied = lag_index >= 0 ? total_after[static_cast<size_t>(lag_index)] : V3{};
    s.actual = s.programmed + applied;
    s.commanded = s.programmed + (n >= 1 ? total_after[static_cast<size_t>(n - 1)] : V3{});
    s.late_total = late;

    const bool silent = o.silent_at >= 0 && n >= o.silent_at && n < o.silent_at + o.silent_for;
    auto send_to_sensor = [&](int sock, const std::string& d) -> bool {
      const ssize_t r = sendto(sock, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&o.sensor), sizeof o.sensor);
      return r == static_cast<ssize_t>(d.size());
    };
    auto send_garbage = [&]() {
      const std::string& kind = kinds[static_cast<size_t>(garbage_total % static_cast<long>(kinds.size()))];
      std::string g = p.garbage(kind, s);
      bool ok = send_to_sensor(fd, g);
      if (!ok && errno == EMSGSIZE) {  // IPv4 UDP carries at most 65507 bytes of payload
        g.resize(65507);
        ok = send_to_sensor(fd, g);
      }
      if (ok) ++garbage_sent[kind];
      else std::fprintf(stderr, "cycle %ld: sending garbage %s failed: %s\n", n, kind.c_str(), std::strerror(errno));
      ++garbage_total;
    };
    const bool garbage_now = !silent && o.garbage_every > 0 && n > 0 && n % o.garbage_every == 0;
    if (silent) {
      ++silent_cycles;
    } else {
      if (garbage_now && o.garbage_before) send_garbage();
      if (send_to_sensor(fd, p.datagram(s))) ++sent;
      else std::fprintf(stderr, "cycle %ld: send failed: %s\n", n, std::strerror(errno));
      if (garbage_now && !o.garbage_before) send_garbage();
      if (fd2 >= 0 && n > 0 && n % o.second_source_every == 0) {
        if (send_to_sensor(fd2, p.second_source(s))) ++second_sent;
      }
    }

    // The window: until the next cycle's send.
    bool answered = false;
    long dropped_here = 0;
    const int64_t t_end = t_send + period;
    while (true) {
      const int64_t left = t_end - now_ns();
      if (left <= 0) break;
      pollfd pf[2] = {{fd, POLLIN, 0}, {fd2, POLLIN, 0}};
      timespec ts{left / 1000000000LL, left % 1000000000LL};
      const int r = ppoll(pf, fd2 >= 0 ? 2 : 1, &ts, nullptr);
      if (r <= 0) continue;
      if (pf[0].revents & POLLIN) {
        while (true) {
          sockaddr_in src{};
          socklen_t sl = sizeof src;
          const ssize_t len = recvfrom(fd, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&src), &sl);
          if (len < 0) break;
          if (src.sin_addr.s_addr != o.sensor.sin_addr.s_addr || src.sin_port != o.sensor.sin_port) {
            ++foreign;
            continue;
          }
          Answer a = p.decode(buf.data(), static_cast<size_t>(len), s);
          switch (a.kind) {
            case AnswerKind::valid:
              if (silent) {  // nothing was sent this cycle: an answer to an older datagram
                ++stale;
                break;
              }
              if (answered) {
                ++extra;
                if (!p.latest_wins()) break;
                // EGM: the latest correction replaces the one before: undo is not needed for absolute totals.
              } else {
                answered = true;
                ++answers;
              }
              p.apply(a, total);
              break;
            case AnswerKind::dropped:
              ++dropped;
              ++dropped_here;
              ++drop_reasons[a.why];
              break;
            case AnswerKind::stale:
              ++stale;
              break;
            case AnswerKind::garbage_echo:
              ++garbage_echo;
              break;
          }
        }
      }
      if (fd2 >= 0 && (pf[1].revents & POLLIN)) {
        while (recv(fd2, buf.data(), buf.size(), 0) >= 0) ++second_answers;
      }
    }
    total_after[static_cast<size_t>(n)] = total;
    ++cycles_run;
    bool late_here = false;
    if (!silent) {
      if (answered) {
        late_run = 0;
      } else {
        late_here = true;
        ++late;
        ++late_run;
        max_late_run = std::max(max_late_run, late_run);
      }
    }
    last_prog = s.programmed;
    last_tcp = s.actual;
    last_corr = applied;
    if (log)
      std::fprintf(log, "%ld,%llu,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%d,%d,%ld\n", n,
                   static_cast<unsigned long long>(s.counter), s.programmed.x, s.programmed.y, s.programmed.z,
                   s.actual.x, s.actual.y, s.actual.z, applied.x, applied.y, applied.z, answered ? 1 : 0,
                   late_here ? 1 : 0, dropped_here);
    if (!truth.empty() && step_mm * static_cast<double>(n) >= o.settle_mm) {
      const double travel = dot(s.actual - o.start, o.dir);
      double ty, tz;
      bool outside;
      truth_at(truth, travel, ty, tz, outside);
      // The truth point at this travel: base Y and Z from the polyline, X such that its travel equals the TCP's.
      V3 q{0, ty, tz};
      q.x = o.start.x + (travel - (ty - o.start.y) * o.dir.y - (tz - o.start.z) * o.dir.z) / o.dir.x;
      V3 d = s.actual - q;
      d = d - dot(d, o.dir) * o.dir;  // across the direction of motion
      const double dist = norm(d);
      sum_sq += dist * dist;
      max_d = std::max(max_d, dist);
      ++truth_samples;
      if (outside) ++truth_outside;
    }
    if (late_run >= o.max_late) {
      status = 3;
      stop_reason = "robot stopped: " + std::to_string(late_run) + " consecutive late answers (--max-late " +
                    std::to_string(o.max_late) + ")";
      break;
    }
    if (o.corr_limit > 0 && norm(total) > o.corr_limit) {
      status = 4;
      char b[160];
      std::snprintf(b, sizeof b, "robot stopped: total correction %.3f mm exceeds --corr-limit %.3f mm", norm(total),
                    o.corr_limit);
      stop_reason = b;
      break;
    }
  }
  close(fd);
  if (fd2 >= 0) close(fd2);
  if (log) std::fclose(log);
  if (!stop_reason.empty()) std::fprintf(stderr, "%s\n", stop_reason.c_str());

  std::string js = "{\n";
  auto field = [&](const std::string& k, const std::string& v) { js += "  " + jstr(k) + ": " + v + ",\n"; };
  field("simulator", jstr(p.name()));
  field("sensor", jstr(o.sensor_text));
  field("cycle_ms", std::to_string(o.cycle_ms));
  field("time_scale", std::to_string(o.time_scale));
  field("lag", std::to_string(o.lag));
  field("cycles_planned", std::to_string(o.cycles));
  field("cycles", std::to_string(cycles_run));
  field("sent", std::to_string(sent));
  field("answers", std::to_string(answers));
  field("late", std::to_string(late));
  field("max_late_run", std::to_string(max_late_run));
  field("dropped", std::to_string(dropped));
  {
    std::string r = "{";
    bool first = true;
    for (const auto& [k, v] : drop_reasons) {
      r += (first ? "" : ", ") + jstr(k) + ": " + std::to_string(v);
      first = false;
    }
    field("dropped_reasons", r + "}");
  }
  field("stale", std::to_string(stale));
  field("extra_answers", std::to_string(extra));
  field("garbage_answers", std::to_string(garbage_echo));
  field("foreign_source", std::to_string(foreign));
  field("silent_cycles", std::to_string(silent_cycles));
  {
    std::string r = "{";
    bool first = true;
    for (const auto& k : kinds) {
      r += (first ? "" : ", ") + jstr(k) + ": " + std::to_string(garbage_sent[k]);
      first = false;
    }
    field("garbage_sent", r + "}");
  }
  field("second_source_sent", std::to_string(second_sent));
  field("second_source_answers", std::to_string(second_answers));
  field("restarts", std::to_string(restarts));
  {
    std::string r = "[";
    for (size_t i = 0; i < ports.size(); ++i) r += (i ? ", " : "") + std::to_string(ports[i]);
    field("source_ports", r + "]");
  }
  for (const auto& f : p.summary_fields()) js += "  " + f + ",\n";
  field("final_prog", fmt3(last_prog));
  field("final_tcp", fmt3(last_tcp));
  field("final_corr", fmt3(last_corr));
  if (truth.empty()) {
    field("truth", "null");
  } else {
    char b[256];
    std::snprintf(b, sizeof b, "{\"rms_mm\": %.6f, \"max_mm\": %.6f, \"samples\": %ld, \"outside_polyline\": %ld, \"settle_mm\": %.3f}",
                  truth_samples ? std::sqrt(sum_sq / static_cast<double>(truth_samples)) : 0.0, max_d, truth_samples,
                  truth_outside, o.settle_mm);
    field("truth", b);
  }
  field("stop_reason", stop_reason.empty() ? "null" : jstr(stop_reason));
  js += "  \"status\": " + std::to_string(status) + "\n}\n";
  std::fputs(js.c_str(), stdout);
  std::fflush(stdout);
  return status;
}

}  // namespace robot_sim
