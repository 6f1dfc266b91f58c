// SocketCAN raw sockets (CAN_RAW, CAN_RAW_FD_FRAMES) carrying isotp::CanFrame as the kernel's
// struct can_frame (16 bytes) or struct canfd_frame (72 bytes). Non-blocking; a full transmit
// queue (ENOBUFS, EAGAIN) is a refused frame, counted, never a wait. The descriptor is
// injectable: tests hand in socketpair(AF_UNIX, SOCK_SEQPACKET), which keeps frame boundaries.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "seamstream/proto/out/isotp.hpp"

namespace seamstream::drivers {

struct CanStats {
  std::uint64_t tx = 0, rx = 0, tx_refused = 0, rx_bad_size = 0, error_frames = 0, bus_off = 0;
};

class CanSocket {
 public:
  /// Opens IFACE (e.g. can0, vcan0). fd_frames: CAN FD. Null with *err set (no AF_CAN: says so).
  static std::unique_ptr<CanSocket> open(const std::string& iface, bool fd_frames, std::string* err);
  /// Adopts a descriptor carrying the kernel's frame structs (a SOCK_SEQPACKET socketpair in tests).
  static std::unique_ptr<CanSocket> adopt(int fd, bool fd_frames);
  ~CanSocket();
  bool write(const proto::isotp::CanFrame& f);
  /// One frame, waiting up to timeout_ms; false when none came. Error frames are counted, not returned.
  bool read(proto::isotp::CanFrame* f, int timeout_ms);
  const CanStats& stats() const { return st_; }
  int fd() const { return fd_; }

 private:
  CanSocket() = default;
  int fd_ = -1;
  bool fd_frames_ = false;
  CanStats st_;
};

}  // namespace seamstream::drivers
