// An emulated USB profiler for the real libusb: a umockdev testbed device (sysfs attributes and the
// descriptors of a vendor interface with one bulk IN endpoint) whose usbfs ioctls are answered here,
// the way libusb's own tests/umockdev.c answers them (in process, libumockdev-preload linked in):
// GET_CAPABILITIES, CLAIM/RELEASE, CLEAR_HALT, SUBMITURB / REAPURB(NDELAY) / DISCARDURB. Control
// URBs get the string descriptors and the vendor requests of docs/usb_protocol.md; bulk IN URBs get
// the next bytes of `stream`, or the fault scripted for that reap. Written from the usbfs and
// libusb documentation and libusb's test, not from a device.
#pragma once

#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "seamstream/drivers/usb_source.hpp"
#include "seamstream/host/sim_wire.hpp"

namespace usbemu {

// kHalt: the endpoint halts after part of this URB's bytes came (they are in actual_length, the
// status EPIPE), and every bulk URB fails with EPIPE, no bytes, until the host's CLEAR_HALT.
enum class Fault { kNone, kStall, kOverflow, kZeroLength, kTimeout, kTruncate, kGone, kHalt };

struct Device {
  std::uint16_t vid = 0x1209, pid = 0x5353;  // pid.codes' open-source vendor ID, a test product
  std::string serial = "SS-0001", product = "seamstream emulated profiler";
  std::uint16_t max_packet = 512;
  bool bulk_endpoint = true;     // false: a descriptor without the expected endpoint
  bool garbage_info = false;     // GET_INFO answered with garbage
  seamstream::drivers::UsbDeviceInfo info;
  std::vector<std::uint8_t> stream;  // what the bulk endpoint delivers, in order
  std::vector<Fault> faults;         // by bulk reap, from 0
  std::size_t chunk = 0;             // at most this many bytes a transfer (0: what the URB takes)

  // Seen by the test (under mu).
  std::mutex mu;
  std::size_t at = 0;
  int bulk_reaps = 0, clear_halts = 0, discards = 0, disconnect_claims = 0;
  bool started = false, stopped = false, gone = false, halted = false;
  std::uint32_t rate_set = 0;

  UMockdevTestbed* tb = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  std::deque<UMockdevIoctlData*> flying, discarded, held;  // held: a URB kept back to time out
  std::string node = "/dev/bus/usb/001/002";

  Device() {
    info.firmware = 0x0102;
    info.points_per_profile = 800;
    info.bytes_per_profile = 1496;
    info.profile_rate_mhz = 1000000;  // 1 kHz
  }
  ~Device() {
    for (auto* q : {&flying, &discarded, &held})
      for (UMockdevIoctlData* d : *q) umockdev_ioctl_data_unref(d);
    if (handler) g_object_unref(handler);
    if (tb) g_object_unref(tb);
  }

  static std::string hex(const std::vector<std::uint8_t>& b) {
    static const char* k = "0123456789abcdef";
    std::string s;
    for (std::uint8_t x : b) s += k[x >> 4], s += k[x & 15];
    return s;
  }
  std::vector<std::uint8_t> descriptors() const {
    std::vector<std::uint8_t> d = {18, 1, 0x00, 0x02, 0, 0, 0, 64, static_cast<std::uint8_t>(vid), static_cast<std::uint8_t>(vid >> 8),
                                   static_cast<std::uint8_t>(pid), static_cast<std::uint8_t>(pid >> 8), 0x00, 0x01, 1, 2, 3, 1};
    const std::uint8_t eps = bulk_endpoint ? 1 : 0;
    const std::uint16_t total = static_cast<std::uint16_t>(9 + 9 + 7 * eps);
    const std::vector<std::uint8_t> cfg = {9, 2, static_cast<std::uint8_t>(total), static_cast<std::uint8_t>(total >> 8), 1, 1, 0, 0x80, 50,
                                           9, 4, 0, 0, eps, 0xFF, 0, 0, 0};
    d.insert(d.end(), cfg.begin(), cfg.end());
    if (bulk_endpoint) {
      const std::vector<std::uint8_t> ep = {7, 5, 0x81, 2, static_cast<std::uint8_t>(max_packet), static_cast<std::uint8_t>(max_packet >> 8), 0};
      d.insert(d.end(), ep.begin(), ep.end());
    }
    return d;
  }

