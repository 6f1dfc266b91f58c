#include "seamstream/drivers/udp.hpp"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <linux/sock_diag.h>

#include <cstring>
#include <ctime>

namespace seamstream::drivers {

bool parse_endpoint(const std::string& s, proto::Endpoint* out, std::string* err) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos) {
    if (err) *err = "'" + s + "' is not HOST:PORT";
    return false;
  }
  const std::string host = s.substr(0, colon), port = s.substr(colon + 1);
  // Decimal digits only: no sign, no space, no leading zero (":047960" and ":+47960" are no ports).
  long p = 0;
  bool digits = !port.empty() && port.size() <= 5 && (port.size() == 1 || port[0] != '0');
  for (const char c : port) {
    if (c < '0' || c > '9') digits = false;
    else p = p * 10 + (c - '0');
  }
  if (!digits || p > 65535) {
    if (err) *err = "'" + port + "' is not a UDP port (decimal digits, 0..65535, no sign or leading zero)";
    return false;
  }
  in_addr a{};
  if (host.empty() || host == "*") {
    a.s_addr = htonl(INADDR_ANY);
  } else if (inet_pton(AF_INET, host.c_str(), &a) != 1) {
    addrinfo hints{}, *res = nullptr;
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    if (getaddrinfo(host.c_str(), nullptr, &hints, &res) != 0 || res == nullptr) {
      if (err) *err = "cannot resolve '" + host + "'";
      return false;
    }
    a = reinterpret_cast<sockaddr_in*>(res->ai_addr)->sin_addr;
    freeaddrinfo(res);
  }
  out->ip = ntohl(a.s_addr);
  out->port = static_cast<std::uint16_t>(p);
  return true;
}

std::string endpoint_string(const proto::Endpoint& e) {
  char b[32];
  std::snprintf(b, sizeof b, "%u.%u.%u.%u:%u", e.ip >> 24, (e.ip >> 16) & 255u, (e.ip >> 8) & 255u, e.ip & 255u, e.port);
  return b;
}

namespace {
sockaddr_in to_sockaddr(const proto::Endpoint& e) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(e.ip);
  a.sin_port = htons(e.port);
  return a;
}

std::uint64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

constexpr std::size_t kCtrl = CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t));
}  // namespace

std::unique_ptr<UdpReceiver> UdpReceiver::open(const UdpReceiverConfig& cfg, std::string* err) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    if (err) *err = std::string("socket: ") + std::strerror(errno);
    return nullptr;
  }
  const int one = 1;
  (void)setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const sockaddr_in a = to_sockaddr(cfg.bind);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    if (err) *err = "bind " + endpoint_string(cfg.bind) + ": " + std::strerror(errno);
    ::close(fd);
    return nullptr;
  }
  return adopt(fd, cfg);
}

std::unique_ptr<UdpReceiver> UdpReceiver::adopt(int fd, const UdpReceiverConfig& cfg) {
  auto r = std::unique_ptr<UdpReceiver>(new UdpReceiver());
  r->fd_ = fd;
  r->cfg_ = cfg;
  const int fl = fcntl(fd, F_GETFL);
  if (fl >= 0) (void)fcntl(fd, F_SETFL, fl | O_NONBLOCK);
  // Best effort on non-UDP sockets (a socketpair): these options may not apply there.
  (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &cfg.rcvbuf_bytes, sizeof cfg.rcvbuf_bytes);
  const int one = 1;
  (void)setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
  (void)setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
  socklen_t len = sizeof r->st_.rcvbuf_granted;
  (void)getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &r->st_.rcvbuf_granted, &len);
  if (r->st_.rcvbuf_granted < cfg.rcvbuf_bytes) {
    // Over net.core.rmem_max: SO_RCVBUFFORCE works with CAP_NET_ADMIN; otherwise keep what we got.
    (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &cfg.rcvbuf_bytes, sizeof cfg.rcvbuf_bytes);
    len = sizeof r->st_.rcvbuf_granted;
    (void)getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &r->st_.rcvbuf_granted, &len);
  }
  r->prepare();
  return r;
}

void UdpReceiver::prepare() {
  const std::size_t n = cfg_.batch;
  bufs_.assign(n * cfg_.max_datagram, 0);
  msgs_.assign(n * sizeof(mmsghdr), 0);
  iovs_.assign(n * sizeof(iovec), 0);
  addrs_.assign(n * sizeof(sockaddr_in), 0);
  ctrls_.assign(n * kCtrl, 0);
}

UdpReceiver::~UdpReceiver() {
  if (fd_ >= 0) ::close(fd_);
}

std::uint16_t UdpReceiver::local_port() const {
  sockaddr_in a{};
  socklen_t len = sizeof a;
  if (getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0 || a.sin_family != AF_INET) return 0;
  return ntohs(a.sin_port);
}

