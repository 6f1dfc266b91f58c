// The USB packet dump: a USB profiler's bulk IN transfers as a capture file Wireshark opens, pcapng with
// the Linux usbmon link type (LINKTYPE_USB_LINUX_MMAPPED, 220: a 64-byte usbmon header, then the
// data), and reading one back -- ours, or a `tcpdump -i usbmonN` capture (classic pcap or pcapng,
// read through libpcap) -- for `run --source usbcap:FILE`.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

namespace seamstream::drivers {

inline constexpr int kLinktypeUsbLinuxMmapped = 220;
inline constexpr std::size_t kUsbmonHeader = 64;

/// One completed transfer as usbmon shows it.
struct UsbmonEvent {
  std::uint64_t ts_ns = 0;
  std::uint64_t urb_id = 0;
  char type = 'C';               ///< 'S' submitted, 'C' completed, 'E' error
  std::uint8_t xfer_type = 3;    ///< 0 isochronous, 1 interrupt, 2 control, 3 bulk
  std::uint8_t endpoint = 0x81;  ///< with the direction bit
  std::uint8_t device = 0;
  std::uint16_t bus = 0;
  std::int32_t status = 0;       ///< 0, or -errno
  const std::uint8_t* data = nullptr;
  std::size_t len = 0;
};

/// Writes pcapng: a section header, one interface of link type 220, an enhanced packet per event.
/// Every write is checked; a failed one is said by error() and nothing more is written.
class UsbmonWriter {
 public:
  static std::unique_ptr<UsbmonWriter> create(const std::string& path, std::string* err);
  ~UsbmonWriter();
  bool write(const UsbmonEvent& e);
  bool close(std::string* err);
  std::uint64_t events() const { return events_; }

 private:
  UsbmonWriter() = default;
  bool put(const void* d, std::size_t n);
  std::FILE* f_ = nullptr;
  std::string path_, error_;
  std::uint64_t events_ = 0;
};

struct UsbmonReadStats {
  std::uint64_t frames = 0, bulk_in = 0, other = 0, short_frames = 0;
  std::uint64_t claimed_more = 0;  ///< a header claiming more data than the frame carries (what is there is used)
};

/// Reads FILE (pcap or pcapng, link type 220 or 189) and hands every completed bulk IN transfer with
/// data to fn, in file order. False with *err: not a capture, another link type.
using UsbmonFn = void (*)(void* ctx, const UsbmonEvent& e);
bool read_usbmon(const std::string& path, UsbmonFn fn, void* ctx, UsbmonReadStats* st, std::string* err);

}  // namespace seamstream::drivers
