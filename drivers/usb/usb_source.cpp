// A USB profiler through libusb. See usb_source.hpp and docs/usb_protocol.md.
#include "seamstream/drivers/usb_source.hpp"

#include <libusb.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "seamstream/core/bytes.hpp"

namespace seamstream::drivers {

namespace {
constexpr std::uint8_t kInfoMagic[4] = {'S', 'S', 'U', 'I'};
constexpr std::uint8_t kVendorIn = 0xC0;   // device to host, vendor, device recipient
constexpr std::uint8_t kVendorOut = 0x40;  // host to device, vendor, device recipient

std::uint64_t mono_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::uint64_t>(t.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(t.tv_nsec);
}
std::string usb_error(int e) { return std::string(libusb_error_name(e)) + " (" + libusb_strerror(e) + ")"; }
std::string hex4(std::uint16_t v) {
  char b[8];
  std::snprintf(b, sizeof b, "%04x", v);
  return b;
}

// The vendor interface (class 0xFF) and its first bulk IN endpoint.
bool find_endpoint(libusb_device* dev, int* iface, std::uint8_t* ep, std::uint16_t* max_packet) {
  libusb_config_descriptor* cfg = nullptr;
  if (libusb_get_active_config_descriptor(dev, &cfg) != 0 && libusb_get_config_descriptor(dev, 0, &cfg) != 0) return false;
  bool found = false;
  for (int i = 0; i < cfg->bNumInterfaces && !found; ++i) {
    const libusb_interface& it = cfg->interface[i];
    for (int a = 0; a < it.num_altsetting && !found; ++a) {
      const libusb_interface_descriptor& d = it.altsetting[a];
      if (d.bInterfaceClass != LIBUSB_CLASS_VENDOR_SPEC) continue;
      for (int e = 0; e < d.bNumEndpoints && !found; ++e) {
        const libusb_endpoint_descriptor& x = d.endpoint[e];
        if ((x.bEndpointAddress & LIBUSB_ENDPOINT_IN) && (x.bmAttributes & 3) == LIBUSB_TRANSFER_TYPE_BULK) {
          *iface = d.bInterfaceNumber;
          *ep = x.bEndpointAddress;
          *max_packet = x.wMaxPacketSize;
          found = true;
        }
      }
    }
  }
  libusb_free_config_descriptor(cfg);
  return found;
}

std::string string_of(libusb_device_handle* h, std::uint8_t index) {
  if (index == 0) return "";
  unsigned char s[256];
  const int n = libusb_get_string_descriptor_ascii(h, index, s, sizeof s);
  return n > 0 ? std::string(reinterpret_cast<char*>(s), static_cast<std::size_t>(n)) : std::string();
}
}  // namespace

bool parse_usb_info(const std::uint8_t* d, std::size_t n, UsbDeviceInfo* out) {
  if (n < kUsbInfoBytes || std::memcmp(d, kInfoMagic, 4) != 0 || d[4] != 1) return false;
  out->firmware = le::u16(d + 6);
  out->points_per_profile = le::u16(d + 8);
  out->bytes_per_profile = le::u16(d + 10);
  out->profile_rate_mhz = le::u32(d + 12);
  return out->bytes_per_profile != 0 && out->bytes_per_profile <= proto::usb::kMaxRecord;
}

void encode_usb_info(const UsbDeviceInfo& i, std::uint8_t out[kUsbInfoBytes]) {
  std::memcpy(out, kInfoMagic, 4);
  out[4] = 1;
  out[5] = 0;
  le::put16(out + 6, i.firmware);
  le::put16(out + 8, i.points_per_profile);
  le::put16(out + 10, i.bytes_per_profile);
  le::put32(out + 12, i.profile_rate_mhz);
}

std::unique_ptr<UsbSource> UsbSource::open(const UsbSourceConfig& cfg, std::string* err) {
  std::unique_ptr<UsbSource> s(new UsbSource());
  s->cfg_ = cfg;
  const int e = libusb_init(&s->ctx_);
  if (e != 0) {
    s->ctx_ = nullptr;
    *err = "libusb: " + usb_error(e);
    return nullptr;
  }
  if (!s->attach(err)) return nullptr;
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    // The callback only notes an arrival: the attaching is done in poll(), outside any callback.
    (void)libusb_hotplug_register_callback(
        s->ctx_, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED, LIBUSB_HOTPLUG_NO_FLAGS, cfg.vid, cfg.pid, LIBUSB_HOTPLUG_MATCH_ANY,
        [](libusb_context*, libusb_device*, libusb_hotplug_event, void* me) {
          static_cast<UsbSource*>(me)->arrived_ = true;
          return 0;
        },
        s.get(), &s->hotplug_);
  }
  return s;
}

