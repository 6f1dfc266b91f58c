#include "seamstream/drivers/can_link.hpp"

#include <time.h>

namespace seamstream::drivers {

namespace pi = seamstream::proto::isotp;

std::uint64_t monotonic_us() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000ull + static_cast<std::uint64_t>(ts.tv_nsec) / 1000ull;
}

IsoTpTransport::IsoTpTransport(std::unique_ptr<CanSocket> sock, const pi::Config& cfg) : sock_(std::move(sock)) {
  tx_.init(cfg, [](void* c, const pi::CanFrame& f) { return static_cast<CanSocket*>(c)->write(f); }, sock_.get());
}

bool IsoTpTransport::send(const std::uint8_t* frame, std::size_t len) {
  service();
  if (tx_.busy()) return false;
  msg_.assign(frame, frame + len);
  return tx_.send(msg_.data(), msg_.size(), monotonic_us());
}

void IsoTpTransport::service() {
  pi::CanFrame f;
  while (sock_->read(&f, 0)) tx_.on_frame(f, monotonic_us());
  tx_.poll(monotonic_us());
}

IsoTpMessageReceiver::IsoTpMessageReceiver(std::unique_ptr<CanSocket> sock, const pi::Config& cfg, std::size_t max_message,
                                           pi::MessageFn fn, void* ctx)
    : sock_(std::move(sock)), buf_(max_message) {
  rx_.init(cfg, buf_.data(), buf_.size(), [](void* c, const pi::CanFrame& f) { return static_cast<CanSocket*>(c)->write(f); },
           sock_.get(), fn, ctx);
}

int IsoTpMessageReceiver::poll(int timeout_ms) {
  int n = 0;
  pi::CanFrame f;
  while (sock_->read(&f, n == 0 ? timeout_ms : 0)) {
    rx_.on_frame(f, monotonic_us());
    ++n;
  }
  rx_.poll(monotonic_us());
  return n;
}

}  // namespace seamstream::drivers
