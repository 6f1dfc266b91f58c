// The robot link of `seamstream run`: encoder -> bounded queue -> (budget) -> UDP or ISO-TP on CAN,
// its key and start counter, and its counters at the end of the scan (docs/robot_link.md).
#pragma once

#include "run_pipeline.hpp"

namespace cli {

struct UdpTransport : dr::FrameTransport {
  std::unique_ptr<dr::UdpSender> tx;
  bool send(const std::uint8_t* f, std::size_t n) override { return tx->send(f, n); }
};

// The robot link: encoder -> bounded queue -> (budget) -> UDP or ISO-TP on CAN.
struct RobotLink {
  std::string to;  // the --sink spec
  std::unique_ptr<dr::Key> key;
  pr::frame::EncoderConfig ec;          // as open_link set it up
  std::unique_ptr<pr::frame::Encoder> own_enc;  // open_link's; the live run's pipeline has its own
  pr::frame::Encoder* enc = nullptr;     // the one in use: own_enc, or the pipeline's (use_encoder)
  std::unique_ptr<dr::FrameSink> sink;
  UdpTransport udp_tx;
  std::unique_ptr<dr::IsoTpTransport> can_tx;
};

/// With --sink: opens the transport, loads the key, raises the start counter, and wires the
/// encoder and the sink into `pl`. Without: refuses the options that need it. Dies on an error.
void open_link(const RunOptions& o, LivePipeline& pl, RobotLink& link);
/// Sends through `enc` (the pipeline's, initialised from link.ec) instead of open_link's own.
void use_encoder(RobotLink& link, LivePipeline& pl, pr::frame::Encoder* enc);
/// End of scan on the link: the last frame out, the queue drained (at most about 2 s), its counters.
nlohmann::json close_link(RobotLink& link, LivePipeline& pl);

}  // namespace cli