// One candidate device: matched, opened, claimed, described and started, or *why says what stopped it
// (its handle let go again).
void UsbSource::try_device(libusb_device* dev, std::string* why_out) {
  std::string& why = *why_out;
  libusb_device_descriptor dd{};
  if (libusb_get_device_descriptor(dev, &dd) != 0 || dd.idVendor != cfg_.vid || dd.idProduct != cfg_.pid) return;
  int iface = 0;
  std::uint8_t ep = 0;
  std::uint16_t mps = 0;
  if (!find_endpoint(dev, &iface, &ep, &mps) || mps == 0) {
    why = "no bulk IN endpoint on a vendor-specific (0xFF) interface: not a seamstream profiler";
    return;
  }
  libusb_device_handle* h = nullptr;
  const int oe = libusb_open(dev, &h);
  if (oe != 0) {
    why = "cannot open it: " + usb_error(oe) + (oe == LIBUSB_ERROR_ACCESS ? " (a udev rule giving access?)" : "");
    return;
  }
  const std::string serial = string_of(h, dd.iSerialNumber);
  if (!cfg_.serial.empty() && serial != cfg_.serial) {
    libusb_close(h);
    why = "no device with serial " + cfg_.serial;
    return;
  }
  (void)libusb_set_auto_detach_kernel_driver(h, 1);
  const int ce = libusb_claim_interface(h, iface);
  if (ce != 0) {
    libusb_close(h);
    why = "cannot claim interface " + std::to_string(iface) + ": " + usb_error(ce);
    return;
  }
  std::uint8_t raw[64];
  const int got = libusb_control_transfer(h, kVendorIn, kUsbGetInfo, 0, 0, raw, sizeof raw, 1000);
  UsbDeviceInfo inf;
  if (got < 0 || !parse_usb_info(raw, static_cast<std::size_t>(got), &inf)) {
    libusb_release_interface(h, iface);
    libusb_close(h);
    why = got < 0 ? "GET_INFO failed: " + usb_error(got) : "its GET_INFO answer is not a seamstream description (" +
                                                              std::to_string(got) + " bytes)";
    return;
  }
  inf.vid = dd.idVendor;
  inf.pid = dd.idProduct;
  inf.serial = serial;
  inf.product = string_of(h, dd.iProduct);
  inf.bus = libusb_get_bus_number(dev);
  inf.address = libusb_get_device_address(dev);
  inf.max_packet = mps;
  inf.endpoint = ep;
  if (cfg_.profile_rate_mhz != 0) {
    const int re = libusb_control_transfer(h, kVendorOut, kUsbSetRate, static_cast<std::uint16_t>(cfg_.profile_rate_mhz & 0xFFFF),
                                           static_cast<std::uint16_t>(cfg_.profile_rate_mhz >> 16), nullptr, 0, 1000);
    if (re == 0) inf.profile_rate_mhz = cfg_.profile_rate_mhz;
  }
  const int se = libusb_control_transfer(h, kVendorOut, kUsbStart, 0, 0, nullptr, 0, 1000);
  if (se < 0) {
    libusb_release_interface(h, iface);
    libusb_close(h);
    why = "START failed: " + usb_error(se);
    return;
  }
  info_ = inf;
  iface_ = iface;
  dh_ = h;
}

