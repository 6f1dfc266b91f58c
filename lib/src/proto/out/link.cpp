#include "seamstream/proto/out/link.hpp"

#include "seamstream/proto/out/isotp.hpp"

namespace seamstream::proto {

void LinkController::input(std::size_t points, std::uint64_t t) noexcept {
  if (!started_) {
    started_ = true;
    t0_ = t_last_ = t;
  }
  pts_window_ += static_cast<double>(points);
  const double dt = static_cast<double>(t - t0_) * 1e-9;
  if (dt >= 0.05) {  // a 50 ms window, smoothed
    const double r = pts_window_ / dt;
    in_rate_ = in_rate_ == 0 ? r : 0.7 * in_rate_ + 0.3 * r;
    pts_window_ = 0;
    t0_ = t;
  }
  t_last_ = t;
}

void LinkController::output(std::size_t bytes, std::size_t points) noexcept {
  if (points == 0) return;
  const double b = static_cast<double>(bytes) / static_cast<double>(points);
  bpp_ = 0.9 * bpp_ + 0.1 * b;
}

float LinkController::target() const noexcept {
  if (budget_ <= 0) return 0.0f;  // no budget: no control
  if (in_rate_ <= 0) return 0.01f;
  // Pay back a backlog within a quarter second.
  const double spend = headroom_ * budget_ - static_cast<double>(backlog_) * 4.0;
  double t = spend / (bpp_ * in_rate_);
  if (t < 1e-6) t = 1e-6;
  if (t > 1.0) t = 1.0;
  return static_cast<float>(t);
}

double isotp_wire_bytes(std::size_t len, unsigned tx_dl, unsigned block_size) noexcept {
  // The frames proto::isotp::Sender and Receiver put on the bus with padding on (the defaults):
  // classic frames padded to 8 bytes, CAN FD frames to at least 8 and then to a valid FD length.
  isotp::CanFrame f;
  f.fd = tx_dl > 8;
  const std::size_t dl = f.fd ? 64 : 8;
  auto length = [&](std::size_t used) {
    return f.fd ? isotp::fd_length(used < 8 ? 8 : used) : static_cast<std::uint8_t>(8);
  };
  if (len <= 7 || (f.fd && len <= dl - 2)) {
    f.len = length(len + (len <= 7 ? 1 : 2));  // single frame (CAN FD: the 2-byte escape over 7)
    return isotp::frame_bits(f) / 8.0;
  }
  const std::size_t head = len > 4095 ? 6 : 2;  // first frame: the 32-bit length escape over 4095
  f.len = static_cast<std::uint8_t>(dl);
  double bits = isotp::frame_bits(f);
  std::size_t left = len - (dl - head), cfs = 0;
  while (left > 0) {
    const std::size_t n = left < dl - 1 ? left : dl - 1;
    f.len = length(n + 1);
    bits += isotp::frame_bits(f);
    left -= n;
    ++cfs;
  }
  isotp::CanFrame fc;  // flow control from the receiver: one, then one a block
  fc.fd = f.fd;
  fc.len = 8;
  const std::size_t fcs = 1 + (block_size ? (cfs - 1) / block_size : 0);
  bits += static_cast<double>(fcs) * isotp::frame_bits(fc);
  return bits / 8.0;
}

}  // namespace seamstream::proto
