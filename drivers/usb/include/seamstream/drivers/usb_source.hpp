// A USB profiler through libusb-1.0 (docs/usb_protocol.md): match by VID:PID and optionally serial,
// claim the vendor interface (a bound kernel driver detached), read the device's description, start
// it, and keep a pool of asynchronous bulk IN transfers in flight, all allocated at open: each
// buffer about 10 ms of data rounded up to a multiple of wMaxPacketSize (a buffer that is not invites
// LIBUSB_TRANSFER_OVERFLOW), about 200 ms in flight, at most 32 transfers (libsigrok's rule).
// Transfers are resubmitted from their callback; none is ever freed while in flight.
//
// Per status: TIMED_OUT and OVERFLOW counted and resubmitted; STALL cleared (libusb_clear_halt,
// outside the callback) and resubmitted; NO_DEVICE ends the stream, or, with reconnect on, waits for
// the same device (serial) to come back (libusb's hotplug where it has it, a look every 250 ms
// anyway) and attaches again outside any callback; after give_up_after transfers in a row with no
// data or an error the stream ends with a clear message. The bytes go through proto::usb::Deframer;
// each record's payload (an SSPF datagram) is handed on.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/proto/in/usb_stream.hpp"

struct libusb_context;
struct libusb_device;
struct libusb_device_handle;
struct libusb_transfer;

namespace seamstream::drivers {

/// Vendor requests of the interface (docs/usb_protocol.md).
enum UsbRequest : std::uint8_t { kUsbGetInfo = 0x01, kUsbStart = 0x02, kUsbStop = 0x03, kUsbSetRate = 0x04 };
inline constexpr std::size_t kUsbInfoBytes = 16;

struct UsbDeviceInfo {
  std::uint16_t vid = 0, pid = 0;
  std::string serial, product;
  std::uint8_t bus = 0, address = 0;
  std::uint16_t firmware = 0;            ///< major << 8 | minor
  std::uint16_t points_per_profile = 0;
  std::uint16_t bytes_per_profile = 0;   ///< the largest record one profile takes
  std::uint32_t profile_rate_mhz = 0;    ///< profiles a second x 1000
  std::uint16_t max_packet = 0;          ///< wMaxPacketSize of the bulk IN endpoint
  std::uint8_t endpoint = 0;
  bool described = false;                ///< GET_INFO answered with a seamstream description
  std::string why;                       ///< usb_list: why it is not described ("" when it is)
};

/// Parses a GET_INFO answer ("SSUI", version 1); false when it is not one.
bool parse_usb_info(const std::uint8_t* d, std::size_t n, UsbDeviceInfo* out);
/// Encodes one (the device side: firmware, the emulator).
void encode_usb_info(const UsbDeviceInfo& i, std::uint8_t out[kUsbInfoBytes]);

struct UsbSourceConfig {
  std::uint16_t vid = 0, pid = 0;
  std::string serial;                 ///< empty: the first match
  std::uint32_t profile_rate_mhz = 0; ///< 0: the device's; else SET_RATE before START
  std::uint32_t transfer_ms = 10, in_flight_ms = 200, max_transfers = 32;
  /// Transfers in a row that failed (an error, an overflow, a zero-length answer) before the stream
  /// ends. A timeout is not a failure: a line that pauses is normal, and a paused line only times out.
  std::uint32_t give_up_after = 100;
  std::uint32_t timeout_ms = 1000;    ///< a transfer's timeout (its bytes are kept; it is resubmitted)
  bool reconnect = true;              ///< wait for the device to come back after it went away
  /// With reconnect: how long to wait for it before the stream ends (0: for ever).
  std::uint32_t reconnect_give_up_ms = 10000;
  /// Where the source says what happens to the device (went away, came back, given up): one line,
  /// no newline. Null: stderr, as "seamstream: usb: ...".
  void (*say)(void* ctx, const std::string& line) = nullptr;
  void* say_ctx = nullptr;
};

struct UsbStats {
  std::uint64_t transfers = 0, bytes = 0, zero_length = 0, timeouts = 0, stalls = 0, overflows = 0, errors = 0;
  std::uint64_t resubmits = 0, reconnects = 0;
  std::uint64_t gone = 0;             ///< times the device went away
  std::uint64_t reconnect_give_ups = 0;  ///< 1 when it did not come back within reconnect_give_up_ms
  std::uint64_t bytes_dropped = 0;    ///< came in an overflowed or cancelled transfer: not trusted, not parsed
  std::uint64_t record_bytes = 0;     ///< in delivered records (header, payload and CRC)
  std::uint64_t bytes_held = 0;       ///< in the deframer, the start of a record not yet complete
  proto::usb::DeframerStats stream;   ///< resynchronisations, CRC errors, lost records, skipped bytes
  /// Every byte that came is in a delivered record, skipped, held, or dropped.
  bool balanced() const {
    return bytes == stream.bytes + bytes_dropped && stream.bytes == record_bytes + stream.bytes_skipped + bytes_held;
  }
};

/// Every transfer that brought bytes, as it came (for the packet dump: record --source usb:).
using UsbTapFn = void (*)(void* ctx, const std::uint8_t* data, std::size_t len, int status);

/// A record's payload handed on (valid during the call), with the record's counts.
using UsbRecordFn = void (*)(void* ctx, const proto::usb::RecordHeader& h, const std::uint8_t* payload, std::size_t len);

class UsbSource {
 public:
  /// Opens the first matching device and starts streaming. Null with *err (no device, no bulk IN
  /// endpoint, a device that answers GET_INFO with garbage, ...).
  static std::unique_ptr<UsbSource> open(const UsbSourceConfig& cfg, std::string* err);
  ~UsbSource();  ///< STOP, every transfer cancelled and reaped, then freed
  UsbSource(const UsbSource&) = delete;
  UsbSource& operator=(const UsbSource&) = delete;