bool UsbSource::attach(std::string* err) {
  const std::string name = hex4(cfg_.vid) + ":" + hex4(cfg_.pid) + (cfg_.serial.empty() ? "" : ",serial=" + cfg_.serial);
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx_, &list);
  if (n < 0) {
    *err = "usb: " + usb_error(static_cast<int>(n));
    return false;
  }
  std::string why = "no such device (is it connected? seamstream usb-list shows what is)";
  for (ssize_t i = 0; i < n && dh_ == nullptr; ++i) try_device(list[i], &why);
  libusb_free_device_list(list, 1);
  if (dh_ == nullptr) {
    *err = "usb:" + name + ": " + why;
    return false;
  }
  // The pool, once: about transfer_ms of data a buffer, a whole number of packets; in_flight_ms of
  // buffers, 2 to max_transfers of them.
  if (pool_.empty()) {
    const double rate = info_.profile_rate_mhz != 0 ? info_.profile_rate_mhz / 1000.0 : 1000.0;
    const double want = rate * info_.bytes_per_profile * cfg_.transfer_ms / 1000.0;
    const std::size_t mps = info_.max_packet;
    buf_len_ = std::max<std::size_t>(1, static_cast<std::size_t>(want / static_cast<double>(mps)) + 1) * mps;
    const std::uint32_t count = std::clamp<std::uint32_t>((cfg_.in_flight_ms + cfg_.transfer_ms - 1) / std::max(1u, cfg_.transfer_ms), 2u,
                                                          std::clamp(cfg_.max_transfers, 2u, 32u));
    for (std::uint32_t k = 0; k < count; ++k) {
      bufs_.emplace_back(new std::uint8_t[buf_len_]);
      libusb_transfer* t = libusb_alloc_transfer(0);
      if (t == nullptr) {
        *err = "usb: no memory for the transfer pool";
        return false;
      }
      pool_.push_back(t);
    }
    stalled_.reserve(pool_.size());  // no allocation in the stream, even when every transfer stalls
  }
  gone_ = false;
  failed_in_row_ = 0;
  for (std::size_t k = 0; k < pool_.size(); ++k) {
    libusb_fill_bulk_transfer(pool_[k], dh_, info_.endpoint, bufs_[k].get(), static_cast<int>(buf_len_), &UsbSource::on_transfer,
                              this, cfg_.timeout_ms);
    if (!submit(pool_[k])) {
      *err = "usb:" + name + ": the first transfers could not be submitted";
      detach();  // those in flight cancelled and reaped, the device let go
      return false;
    }
  }
  ended_.clear();
  return true;
}

bool UsbSource::submit(libusb_transfer* t) {
  if (stopping_ || gone_) return false;
  const int e = libusb_submit_transfer(t);
  if (e == 0) {
    ++in_flight_;
    return true;
  }
  if (e == LIBUSB_ERROR_NO_DEVICE) gone_ = true;
  else ++st_.errors;
  return false;
}

void UsbSource::tell(const std::string& line) const {
  if (cfg_.say != nullptr) cfg_.say(cfg_.say_ctx, line);
  else std::fprintf(stderr, "seamstream: usb: %s\n", line.c_str());
}

void UsbSource::on_record(void* c, const proto::usb::RecordHeader& h, const std::uint8_t* p, std::size_t n) {
  auto* s = static_cast<UsbSource*>(c);
  ++s->got_;
  s->st_.record_bytes += proto::usb::kHeader + n + proto::usb::kTrailer;
  if (s->fn_ != nullptr) s->fn_(s->fn_ctx_, h, p, n);
}