  // The testbed and the device node; call before libusb_init.
  void plug() {
    if (tb == nullptr) {
      tb = umockdev_testbed_new();
      handler = umockdev_ioctl_base_new();
      g_signal_connect(handler, "handle-ioctl", G_CALLBACK(&Device::on_ioctl), this);
      umockdev_testbed_attach_ioctl(tb, node.c_str(), handler, nullptr);
    }
    const std::string s = "P: /devices/usb1/1-1\nN: bus/usb/001/002\nE: SUBSYSTEM=usb\nE: DRIVER=usb\nE: BUSNUM=001\nE: DEVNUM=002\n"
                          "E: DEVNAME=/dev/bus/usb/001/002\nE: DEVTYPE=usb_device\nA: bConfigurationValue=1\\n\nA: busnum=1\\n\n"
                          "A: devnum=2\\n\nA: speed=480\\n\nH: descriptors=" + hex(descriptors()) + "\n";
    GError* e = nullptr;
    umockdev_testbed_add_from_string(tb, s.c_str(), &e);
    if (e) g_error_free(e);
    std::lock_guard<std::mutex> l(mu);
    gone = false;
  }
  // The device goes away: its URBs fail with ENODEV from now on.
  void unplug() {
    {
      std::lock_guard<std::mutex> l(mu);
      gone = true;
    }
    umockdev_testbed_remove_device(tb, "/sys/devices/usb1/1-1");
  }

  static void complete_reap(UMockdevIoctlClient* c, UMockdevIoctlData* arg, UMockdevIoctlData* urb) {
    UMockdevIoctlData* p = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
    umockdev_ioctl_data_set_ptr(p, 0, urb);
    umockdev_ioctl_data_unref(p);
    umockdev_ioctl_data_unref(urb);
    umockdev_ioctl_client_complete(c, 0, 0);
  }

  // A control transfer's answer into its buffer (setup packet first); false: stall it.
  bool control(usbdevfs_urb* u) {
    auto* s = static_cast<std::uint8_t*>(u->buffer);
    const std::uint8_t type = s[0], req = s[1];
    const std::uint16_t value = static_cast<std::uint16_t>(s[2] | s[3] << 8), index = static_cast<std::uint16_t>(s[4] | s[5] << 8);
    const std::size_t len = static_cast<std::size_t>(s[6] | s[7] << 8);
    std::uint8_t* data = s + 8;
    std::vector<std::uint8_t> a;
    if (type == 0x80 && req == 6 && (value >> 8) == 3) {  // GET_DESCRIPTOR, string
      const std::uint8_t i = value & 0xFF;
      if (i == 0) a = {4, 3, 0x09, 0x04};
      else {
        const std::string& t = i == 2 ? product : (i == 3 ? serial : std::string("seamstream"));
        a = {static_cast<std::uint8_t>(2 + 2 * t.size()), 3};
        for (char ch : t) a.push_back(static_cast<std::uint8_t>(ch)), a.push_back(0);
      }
    } else if (type == 0xC0 && req == seamstream::drivers::kUsbGetInfo) {
      a.resize(seamstream::drivers::kUsbInfoBytes);
      seamstream::drivers::encode_usb_info(info, a.data());
      if (garbage_info) std::memset(a.data(), 0x5A, a.size());
    } else if (type == 0x40 && req == seamstream::drivers::kUsbStart) {
      started = true;
    } else if (type == 0x40 && req == seamstream::drivers::kUsbStop) {
      stopped = true;
    } else if (type == 0x40 && req == seamstream::drivers::kUsbSetRate) {
      rate_set = static_cast<std::uint32_t>(value) | static_cast<std::uint32_t>(index) << 16;
    } else {
      return false;
    }
    const std::size_t n = std::min(len, a.size());
    if (n != 0) std::memcpy(data, a.data(), n);
    u->actual_length = static_cast<int>(n);
    u->status = 0;
    return true;
  }

