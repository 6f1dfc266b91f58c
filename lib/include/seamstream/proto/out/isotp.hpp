// ISO 15765-2 (ISO-TP) in user space, for classic CAN (8-byte frames) and CAN FD (up to 64-byte
// frames): single, first and consecutive frames, flow control (CTS, WAIT, OVFLW, block size,
// STmin), the N_Bs / N_Cr timeouts, the 32-bit length escape for messages over 4095 bytes, and
// padding -- laid out as Linux's CAN_ISOTP sends and accepts them (tx_dl 8 or 64, pad 0xCC).
// Pure code with an injected clock: frames go out through a callback, come in through on_frame().
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream::proto::isotp {

/// One CAN or CAN FD frame, independent of the kernel's structs (drivers/socketcan.hpp maps them).
struct CanFrame {
  std::uint32_t id = 0;
  std::uint8_t len = 0;     ///< payload bytes: 0..8, or a CAN FD length (12, 16, 20, 24, 32, 48, 64)
  bool fd = false;
  bool brs = false;         ///< bit-rate switch (CAN FD)
  std::uint8_t data[64] = {};
};

/// The smallest valid CAN FD length >= n.
std::uint8_t fd_length(std::size_t n) noexcept;
/// Bits one frame takes on the bus, stuffing estimated (for link budgets): classic or FD.
std::uint32_t frame_bits(const CanFrame& f, bool fd_data_phase_counts_double = false) noexcept;

/// The robot link's CAN ids, one default everywhere (the CLI, docs/integrators/seamstream.dbc):
/// data frames from the scanner, flow control from the robot. A CAN FD link has its own pair, so
/// the one DBC describes both and both kinds of link can share a bus.
inline constexpr std::uint32_t kDataId = 0x6A0, kFlowId = 0x6A1, kDataIdFd = 0x6A2, kFlowIdFd = 0x6A3;

struct Config {
  std::uint32_t tx_id = kDataId;   ///< id our frames go out with
  std::uint32_t rx_id = kFlowId;   ///< id we accept (the peer's tx_id)
  bool fd = false;                 ///< CAN FD frames
  std::uint8_t tx_dl = 8;          ///< 8 (classic) or 64 (FD): the largest frame we send
  bool brs = true;                 ///< bit-rate switch on FD frames
  bool pad = true;                 ///< pad frames to their full length
  std::uint8_t pad_byte = 0xCC;
  std::uint8_t block_size = 0;     ///< BS we ask the sender for (0: no limit)
  std::uint8_t stmin = 0;          ///< STmin we ask for (raw: 0x00-0x7F ms, 0xF1-0xF9 100-900 us)
  std::uint32_t n_bs_us = 1000000; ///< sender: longest wait for a flow control frame
  std::uint32_t n_cr_us = 1000000; ///< receiver: longest wait for the next consecutive frame
  std::uint8_t max_wft = 16;       ///< WAIT frames tolerated in a row
};

/// The scanner side's config of a robot link: classic (8-byte frames, kDataId / kFlowId) or CAN FD
/// (64-byte frames with bit-rate switch, kDataIdFd / kFlowIdFd). The robot swaps tx_id and rx_id.
inline Config link_config(bool fd) noexcept {
  Config c;
  c.fd = fd;
  c.tx_dl = fd ? 64 : 8;
  c.tx_id = fd ? kDataIdFd : kDataId;
  c.rx_id = fd ? kFlowIdFd : kFlowId;
  return c;
}

using TxFn = bool (*)(void* ctx, const CanFrame& f);  ///< false: the bus refused it (retried later)
using MessageFn = void (*)(void* ctx, const std::uint8_t* msg, std::size_t len);

struct SenderStats {
  std::uint64_t messages = 0, frames = 0, fc_cts = 0, fc_wait = 0, fc_overflow = 0, timeouts = 0, wait_storms = 0,
                tx_refused = 0, unexpected = 0;
};

class Sender {
 public:
  void init(const Config& cfg, TxFn tx, void* ctx) noexcept;
  /// Starts a message (the buffer must live until done()). false when busy or len == 0.
  [[nodiscard]] bool send(const std::uint8_t* msg, std::size_t len, std::uint64_t now_us) noexcept;
  /// A frame from the bus (flow control for us; others are ignored).
  void on_frame(const CanFrame& f, std::uint64_t now_us) noexcept;
  /// Sends what STmin and the block size allow now; checks N_Bs.
  void poll(std::uint64_t now_us) noexcept;
  bool busy() const noexcept { return state_ != State::kIdle; }
  /// True once, after a message ended (sent or failed); failed() says which.
  bool failed() const noexcept { return failed_; }
  const SenderStats& stats() const noexcept { return st_; }
  /// When poll() wants to be called next (0: now or on the next frame only).
  std::uint64_t next_us() const noexcept { return next_us_; }

 private:
  enum class State : std::uint8_t { kIdle, kWaitFc, kSending };
  bool emit(CanFrame& f, std::size_t used) noexcept;
  void finish(bool ok) noexcept;
  Config cfg_{};
  TxFn tx_ = nullptr;
  void* ctx_ = nullptr;
  State state_ = State::kIdle;
  const std::uint8_t* msg_ = nullptr;
  std::size_t len_ = 0, off_ = 0;
  std::uint8_t sn_ = 0, bs_ = 0, block_left_ = 0, wft_ = 0;
  std::uint32_t stmin_us_ = 0;
  std::uint64_t deadline_us_ = 0, next_us_ = 0;
  bool failed_ = false;
  SenderStats st_{};
};

struct ReceiverStats {
  std::uint64_t messages = 0, frames = 0, wrong_sn = 0, timeouts = 0, overflows = 0, unexpected = 0, fc_sent = 0,
                bad_frames = 0;
};

class Receiver {
 public:
  /// buf: where messages are reassembled (capacity bytes, the largest message accepted). Flow
  /// control frames go out through tx(tx_ctx, ...), messages to fn(fn_ctx, ...).
  void init(const Config& cfg, std::uint8_t* buf, std::size_t capacity, TxFn tx, void* tx_ctx, MessageFn fn,
            void* fn_ctx) noexcept;
  void on_frame(const CanFrame& f, std::uint64_t now_us) noexcept;
  void poll(std::uint64_t now_us) noexcept;  ///< N_Cr
  const ReceiverStats& stats() const noexcept { return st_; }

 private:
  void flow_control(std::uint8_t status, std::uint64_t now_us) noexcept;
  // on_frame's three kinds of frame, by their PCI (f.len already checked in 1..64).
  void on_single(const CanFrame& f) noexcept;
  void on_first(const CanFrame& f, std::uint64_t now_us) noexcept;
  void on_consecutive(const CanFrame& f, std::uint64_t now_us) noexcept;
  Config cfg_{};
  std::uint8_t* buf_ = nullptr;
  std::size_t cap_ = 0, len_ = 0, got_ = 0;
  bool active_ = false;
  std::uint8_t sn_ = 0, block_left_ = 0;
  std::uint64_t deadline_us_ = 0;
  TxFn tx_ = nullptr;
  void* tx_ctx_ = nullptr;
  MessageFn fn_ = nullptr;
  void* fn_ctx_ = nullptr;
  ReceiverStats st_{};
};

}  // namespace seamstream::proto::isotp
