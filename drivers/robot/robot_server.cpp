// The robot interfaces' server (robot_server.hpp): one thread receives, corrects, answers.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "seamstream/drivers/robot_server.hpp"

namespace seamstream::drivers {

namespace {

std::uint64_t clock_ns(clockid_t c) {
  timespec ts{};
  clock_gettime(c, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}
std::uint64_t mono_ns() { return clock_ns(CLOCK_MONOTONIC); }
std::string addr_string(std::uint32_t ip, std::uint16_t port) {
  char b[32];
  std::snprintf(b, sizeof b, "%u.%u.%u.%u:%u", ip >> 24, (ip >> 16) & 255u, (ip >> 8) & 255u, ip & 255u, port);
  return b;
}

// Vertices from the pipeline's thread to the robot's: a fixed single-producer single-consumer ring
// without a lock (the real-time thread never waits for the pipeline's); a vertex that finds it full is
// dropped and counted.
struct VertexQueue {
  static constexpr std::uint32_t kCap = 8192;  // a power of two
  std::vector<seam::SeamVertex> ring = std::vector<seam::SeamVertex>(kCap);
  std::atomic<std::uint32_t> head{0}, tail{0};  // written by the consumer, the producer
  std::atomic<bool> ended{false};
  std::atomic<std::uint64_t> dropped{0};
};

}  // namespace

void AnswerTimes::add(double us) noexcept {
  const double b = us < 0 ? 0 : std::floor(us);
  ++bins[b >= kBins ? kBins : static_cast<std::uint32_t>(b)];
  ++n;
  if (us > max_us) max_us = us;
}

double AnswerTimes::quantile(double q) const noexcept {
  if (n == 0) return 0;
  const auto want = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n)));
  std::uint64_t acc = 0;
  for (std::uint32_t i = 0; i <= kBins; ++i) {
    acc += bins[i];
    if (acc >= want && acc != 0) return i == kBins ? max_us : static_cast<double>(i) + 1.0;  // the bin's upper edge
  }
  return max_us;
}

struct RobotServer::Impl {
  int fd = -1;
  std::thread th;
  std::atomic<bool> stop{false};
  std::atomic<bool> seen{false};
  std::atomic<std::uint64_t> last_rx_ns{0};
  std::vector<unsigned char> stage_mem;
  robot::CorrectionStage* stage = nullptr;
  std::unique_ptr<RsiCodec> rsi;
  std::unique_ptr<EgmCodec> egm;
  VertexQueue q;
  // The vertices' clock: sensor time minus monotonic time at their arrival (the newest vertex's).
  std::atomic<std::int64_t> clock_offset_ns{0};
  bool have_offset = false;  // the producer's
  // The robot's address and its cycle.
  std::uint32_t robot_ip = 0;
  std::uint16_t robot_port = 0;
  bool have_robot = false, silent = false;
  std::uint64_t last_counter = 0, counter_step = 0, robot_last_ns = 0;
  bool have_counter = false;
  double interval_us = 0;   // the robot's datagram interval, smoothed
  std::uint32_t egm_seqno = 0;
  std::uint64_t t0_ns = 0;
  alignas(16) unsigned char rx[65536 + 1];
  alignas(16) unsigned char tx[1024];
  char note[160] = {};  // what to say on stderr once the answer is out (never before it)
};