  // A bulk IN URB's bytes, or its fault. false: nothing for it yet (it stays in flight).
  bool bulk(usbdevfs_urb* u, UMockdevIoctlData* d) {
    const Fault f = bulk_reaps < static_cast<int>(faults.size()) ? faults[static_cast<std::size_t>(bulk_reaps)] : Fault::kNone;
    const std::size_t room = chunk != 0 ? std::min<std::size_t>(chunk, static_cast<std::size_t>(u->buffer_length))
                                        : static_cast<std::size_t>(u->buffer_length);
    if (halted) {  // no bytes until CLEAR_HALT, and no scripted fault used up
      u->status = -EPIPE;
      u->actual_length = 0;
      return true;
    }
    if (f == Fault::kNone && at >= stream.size()) return false;  // no data: libusb times it out
    ++bulk_reaps;
    u->status = 0;
    u->actual_length = 0;
    switch (f) {
      case Fault::kStall: u->status = -EPIPE; return true;
      case Fault::kOverflow:  // more than the buffer came: those bytes are lost to the stream
        u->status = -EOVERFLOW;
        at = std::min(stream.size(), at + room + 100);
        return true;
      case Fault::kZeroLength: return true;
      case Fault::kTimeout: held.push_back(umockdev_ioctl_data_ref(d)); return false;
      case Fault::kGone: u->status = -ENODEV; gone = true; return true;
      case Fault::kHalt: {
        const std::size_t n = std::min(room, stream.size() - at) / 3;
        std::memcpy(u->buffer, stream.data() + at, n);
        u->actual_length = static_cast<int>(n);
        at += n;
        u->status = -EPIPE;
        halted = true;
        return true;
      }
      case Fault::kTruncate: {  // half the transfer's bytes arrive, the other half is lost
        const std::size_t n = std::min(room, stream.size() - at);
        std::memcpy(u->buffer, stream.data() + at, n / 2);
        u->actual_length = static_cast<int>(n / 2);
        at += n;
        return true;
      }
      case Fault::kNone: break;
    }
    const std::size_t n = std::min(room, stream.size() - at);
    std::memcpy(u->buffer, stream.data() + at, n);
    u->actual_length = static_cast<int>(n);
    at += n;
    return true;
  }

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* c, gpointer me) {
    auto* dev = static_cast<Device*>(me);
    std::lock_guard<std::mutex> l(dev->mu);
    const gulong req = umockdev_ioctl_client_get_request(c);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(c);
    if (dev->gone && req != USBDEVFS_REAPURB && req != USBDEVFS_REAPURBNDELAY && req != USBDEVFS_DISCARDURB) {
      umockdev_ioctl_client_complete(c, -1, ENODEV);
      return TRUE;
    }
    switch (req) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
        *reinterpret_cast<guint32*>(d->data) = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                               USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        umockdev_ioctl_data_unref(d);
        umockdev_ioctl_client_complete(c, 0, 0);
        return TRUE;
      }
      case USBDEVFS_CLEAR_HALT:
        ++dev->clear_halts;
        dev->halted = false;
        [[fallthrough]];
      case USBDEVFS_DISCONNECT_CLAIM:  // claim, detaching a kernel driver (libusb's auto-detach)
        if (req == USBDEVFS_DISCONNECT_CLAIM) ++dev->disconnect_claims;
        [[fallthrough]];
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP: umockdev_ioctl_client_complete(c, 0, 0); return TRUE;
      case USBDEVFS_GETDRIVER: umockdev_ioctl_client_complete(c, -1, ENODATA); return TRUE;  // no kernel driver bound
      case USBDEVFS_SUBMITURB: {
        UMockdevIoctlData* u = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
        dev->flying.push_back(u);
        umockdev_ioctl_client_complete(c, 0, 0);
        return TRUE;
      }
      case USBDEVFS_DISCARDURB: {
        const auto* want = *reinterpret_cast<void* const*>(arg->data);
        for (auto* q : {&dev->flying, &dev->held})
          for (auto it = q->begin(); it != q->end(); ++it)
            if (reinterpret_cast<void*>((*it)->client_addr) == want) {
              dev->discarded.push_back(*it);
              q->erase(it);
              ++dev->discards;
              umockdev_ioctl_client_complete(c, 0, 0);
              return TRUE;
            }
        umockdev_ioctl_client_complete(c, -1, EINVAL);
        return TRUE;
      }
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: return dev->reap(c, arg);
      default: return FALSE;
    }
  }

  gboolean reap(UMockdevIoctlClient* c, UMockdevIoctlData* arg) {
    if (!discarded.empty()) {
      UMockdevIoctlData* d = discarded.front();
      discarded.pop_front();
      reinterpret_cast<usbdevfs_urb*>(d->data)->status = -ENOENT;
      complete_reap(c, arg, d);
      return TRUE;
    }
    for (auto it = flying.begin(); it != flying.end(); ++it) {
      UMockdevIoctlData* d = *it;
      auto* u = reinterpret_cast<usbdevfs_urb*>(d->data);
      if (gone) {
        u->status = -ENODEV;
        u->actual_length = 0;
      } else if (u->type == USBDEVFS_URB_TYPE_CONTROL) {
        if (!control(u)) u->status = -EPIPE;
      } else if (!bulk(u, d)) {
        if (!held.empty() && held.back() == d) {  // kept back to time out
          flying.erase(it);
          umockdev_ioctl_data_unref(d);
          break;
        }
        continue;
      }
      flying.erase(it);
      complete_reap(c, arg, d);
      return TRUE;
    }
    umockdev_ioctl_client_complete(c, -1, EAGAIN);
    return TRUE;
  }
};