void UsbSource::on_transfer(libusb_transfer* t) {
  auto* s = static_cast<UsbSource*>(t->user_data);
  --s->in_flight_;
  bool again = true;
  const auto n = static_cast<std::size_t>(std::max(t->actual_length, 0));
  s->st_.bytes += n;
  // libusb's actual_length is valid whatever the status: a transfer split into several URBs can
  // end in STALL or ERROR after some of them brought bytes. Those bytes are the stream's (the
  // deframer checks each record's CRC), except an overflow's (the device sent more than asked:
  // their order is not to be trusted) and a cancelled transfer's (stopping, or the device gone).
  const auto keep = [&] {
    if (n == 0) return;
    if (s->tap_ != nullptr) s->tap_(s->tap_ctx_, t->buffer, n, 0);
    s->deframer_.push(t->buffer, n);
  };
  switch (t->status) {
    case LIBUSB_TRANSFER_COMPLETED:
    case LIBUSB_TRANSFER_TIMED_OUT:  // a timed-out transfer may still have brought bytes
      ++s->st_.transfers;
      if (t->status == LIBUSB_TRANSFER_TIMED_OUT) ++s->st_.timeouts;  // a paused line: not a failure
      if (n == 0 && t->status == LIBUSB_TRANSFER_COMPLETED) {
        ++s->st_.zero_length;
        ++s->failed_in_row_;
      }
      if (n != 0) s->failed_in_row_ = 0;
      keep();
      break;
    case LIBUSB_TRANSFER_OVERFLOW:  // the device sent more than the buffer: its bytes are not trusted
      ++s->st_.overflows;
      ++s->failed_in_row_;
      s->st_.bytes_dropped += n;
      break;
    case LIBUSB_TRANSFER_STALL:  // its bytes kept; cleared in poll(), outside the callback, then resubmitted
      ++s->st_.stalls;
      keep();
      s->stalled_.push_back(t);
      again = false;
      break;
    case LIBUSB_TRANSFER_NO_DEVICE:
      s->st_.bytes_dropped += n;
      s->gone_ = true;
      again = false;
      break;
    case LIBUSB_TRANSFER_CANCELLED:
      s->st_.bytes_dropped += n;
      again = false;
      break;
    default:  // LIBUSB_TRANSFER_ERROR
      ++s->st_.errors;
      ++s->failed_in_row_;
      keep();
      break;
  }
  if (again && s->submit(t)) ++s->st_.resubmits;
}

int UsbSource::poll(int timeout_ms, UsbRecordFn fn, void* ctx, std::string* err) {
  fn_ = fn;
  fn_ctx_ = ctx;
  got_ = 0;
  timeval tv{timeout_ms / 1000, static_cast<suseconds_t>(timeout_ms % 1000) * 1000};
  if (dh_ == nullptr) {  // waiting for the device to come back
    const std::uint64_t now = mono_ns();
    if (arrived_ || now >= next_look_ns_) {
      arrived_ = false;
      next_look_ns_ = now + 250000000ull;
      std::string why;
      if (attach(&why)) {
        ++st_.reconnects;
        tell("the device is back after " + std::to_string((now - gone_since_ns_) / 1000000ull) + " ms (reconnect " +
             std::to_string(st_.reconnects) + ")");
        return 0;
      }
      ended_ = why;  // the last reason it could not attach again
    }
    if (cfg_.reconnect_give_up_ms != 0 && now - gone_since_ns_ >= std::uint64_t{cfg_.reconnect_give_up_ms} * 1000000ull) {
      ++st_.reconnect_give_ups;
      *err = "the device went away and did not come back within " + std::to_string(cfg_.reconnect_give_up_ms) + " ms (" +
             ended_ + "): giving up";
      ended_ = *err;
      return -1;
    }
    timeval shortly{0, static_cast<suseconds_t>(std::min(timeout_ms, 50)) * 1000};
    (void)libusb_handle_events_timeout_completed(ctx_, &shortly, nullptr);
    return 0;
  }
  (void)libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
  if (!stalled_.empty() && !gone_) {
    (void)libusb_clear_halt(dh_, info_.endpoint);
    for (libusb_transfer* t : stalled_)  // submitting calls no callback: stalled_ stays as it is meanwhile
      if (submit(t)) ++st_.resubmits;
    stalled_.clear();
  }
  if (gone_) {
    detach();
    deframer_.reset();
    ++st_.gone;
    gone_since_ns_ = mono_ns();
    if (!cfg_.reconnect) {
      *err = "the device was unplugged (LIBUSB_TRANSFER_NO_DEVICE); reconnect is off";
      ended_ = *err;
      return -1;
    }
    tell("the device went away; waiting " +
         (cfg_.reconnect_give_up_ms ? "up to " + std::to_string(cfg_.reconnect_give_up_ms) + " ms" : std::string("for ever")) +
         " for it to come back");
    ended_ = "went away";
    next_look_ns_ = gone_since_ns_ + 250000000ull;
    return got_ != 0 ? 1 : 0;
  }
  if (failed_in_row_ >= cfg_.give_up_after) {
    *err = std::to_string(failed_in_row_) + " transfers in a row brought no data or failed (" + std::to_string(st_.zero_length) +
           " zero-length, " + std::to_string(st_.overflows) + " overflows, " + std::to_string(st_.errors) +
           " errors; timeouts do not count): is the device streaming? giving up";
    ended_ = *err;
    return -1;
  }
  return got_ != 0 ? 1 : 0;
}