std::unique_ptr<RobotServer> RobotServer::open(const RobotSpec& spec, std::string* err) {
  std::unique_ptr<RobotServer> s(new RobotServer());
  s->spec_ = spec;
  s->impl_ = std::make_unique<Impl>();
  Impl& m = *s->impl_;
  RsiConfig rc;
  if (spec.kind == RobotSpec::Kind::kRsi) {
    if (!spec.config.empty() && !load_rsi_config(spec.config, &rc, err)) return nullptr;
    m.rsi = std::make_unique<RsiCodec>(rc);
  } else {
    m.egm = std::make_unique<EgmCodec>();
  }
  const std::size_t need = robot::CorrectionStage::required_bytes(spec.cc);
  if (need == 0) return *err = spec.text + ": the correction's settings are out of range", nullptr;
  m.stage_mem.resize(need + kArenaAlignment);
  Status st;
  m.stage = robot::CorrectionStage::create(spec.cc, align_up(m.stage_mem.data(), kArenaAlignment), need, &st);
  if (m.stage == nullptr) return *err = spec.text + ": " + status_name(st), nullptr;
  m.fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (m.fd < 0) return *err = std::string("robot socket: ") + std::strerror(errno), nullptr;
  const int on = 1;
  (void)setsockopt(m.fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(spec.port);
  a.sin_addr.s_addr = htonl(spec.ip);
  if (::bind(m.fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
    return *err = spec.text + ": cannot listen on " + addr_string(spec.ip, spec.port) + ": " + std::strerror(errno), nullptr;
  socklen_t len = sizeof a;
  (void)getsockname(m.fd, reinterpret_cast<sockaddr*>(&a), &len);
  s->port_ = ntohs(a.sin_port);
  m.t0_ns = mono_ns();
  return s;
}

RobotServer::~RobotServer() {
  stop();
  if (impl_ && impl_->fd >= 0) ::close(impl_->fd);
}

const robot::CorrectionStats& RobotServer::stage_stats() const noexcept { return impl_->stage->stats(); }
int RobotServer::lag() const noexcept { return impl_->stage->lag(); }

void RobotServer::push_vertex(const seam::SeamVertex& v) noexcept {
  VertexQueue& q = impl_->q;
  // The vertices' clock against ours, at the newest vertex's arrival.
  const auto off = static_cast<std::int64_t>(v.timestamp_ns) - static_cast<std::int64_t>(mono_ns());
  if (!impl_->have_offset || off > impl_->clock_offset_ns.load(std::memory_order_relaxed))
    impl_->clock_offset_ns.store(off, std::memory_order_relaxed);
  impl_->have_offset = true;
  const std::uint32_t t = q.tail.load(std::memory_order_relaxed);
  if (t - q.head.load(std::memory_order_acquire) == VertexQueue::kCap) {
    q.dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  q.ring[t & (VertexQueue::kCap - 1)] = v;
  q.tail.store(t + 1, std::memory_order_release);
}

void RobotServer::end_of_source() noexcept { impl_->q.ended.store(true, std::memory_order_release); }

void RobotServer::wait_idle(std::uint32_t idle_ms, const std::atomic<bool>* stop_flag) {
  for (;;) {
    if (stop_flag != nullptr && stop_flag->load()) return;
    // In this order: seen (stored after the first datagram's time), the last datagram's time, then
    // the clock (the operands of one expression are unsequenced); a datagram stored after the load
    // is then never "later than now".
    if (impl_->seen.load()) {
      const std::uint64_t last = impl_->last_rx_ns.load();
      if (silent_for(mono_ns(), last, static_cast<std::uint64_t>(idle_ms) * 1000000ull)) return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void RobotServer::stop() {
  if (!impl_ || !impl_->th.joinable()) return;
  impl_->stop = true;
  impl_->th.join();
  st_.queue_dropped = impl_->q.dropped.load();
}

void RobotServer::start() {
  impl_->th = std::thread([this] { loop(); });
  // The robot's deadline is the cycle (4 ms): the answering thread runs before the pipeline's when it
  // may (SCHED_FIFO needs CAP_SYS_NICE or an rtprio limit); otherwise it says so and runs as it is.
  sched_param sp{};
  sp.sched_priority = 20;
  const int rc = pthread_setschedparam(impl_->th.native_handle(), SCHED_FIFO, &sp);
  if (rc != 0)
    std::fprintf(stderr, "seamstream: robot: no real-time priority for the answering thread (%s): answers may be late "
                 "on a loaded host\n", std::strerror(rc));
}

void RobotServer::loop() {
  Impl& m = *impl_;
  char ctrl[CMSG_SPACE(sizeof(timespec))];
  while (!m.stop.load()) {
    pollfd p{m.fd, POLLIN, 0};
    (void)::poll(&p, 1, 10);
    watch_silence(mono_ns());
    for (;;) {
      sockaddr_in src{};
      iovec iov{m.rx, sizeof m.rx - 1};
      msghdr h{};
      h.msg_name = &src;
      h.msg_namelen = sizeof src;
      h.msg_iov = &iov;
      h.msg_iovlen = 1;
      h.msg_control = ctrl;
      h.msg_controllen = sizeof ctrl;
      const ssize_t n = ::recvmsg(m.fd, &h, MSG_TRUNC);
      if (n < 0) break;  // EAGAIN: nothing more
      std::uint64_t rx = 0;
      for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c))
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec ts{};
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          rx = static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
        }
      if (rx == 0) rx = clock_ns(CLOCK_REALTIME);
      datagram(static_cast<std::size_t>(n), ntohl(src.sin_addr.s_addr), ntohs(src.sin_port), rx);
      if (m.note[0] != '\0') {
        std::fputs(m.note, stderr);
        m.note[0] = '\0';
      }
    }
  }
}

// The robot is the first address heard from. Another address is a second robot, never answered; the
// same address from another port after a pause of at least half a cycle is the robot restarted.
bool RobotServer::from_robot(std::uint32_t ip, std::uint16_t port, std::uint64_t now) {
  Impl& m = *impl_;
  if (!m.have_robot) {
    m.have_robot = true;
    m.robot_ip = ip;
    m.robot_port = port;
    std::snprintf(m.note, sizeof m.note, "seamstream: robot: %s at %s\n", spec_.kind == RobotSpec::Kind::kRsi ? "RSI" : "EGM",
                  addr_string(ip, port).c_str());
    return true;
  }
  if (ip == m.robot_ip && port == m.robot_port) return true;
  const double pause_us = static_cast<double>(now - m.robot_last_ns) * 1e-3;
  if (ip == m.robot_ip && m.interval_us > 0 && pause_us >= 0.5 * m.interval_us) {
    std::snprintf(m.note, sizeof m.note, "seamstream: robot: restarted from %s (was port %u): going on\n",
                  addr_string(ip, port).c_str(), m.robot_port);
    m.robot_port = port;
    ++st_.restarts;
    m.stage->resync();
    return true;
  }
  ++st_.foreign;
  if (st_.foreign == 1)
    std::fprintf(stderr, "seamstream: warning: robot: datagrams from %s beside the robot at %s: counted, never answered\n",
                 addr_string(ip, port).c_str(), addr_string(m.robot_ip, m.robot_port).c_str());
  return false;
}

// IPOC (ms) or seqno: one cycle on, or a jump (counted; missed cycles restart the stage's history).
void RobotServer::counter(std::uint64_t value, std::uint64_t one_cycle) {
  Impl& m = *impl_;
  if (m.have_counter) {
    const std::uint64_t d = value - m.last_counter;
    if (m.counter_step == 0 && value > m.last_counter && d <= 1000) m.counter_step = d;
    const std::uint64_t step = one_cycle != 0 ? one_cycle : m.counter_step;
    if (step != 0 && d != step) {
      ++st_.counter_jumps;
      if (value <= m.last_counter || d > step + step / 2) m.stage->resync();
    }
  }
  m.last_counter = value;
  m.have_counter = true;
}

void RobotServer::correct(const double tcp[3], robot::CycleOut* out) {
  Impl& m = *impl_;
  // ended read before the vertices: a source that ended has queued its last vertex already.
  const bool ended = m.q.ended.load(std::memory_order_acquire);
  const std::uint32_t t = m.q.tail.load(std::memory_order_acquire);
  std::uint32_t h = m.q.head.load(std::memory_order_relaxed), n = 0;
  for (; h != t; ++h, ++n) m.stage->push_vertex(m.q.ring[h & (VertexQueue::kCap - 1)]);
  m.q.head.store(h, std::memory_order_release);
  if (ended && n == 0) m.stage->end_of_source();
  const std::int64_t offset = m.clock_offset_ns.load(std::memory_order_relaxed);
  robot::CycleIn in;
  std::memcpy(in.tcp_mm, tcp, sizeof in.tcp_mm);
  const std::int64_t now = static_cast<std::int64_t>(mono_ns()) + offset;
  in.now_ns = now > 0 ? static_cast<std::uint64_t>(now) : 0;
  m.stage->cycle(in, out);
}

void RobotServer::sent(std::size_t n, std::uint32_t ip, std::uint16_t port, std::uint64_t rx_real_ns) {
  Impl& m = *impl_;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(ip);
  const ssize_t k = n == 0 ? -1 : ::sendto(m.fd, m.tx, n, 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
  const std::uint64_t tx = clock_ns(CLOCK_REALTIME);
  if (k != static_cast<ssize_t>(n)) {
    ++st_.send_errors;
    return;
  }
  ++st_.answers;
  const double us = static_cast<double>(static_cast<std::int64_t>(tx - rx_real_ns)) * 1e-3;
  st_.times.add(us);
  // Late: after the cycle (the nominal one from IPOC / tm, or the robot's measured interval if shorter).
  double cycle_us = m.counter_step != 0 ? static_cast<double>(m.counter_step) * 1000.0 : 0.0;
  if (spec_.kind == RobotSpec::Kind::kEgm) cycle_us = 0;  // its counter is a seqno
  if (m.interval_us > 0 && (cycle_us == 0 || m.interval_us < cycle_us)) cycle_us = m.interval_us;
  if (cycle_us > 0 && us > cycle_us) ++st_.late;
}

void RobotServer::watch_silence(std::uint64_t now) {
  Impl& m = *impl_;
  if (!m.have_robot || m.silent) return;
  const double quiet_us = static_cast<double>(now - m.robot_last_ns) * 1e-3;
  // Five cycles without a datagram (at least 10 ms): the robot is silent. Before its cycle is known
  // (one datagram so far), a second.
  const double limit_us = m.interval_us > 0 ? std::max(10000.0, 5 * m.interval_us) : 1e6;
  if (quiet_us < limit_us) return;
  m.silent = true;
  ++st_.silences;
  std::fprintf(stderr, "seamstream: robot: silent for %.0f ms: holding the correction\n", quiet_us * 1e-3);
}

void RobotServer::datagram(std::size_t n, std::uint32_t ip, std::uint16_t port, std::uint64_t rx_real_ns) {
  Impl& m = *impl_;
  ++st_.datagrams;
  const std::uint64_t now = mono_ns();
  if (!from_robot(ip, port, now)) return;
  RobotBad bad = RobotBad::kNone;
  double tcp[3] = {0, 0, 0};
  RsiIn ri;
  EgmIn ei;
  if (n > kRobotMaxDatagram) bad = RobotBad::kOversize;
  else if (m.rsi) bad = m.rsi->parse(reinterpret_cast<char*>(m.rx), n, &ri);
  else bad = m.egm->parse(m.rx, n, &ei);
  if (bad == RobotBad::kNone && m.egm && !ei.have_orient) bad = RobotBad::kNoPose;
  if (bad != RobotBad::kNone) {
    ++st_.bad[static_cast<int>(bad)];
    return;
  }
  ++st_.cycles;
  if (m.robot_last_ns != 0) {
    const double gap_us = static_cast<double>(now - m.robot_last_ns) * 1e-3;
    if (m.silent) {
      std::snprintf(m.note, sizeof m.note, "seamstream: robot: back after %.0f ms: going on\n", gap_us * 1e-3);
      m.silent = false;
      m.stage->resync();
    } else {
      m.interval_us = m.interval_us == 0 ? gap_us : 0.9 * m.interval_us + 0.1 * gap_us;
    }
  }
  m.robot_last_ns = now;
  m.last_rx_ns = now;
  m.seen = true;
  robot::CycleOut out;
  if (m.rsi) {
    counter(ri.ipoc, 0);
    correct(ri.tcp_mm, &out);
    sent(m.rsi->answer(out.corr_mm, ri.ipoc, reinterpret_cast<char*>(m.tx), sizeof m.tx), ip, port, rx_real_ns);
    return;
  }
  counter(ei.seqno, 1);
  std::memcpy(tcp, ei.tcp_mm, sizeof tcp);
  correct(tcp, &out);
  // The total in the path frame: x the motion, z the tool (made orthogonal to it), y = z x x.
  const double* d = out.dir;
  double ez[3] = {ei.tool_z[0], ei.tool_z[1], ei.tool_z[2]};
  const double k = ez[0] * d[0] + ez[1] * d[1] + ez[2] * d[2];
  for (int i = 0; i < 3; ++i) ez[i] -= k * d[i];
  const double nz = std::sqrt(ez[0] * ez[0] + ez[1] * ez[1] + ez[2] * ez[2]);
  double y = 0, z = 0;
  if (nz > 1e-6) {
    for (double& v : ez) v /= nz;
    const double ey[3] = {ez[1] * d[2] - ez[2] * d[1], ez[2] * d[0] - ez[0] * d[2], ez[0] * d[1] - ez[1] * d[0]};
    const double* t = out.total_mm;
    y = t[0] * ey[0] + t[1] * ey[1] + t[2] * ey[2];
    z = t[0] * ez[0] + t[1] * ez[1] + t[2] * ez[2];
  }
  const auto tm = static_cast<std::uint32_t>((now - m.t0_ns) / 1000000ull);
  sent(m.egm->answer(++m.egm_seqno, tm, y, z, out.age_ms, m.tx, sizeof m.tx), ip, port, rx_real_ns);
}

}  // namespace seamstream::drivers