/// The simulator's scan of length_mm as SSPF datagrams (XYZ encoding) and those as the device's
/// record stream (record k: sequence and trigger k, encoder the travel in 5 um counts).
inline std::vector<std::uint8_t> sim_records(float length_mm, seamstream::SimWire* wire_out = nullptr) {
  seamstream::SimConfig sc;
  sc.length_mm = length_mm;
  seamstream::proto::ProfileHeader h;
  h.encoding = seamstream::proto::Encoding::kXyzMicrometre;
  seamstream::SimWire w = seamstream::sim_datagrams(sc, h, seamstream::proto::kMaxDatagram);
  std::vector<std::uint8_t> s, rec(seamstream::proto::usb::kMaxRecord);
  std::uint32_t k = 0;
  for (const seamstream::SimDatagram& d : w.dgs) {
    seamstream::proto::usb::RecordHeader rh;
    rh.sequence = rh.trigger = k++;
    rh.encoder = static_cast<std::int32_t>(d.travel_um / 5);
    const std::size_t n = seamstream::proto::usb::encode_record(rh, w.bytes.data() + d.off, d.len, rec.data(), rec.size());
    s.insert(s.end(), rec.begin(), rec.begin() + static_cast<std::ptrdiff_t>(n));
  }
  if (wire_out != nullptr) *wire_out = std::move(w);
  return s;
}

/// A source on the device with the test's defaults (its VID:PID; short transfer timeouts).
inline std::unique_ptr<seamstream::drivers::UsbSource> open_source(const Device& d, std::string* err, std::uint32_t timeout_ms = 1000) {
  seamstream::drivers::UsbSourceConfig c;
  c.vid = d.vid;
  c.pid = d.pid;
  c.timeout_ms = timeout_ms;
  return seamstream::drivers::UsbSource::open(c, err);
}

}  // namespace usbemu