// Every transfer cancelled and reaped (never freed in flight), then the interface and the handle.
void UsbSource::detach() {
  if (dh_ == nullptr) return;
  for (libusb_transfer* t : pool_) (void)libusb_cancel_transfer(t);
  const std::uint64_t until = mono_ns() + 2000000000ull;
  while (in_flight_ > 0 && mono_ns() < until) {
    timeval tv{0, 50000};
    (void)libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
  }
  stalled_.clear();
  (void)libusb_release_interface(dh_, iface_);
  libusb_close(dh_);
  dh_ = nullptr;
}

UsbSource::~UsbSource() {
  if (ctx_ == nullptr) return;
  if (dh_ != nullptr && !gone_) (void)libusb_control_transfer(dh_, kVendorOut, kUsbStop, 0, 0, nullptr, 0, 200);
  stopping_ = true;
  detach();
  if (hotplug_ != 0) libusb_hotplug_deregister_callback(ctx_, hotplug_);
  if (in_flight_ == 0)
    for (libusb_transfer* t : pool_) libusb_free_transfer(t);
  // else: a backend that never reaped them; leaking them is safer than freeing memory in flight
  libusb_exit(ctx_);
}

UsbStats UsbSource::stats() const {
  UsbStats s = st_;
  s.stream = deframer_.stats();
  // What the deframer holds: pushed, not in a record, not skipped (the start of the next record).
  s.bytes_held = s.stream.bytes - s.record_bytes - s.stream.bytes_skipped;
  return s;
}

std::vector<UsbDeviceInfo> usb_list(std::uint16_t vid, std::uint16_t pid, std::string* err) {
  std::vector<UsbDeviceInfo> out;
  libusb_context* ctx = nullptr;
  const int e = libusb_init(&ctx);
  if (e != 0) {
    *err = "libusb: " + usb_error(e);
    return out;
  }
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  if (n < 0) *err = "libusb_get_device_list: " + usb_error(static_cast<int>(n)) + " (no device could be listed)";
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor dd{};
    if (libusb_get_device_descriptor(list[i], &dd) != 0) continue;
    if ((vid != 0 || pid != 0) && (dd.idVendor != vid || dd.idProduct != pid)) continue;
    UsbDeviceInfo inf;
    inf.vid = dd.idVendor;
    inf.pid = dd.idProduct;
    inf.bus = libusb_get_bus_number(list[i]);
    inf.address = libusb_get_device_address(list[i]);
    int iface = 0;
    if (!find_endpoint(list[i], &iface, &inf.endpoint, &inf.max_packet)) {
      // Listing everything (no VID:PID), most devices are not profilers: left out. A device of the
      // VID:PID asked for is listed, as unusable, rather than omitted without a word.
      if (vid == 0 && pid == 0) continue;
      inf.why = "no bulk IN endpoint on a vendor interface: not usable as a profiler";
      out.push_back(inf);
      continue;
    }
    libusb_device_handle* h = nullptr;
    if (libusb_open(list[i], &h) == 0) {
      inf.serial = string_of(h, dd.iSerialNumber);
      inf.product = string_of(h, dd.iProduct);
      std::uint8_t raw[64];
      const int got = libusb_control_transfer(h, kVendorIn, kUsbGetInfo, 0, 0, raw, sizeof raw, 500);
      inf.described = got > 0 && parse_usb_info(raw, static_cast<std::size_t>(got), &inf);
      if (!inf.described)
        inf.why = got < 0 ? "GET_INFO failed: " + usb_error(got)
                          : "its GET_INFO answer (" + std::to_string(got) + " bytes) is not a seamstream description";
      libusb_close(h);
    } else {
      inf.why = "cannot open it (a udev rule giving access?)";
    }
    out.push_back(inf);
  }
  if (n >= 0) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return out;
}

}  // namespace seamstream::drivers
