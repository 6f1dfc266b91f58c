// The robot link over CAN: SSRF frames as ISO-TP messages on a SocketCAN socket.
// Scanner side, a FrameTransport for FrameSink; robot side, a receiver that hands whole
// messages on. Both poll without blocking; the clock is CLOCK_MONOTONIC.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "seamstream/drivers/frame_sink.hpp"
#include "seamstream/drivers/socketcan.hpp"
#include "seamstream/proto/out/isotp.hpp"

namespace seamstream::drivers {

std::uint64_t monotonic_us();

class IsoTpTransport : public FrameTransport {
 public:
  IsoTpTransport(std::unique_ptr<CanSocket> sock, const proto::isotp::Config& cfg);
  bool send(const std::uint8_t* frame, std::size_t len) override;
  void service() override;
  bool busy() const { return tx_.busy(); }
  const proto::isotp::SenderStats& isotp() const { return tx_.stats(); }
  const CanStats& can() const { return sock_->stats(); }

 private:
  std::unique_ptr<CanSocket> sock_;
  proto::isotp::Sender tx_;
  std::vector<std::uint8_t> msg_;
};

class IsoTpMessageReceiver {
 public:
  IsoTpMessageReceiver(std::unique_ptr<CanSocket> sock, const proto::isotp::Config& cfg, std::size_t max_message,
                       proto::isotp::MessageFn fn, void* ctx);
  /// Reads what arrives within timeout_ms (then what is queued); returns frames read.
  int poll(int timeout_ms);
  const proto::isotp::ReceiverStats& isotp() const { return rx_.stats(); }
  const CanStats& can() const { return sock_->stats(); }

 private:
  std::unique_ptr<CanSocket> sock_;
  proto::isotp::Receiver rx_;
  std::vector<std::uint8_t> buf_;
};

}  // namespace seamstream::drivers