// The receive queue's memory now (SO_MEMINFO), the peak kept: what the buffer had to hold.
void UdpReceiver::sample_queue() {
  std::uint32_t mem[SK_MEMINFO_VARS] = {};
  socklen_t len = sizeof mem;
  if (getsockopt(fd_, SOL_SOCKET, SO_MEMINFO, mem, &len) != 0 || len < sizeof(std::uint32_t) * (SK_MEMINFO_RMEM_ALLOC + 1)) return;
  if (mem[SK_MEMINFO_RMEM_ALLOC] > st_.rcvbuf_peak) st_.rcvbuf_peak = mem[SK_MEMINFO_RMEM_ALLOC];
}

int UdpReceiver::poll(int timeout_ms, DatagramFn fn, void* ctx, std::string* err) {
  pollfd p{fd_, POLLIN, 0};
  const int pr = ::poll(&p, 1, timeout_ms);
  if (pr < 0) {
    if (errno == EINTR) return 0;
    if (err) *err = std::string("poll: ") + std::strerror(errno);
    return -1;
  }
  if (pr == 0) return 0;
  sample_queue();
  auto* msgs = reinterpret_cast<mmsghdr*>(msgs_.data());
  auto* iovs = reinterpret_cast<iovec*>(iovs_.data());
  auto* addrs = reinterpret_cast<sockaddr_in*>(addrs_.data());
  int handled = 0;
  for (;;) {
    const std::size_t n = cfg_.batch;
    for (std::size_t i = 0; i < n; ++i) {
      iovs[i].iov_base = bufs_.data() + i * cfg_.max_datagram;
      iovs[i].iov_len = cfg_.max_datagram;
      msgs[i].msg_hdr = msghdr{};
      msgs[i].msg_hdr.msg_name = &addrs[i];
      msgs[i].msg_hdr.msg_namelen = sizeof(sockaddr_in);
      msgs[i].msg_hdr.msg_iov = &iovs[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_control = ctrls_.data() + i * kCtrl;
      msgs[i].msg_hdr.msg_controllen = kCtrl;
      msgs[i].msg_len = 0;
    }
    const int got = recvmmsg(fd_, msgs, static_cast<unsigned>(n), MSG_DONTWAIT, nullptr);
    ++st_.calls;
    if (got < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
      if (err) *err = std::string("recvmmsg: ") + std::strerror(errno);
      return -1;
    }
    if (got == 0) break;
    const std::uint64_t now = realtime_ns();
    for (int i = 0; i < got; ++i) {
      msghdr& h = msgs[i].msg_hdr;
      std::uint64_t rx = now;
      for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SCM_TIMESTAMPNS) {
          timespec ts;
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          rx = static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          std::uint32_t drops;
          std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
          st_.kernel_drops = drops;  // cumulative count since the socket opened
        }
      }
      ++st_.datagrams;
      if (h.msg_flags & MSG_TRUNC) {
        ++st_.truncated;
        continue;
      }
      const bool inet = h.msg_namelen >= sizeof(sockaddr_in) && addrs[i].sin_family == AF_INET;
      const std::uint32_t ip = inet ? ntohl(addrs[i].sin_addr.s_addr) : 0;
      const std::uint16_t port = inet ? ntohs(addrs[i].sin_port) : 0;
      fn(ctx, ip, port, static_cast<const std::uint8_t*>(iovs[i].iov_base), msgs[i].msg_len, rx);
      ++handled;
    }
    if (static_cast<std::size_t>(got) < n) break;
  }
  return handled;
}

std::unique_ptr<UdpSender> UdpSender::open(const proto::Endpoint& to, std::string* err) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    if (err) *err = std::string("socket: ") + std::strerror(errno);
    return nullptr;
  }
  const int sndbuf = 8 << 20;
  (void)setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
  const sockaddr_in a = to_sockaddr(to);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    if (err) *err = "connect " + endpoint_string(to) + ": " + std::strerror(errno);
    ::close(fd);
    return nullptr;
  }
  return adopt(fd);
}

std::unique_ptr<UdpSender> UdpSender::adopt(int fd) {
  auto s = std::unique_ptr<UdpSender>(new UdpSender());
  s->fd_ = fd;
  return s;
}

UdpSender::~UdpSender() {
  if (fd_ >= 0) ::close(fd_);
}

bool UdpSender::send(const std::uint8_t* data, std::size_t len) {
  const ssize_t r = ::send(fd_, data, len, MSG_DONTWAIT);
  if (r == static_cast<ssize_t>(len)) {
    ++sent_;
    return true;
  }
  ++refused_;
  if (r < 0 && errno == ECONNREFUSED) ++peer_refused_;
  return false;
}

void UdpSender::settle() {
  int e = 0;
  socklen_t len = sizeof e;
  if (getsockopt(fd_, SOL_SOCKET, SO_ERROR, &e, &len) == 0 && e == ECONNREFUSED) ++peer_refused_;
}

}  // namespace seamstream::drivers
