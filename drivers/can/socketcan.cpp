#include "seamstream/drivers/socketcan.hpp"

#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>

namespace seamstream::drivers {

namespace pi = seamstream::proto::isotp;

std::unique_ptr<CanSocket> CanSocket::open(const std::string& iface, bool fd_frames, std::string* err) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (err)
      *err = errno == EAFNOSUPPORT ? std::string("this kernel has no AF_CAN (SocketCAN): no CAN interface can be opened")
                                   : std::string("socket(PF_CAN): ") + std::strerror(errno);
    return nullptr;
  }
  if (fd_frames) {
    const int on = 1;
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0) {
      if (err) *err = "CAN_RAW_FD_FRAMES: " + std::string(std::strerror(errno));
      ::close(fd);
      return nullptr;
    }
  }
  const can_err_mask_t mask = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_TX_TIMEOUT;
  (void)setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask);
  const unsigned idx = if_nametoindex(iface.c_str());
  if (idx == 0) {
    if (err) *err = "no CAN interface '" + iface + "'";
    ::close(fd);
    return nullptr;
  }
  sockaddr_can a{};
  a.can_family = AF_CAN;
  a.can_ifindex = static_cast<int>(idx);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    if (err) *err = "bind " + iface + ": " + std::strerror(errno);
    ::close(fd);
    return nullptr;
  }
  return adopt(fd, fd_frames);
}

std::unique_ptr<CanSocket> CanSocket::adopt(int fd, bool fd_frames) {
  auto s = std::unique_ptr<CanSocket>(new CanSocket());
  s->fd_ = fd;
  s->fd_frames_ = fd_frames;
  const int fl = fcntl(fd, F_GETFL);
  if (fl >= 0) (void)fcntl(fd, F_SETFL, fl | O_NONBLOCK);
  return s;
}

CanSocket::~CanSocket() {
  if (fd_ >= 0) ::close(fd_);
}

bool CanSocket::write(const pi::CanFrame& f) {
  const canid_t id = f.id > CAN_SFF_MASK ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : f.id;
  ssize_t r;
  std::size_t want;
  if (f.fd) {
    canfd_frame k{};
    k.can_id = id;
    k.len = f.len;
    k.flags = f.brs ? CANFD_BRS : 0;
    std::memcpy(k.data, f.data, f.len);
    want = CANFD_MTU;
    r = ::write(fd_, &k, want);
  } else {
    can_frame k{};
    k.can_id = id;
    k.len = f.len;
    std::memcpy(k.data, f.data, f.len > 8 ? 8 : f.len);
    want = CAN_MTU;
    r = ::write(fd_, &k, want);
  }
  if (r != static_cast<ssize_t>(want)) {
    ++st_.tx_refused;  // ENOBUFS / EAGAIN: the queue is full; the caller retries
    return false;
  }
  ++st_.tx;
  return true;
}

bool CanSocket::read(pi::CanFrame* f, int timeout_ms) {
  for (;;) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    canfd_frame k{};
    const ssize_t r = ::read(fd_, &k, sizeof k);
    if (r < 0) return false;
    if (r != static_cast<ssize_t>(CAN_MTU) && r != static_cast<ssize_t>(CANFD_MTU)) {
      ++st_.rx_bad_size;
      continue;
    }
    if (k.can_id & CAN_ERR_FLAG) {
      ++st_.error_frames;
      if (k.can_id & CAN_ERR_BUSOFF) ++st_.bus_off;
      continue;
    }
    f->id = k.can_id & ((k.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
    f->fd = r == static_cast<ssize_t>(CANFD_MTU);
    f->brs = f->fd && (k.flags & CANFD_BRS);
    f->len = k.len > (f->fd ? 64 : 8) ? static_cast<std::uint8_t>(f->fd ? 64 : 8) : k.len;
    std::memcpy(f->data, k.data, f->len);
    ++st_.rx;
    return true;
  }
}

}  // namespace seamstream::drivers