  /// Handles USB events for up to timeout_ms, handing records to fn. 1: records came; 0: none yet;
  /// -1: the stream ended (*err says why).
  int poll(int timeout_ms, UsbRecordFn fn, void* ctx, std::string* err);

  void set_tap(UsbTapFn fn, void* ctx) {
    tap_ = fn;
    tap_ctx_ = ctx;
  }
  const UsbDeviceInfo& info() const { return info_; }
  /// Waiting for the device to come back: why the last attempt to attach failed ("" when attached).
  const std::string& waiting() const { return ended_; }
  UsbStats stats() const;
  std::uint32_t transfers() const { return static_cast<std::uint32_t>(pool_.size()); }
  std::size_t transfer_bytes() const { return buf_len_; }
  std::size_t pool_bytes() const { return buf_len_ * pool_.size(); }

 private:
  UsbSource() = default;
  bool attach(std::string* err);  // open, claim, describe, start, submit the pool
  void try_device(libusb_device* dev, std::string* why);
  void detach();                  // cancel, reap, release, close (the pool stays allocated)
  bool submit(libusb_transfer* t);
  static void on_transfer(libusb_transfer* t);
  static void on_record(void* c, const proto::usb::RecordHeader& h, const std::uint8_t* p, std::size_t n);

  UsbSourceConfig cfg_;
  UsbDeviceInfo info_;
  libusb_context* ctx_ = nullptr;
  libusb_device_handle* dh_ = nullptr;
  std::vector<libusb_transfer*> pool_;
  std::vector<std::unique_ptr<std::uint8_t[]>> bufs_;
  std::vector<libusb_transfer*> stalled_;
  std::size_t buf_len_ = 0;
  int in_flight_ = 0, hotplug_ = 0, iface_ = 0;
  bool gone_ = false, arrived_ = false, stopping_ = false;
  std::uint32_t failed_in_row_ = 0;
  std::uint64_t next_look_ns_ = 0, got_ = 0, gone_since_ns_ = 0;
  void tell(const std::string& line) const;
  UsbStats st_{};
  proto::usb::Deframer deframer_{&UsbSource::on_record, this};
  UsbTapFn tap_ = nullptr;
  void* tap_ctx_ = nullptr;
  UsbRecordFn fn_ = nullptr;
  void* fn_ctx_ = nullptr;
  std::string ended_;  // why the last attach attempt failed
};

/// The devices that match vid:pid (0:0 for every device of the protocol's class 0xFF interface),
/// with their descriptions where they can be opened (for `seamstream usb-list`). A device of the
/// vid:pid asked for that has no bulk IN endpoint is listed, not described, with why; *err is set
/// when libusb cannot start or cannot list the devices (the list is then empty).
std::vector<UsbDeviceInfo> usb_list(std::uint16_t vid, std::uint16_t pid, std::string* err);

}  // namespace seamstream::drivers
