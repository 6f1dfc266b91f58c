#include "seamstream/proto/out/isotp.hpp"

#include <cstring>

namespace seamstream::proto::isotp {

std::uint8_t fd_length(std::size_t n) noexcept {
  static const std::uint8_t kLens[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t l : kLens)
    if (l >= n) return l;
  return 64;
}

std::uint32_t frame_bits(const CanFrame& f, bool) noexcept {
  // Bus time of one frame with an 11-bit identifier in bit times, worst-case bit stuffing, the
  // 3-bit intermission included (ISO 11898-1 field layout).
  const std::uint32_t n = f.len;
  if (!f.fd) {
    // SOF, id 11, RTR, IDE, r0, DLC 4, data, CRC 15: 34 + 8n bits stuffed, at worst one stuff bit
    // every 4 after the first; then CRC delimiter, ACK slot and delimiter, EOF 7, intermission 3
    // (13, unstuffed). 8 data bytes: 135 bits.
    return 34 + 8 * n + (34 + 8 * n - 1) / 4 + 13;
  }
  // CAN FD: SOF, id 11, RRS, IDE, FDF, res, BRS, ESI, DLC 4, data: 22 + 8n bits dynamically
  // stuffed; then the stuff count (4) and the CRC (17 up to 16 data bytes, else 21) with a fixed
  // stuff bit before each 4 bits (6 or 7); CRC delimiter, ACK, ACK delimiter, EOF 7, intermission 3.
  const std::uint32_t crc = n > 16 ? 21 : 17;
  const std::uint32_t fixed_stuff = (4 + crc + 3) / 4;
  return 22 + 8 * n + (22 + 8 * n - 1) / 4 + 4 + crc + fixed_stuff + 1 + 1 + 1 + 7 + 3;
}

namespace {
std::uint32_t stmin_us(std::uint8_t raw) {
  if (raw <= 0x7F) return static_cast<std::uint32_t>(raw) * 1000u;
  if (raw >= 0xF1 && raw <= 0xF9) return static_cast<std::uint32_t>(raw - 0xF0) * 100u;
  return 127000u;  // reserved values: the longest, as ISO 15765-2 asks
}

// Length of a frame carrying `used` bytes: padded to 8 (classic) or to a valid FD length.
std::uint8_t frame_len(const Config& c, std::size_t used) {
  if (c.fd) return fd_length(used < 8 && c.pad ? 8 : used);
  return c.pad ? 8 : static_cast<std::uint8_t>(used);
}
}  // namespace

void Sender::init(const Config& cfg, TxFn tx, void* ctx) noexcept {
  cfg_ = cfg;
  if (!cfg_.fd) cfg_.tx_dl = 8;
  tx_ = tx;
  ctx_ = ctx;
  state_ = State::kIdle;
  st_ = SenderStats{};
}

bool Sender::emit(CanFrame& f, std::size_t used) noexcept {
  f.id = cfg_.tx_id;
  f.fd = cfg_.fd;
  f.brs = cfg_.fd && cfg_.brs;
  f.len = frame_len(cfg_, used);
  for (std::size_t i = used; i < f.len; ++i) f.data[i] = cfg_.pad_byte;
  if (!tx_(ctx_, f)) {
    ++st_.tx_refused;
    return false;
  }
  ++st_.frames;
  return true;
}

void Sender::finish(bool ok) noexcept {
  state_ = State::kIdle;
  failed_ = !ok;
  if (ok) ++st_.messages;
}

bool Sender::send(const std::uint8_t* msg, std::size_t len, std::uint64_t now) noexcept {
  if (state_ != State::kIdle || len == 0 || msg == nullptr || len > 0xFFFFFFFFu) return false;
  msg_ = msg;
  len_ = len;
  failed_ = false;
  CanFrame f;
  const std::size_t dl = cfg_.tx_dl;
  if (len <= 7) {
    f.data[0] = static_cast<std::uint8_t>(len);
    std::memcpy(f.data + 1, msg, len);
    if (!emit(f, 1 + len)) return false;
    finish(true);
    return true;
  }
  if (cfg_.fd && len <= dl - 2) {  // CAN FD single frame with the SF_DL escape
    f.data[0] = 0x00;
    f.data[1] = static_cast<std::uint8_t>(len);
    std::memcpy(f.data + 2, msg, len);
    if (!emit(f, 2 + len)) return false;
    finish(true);
    return true;
  }
  std::size_t head;
  if (len <= 4095) {
    f.data[0] = static_cast<std::uint8_t>(0x10 | (len >> 8));
    f.data[1] = static_cast<std::uint8_t>(len);
    head = 2;
  } else {  // 32-bit length escape
    f.data[0] = 0x10;
    f.data[1] = 0x00;
    for (int i = 0; i < 4; ++i) f.data[2 + i] = static_cast<std::uint8_t>(len >> (24 - 8 * i));
    head = 6;
  }
  const std::size_t n = dl - head;
  std::memcpy(f.data + head, msg, n);
  if (!emit(f, dl)) return false;
  off_ = n;
  sn_ = 1;
  wft_ = 0;
  state_ = State::kWaitFc;
  deadline_us_ = now + cfg_.n_bs_us;
  next_us_ = deadline_us_;
  return true;
}

void Sender::on_frame(const CanFrame& f, std::uint64_t now) noexcept {
  if (f.id != cfg_.rx_id || f.len < 1) return;
  if ((f.data[0] >> 4) != 3 || f.len < 3) {
    ++st_.unexpected;
    return;
  }
  if (state_ != State::kWaitFc) {
    ++st_.unexpected;
    return;
  }
  switch (f.data[0] & 0x0F) {
    case 0:  // CTS
      ++st_.fc_cts;
      bs_ = f.data[1];
      block_left_ = bs_;
      stmin_us_ = stmin_us(f.data[2]);
      wft_ = 0;
      state_ = State::kSending;
      next_us_ = now;
      poll(now);
      return;
    case 1:  // WAIT
      ++st_.fc_wait;
      if (++wft_ > cfg_.max_wft) {
        ++st_.wait_storms;
        finish(false);
        return;
      }
      deadline_us_ = now + cfg_.n_bs_us;
      next_us_ = deadline_us_;
      return;
    case 2:  // overflow: the receiver cannot take the message
      ++st_.fc_overflow;
      finish(false);
      return;
    default:
      ++st_.unexpected;
      return;
  }
}

void Sender::poll(std::uint64_t now) noexcept {
  if (state_ == State::kWaitFc) {
    if (now > deadline_us_) {
      ++st_.timeouts;
      finish(false);
    }
    return;
  }
  while (state_ == State::kSending && now >= next_us_) {
    CanFrame f;
    f.data[0] = static_cast<std::uint8_t>(0x20 | sn_);
    const std::size_t n = len_ - off_ < cfg_.tx_dl - 1u ? len_ - off_ : cfg_.tx_dl - 1u;
    std::memcpy(f.data + 1, msg_ + off_, n);
    if (!emit(f, 1 + n)) {
      next_us_ = now + 100;  // the bus is busy: try again shortly
      return;
    }
    off_ += n;
    sn_ = static_cast<std::uint8_t>((sn_ + 1) & 0x0F);
    if (off_ == len_) {
      finish(true);
      return;
    }
    next_us_ = now + stmin_us_;
    if (bs_ != 0 && --block_left_ == 0) {
      state_ = State::kWaitFc;
      deadline_us_ = now + cfg_.n_bs_us;
      next_us_ = deadline_us_;
      return;
    }
    if (stmin_us_ != 0) return;
  }
}

void Receiver::init(const Config& cfg, std::uint8_t* buf, std::size_t capacity, TxFn tx, void* tx_ctx, MessageFn fn,
                    void* fn_ctx) noexcept {
  cfg_ = cfg;
  buf_ = buf;
  cap_ = capacity;
  tx_ = tx;
  tx_ctx_ = tx_ctx;
  fn_ = fn;
  fn_ctx_ = fn_ctx;
  active_ = false;
  st_ = ReceiverStats{};
}

void Receiver::flow_control(std::uint8_t status, std::uint64_t) noexcept {
  CanFrame f;
  f.id = cfg_.tx_id;
  f.fd = cfg_.fd;
  f.brs = cfg_.fd && cfg_.brs;
  f.data[0] = static_cast<std::uint8_t>(0x30 | status);
  f.data[1] = cfg_.block_size;
  f.data[2] = cfg_.stmin;
  f.len = cfg_.pad ? 8 : 3;
  for (std::size_t i = 3; i < f.len; ++i) f.data[i] = cfg_.pad_byte;
  if (tx_ && tx_(tx_ctx_, f)) ++st_.fc_sent;
}

void Receiver::on_frame(const CanFrame& f, std::uint64_t now) noexcept {
  if (f.id != cfg_.rx_id) return;
  ++st_.frames;
  if (f.len < 1 || f.len > 64) {
    ++st_.bad_frames;
    return;
  }
  const std::uint8_t pci = f.data[0] >> 4;
  if (pci == 0) return on_single(f);
  if (pci == 1) return on_first(f, now);
  if (pci == 2) return on_consecutive(f, now);
  if (pci == 3) return;  // flow control: for a sender, not for us
  ++st_.bad_frames;
}

void Receiver::on_single(const CanFrame& f) noexcept {
  std::size_t len = f.data[0] & 0x0F, at = 1;
  if (len == 0) {  // CAN FD escape
    if (f.len < 2) {
      ++st_.bad_frames;
      return;
    }
    len = f.data[1];
    at = 2;
    if (len <= 7 && !f.fd) {
      ++st_.bad_frames;
      return;
    }
  }
  if (len == 0 || at + len > f.len) {
    ++st_.bad_frames;
    return;
  }
  if (active_) {
    ++st_.unexpected;  // a new message interrupts the one in progress
    active_ = false;
  }
  if (len > cap_) {
    ++st_.overflows;
    return;
  }
  std::memcpy(buf_, f.data + at, len);
  ++st_.messages;
  if (fn_) fn_(fn_ctx_, buf_, len);
}

void Receiver::on_first(const CanFrame& f, std::uint64_t now) noexcept {
  if (f.len < 8) {
    ++st_.bad_frames;
    return;
  }
  std::size_t len = (static_cast<std::size_t>(f.data[0] & 0x0F) << 8) | f.data[1], at = 2;
  if (len == 0) {
    len = static_cast<std::size_t>(f.data[2]) << 24 | static_cast<std::size_t>(f.data[3]) << 16 |
          static_cast<std::size_t>(f.data[4]) << 8 | f.data[5];
    at = 6;
    if (len <= 4095) {
      ++st_.bad_frames;
      return;
    }
  }
  if (len <= static_cast<std::size_t>(f.len) - at) {  // would have fitted a single frame
    ++st_.bad_frames;
    return;
  }
  if (active_) {
    ++st_.unexpected;
    active_ = false;
  }
  if (len > cap_) {
    ++st_.overflows;
    flow_control(2, now);
    return;
  }
  len_ = len;
  got_ = f.len - at;
  std::memcpy(buf_, f.data + at, got_);
  sn_ = 1;
  block_left_ = cfg_.block_size;
  active_ = true;
  deadline_us_ = now + cfg_.n_cr_us;
  flow_control(0, now);
}

void Receiver::on_consecutive(const CanFrame& f, std::uint64_t now) noexcept {
  if (!active_) {
    ++st_.unexpected;
    return;
  }
  if ((f.data[0] & 0x0F) != sn_) {
    ++st_.wrong_sn;
    active_ = false;  // ISO 15765-2: abort the reception
    return;
  }
  const std::size_t n = len_ - got_ < static_cast<std::size_t>(f.len - 1) ? len_ - got_ : static_cast<std::size_t>(f.len - 1);
  std::memcpy(buf_ + got_, f.data + 1, n);
  got_ += n;
  sn_ = static_cast<std::uint8_t>((sn_ + 1) & 0x0F);
  deadline_us_ = now + cfg_.n_cr_us;
  if (got_ == len_) {
    active_ = false;
    ++st_.messages;
    if (fn_) fn_(fn_ctx_, buf_, len_);
    return;
  }
  if (cfg_.block_size != 0 && --block_left_ == 0) {
    block_left_ = cfg_.block_size;
    flow_control(0, now);
  }
}

void Receiver::poll(std::uint64_t now) noexcept {
  if (active_ && now > deadline_us_) {
    ++st_.timeouts;
    active_ = false;
  }
}

}  // namespace seamstream::proto::isotp
