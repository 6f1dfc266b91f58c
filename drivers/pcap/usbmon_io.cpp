// The USB packet dump. See usbmon_io.hpp. Formats: pcapng (IETF draft-ietf-opsawg-pcapng: section
// header, interface description, enhanced packet blocks) and the usbmon binary header of the
// kernel's Documentation/usb/usbmon.rst (the 64-byte "mmapped" form of link type 220).
#include "seamstream/drivers/usbmon_io.hpp"

#include <pcap/pcap.h>

#include <cstring>
#include <vector>

#include "seamstream/core/bytes.hpp"

namespace seamstream::drivers {

namespace {
// usbmon's header, little endian (the capturing host's order; every host we run on is).
void usbmon_header(const UsbmonEvent& e, std::uint8_t h[kUsbmonHeader]) {
  std::memset(h, 0, kUsbmonHeader);
  le::put64(h + 0, e.urb_id);
  h[8] = static_cast<std::uint8_t>(e.type);
  h[9] = e.xfer_type;
  h[10] = e.endpoint;
  h[11] = e.device;
  le::put16(h + 12, e.bus);
  h[14] = '-';                           // flag_setup: no setup packet
  h[15] = e.len != 0 ? 0 : '<';          // flag_data: 0 when data follows
  le::put64(h + 16, e.ts_ns / 1000000000ull);
  le::put32(h + 24, static_cast<std::uint32_t>((e.ts_ns % 1000000000ull) / 1000ull));
  le::put32(h + 28, static_cast<std::uint32_t>(e.status));
  le::put32(h + 32, static_cast<std::uint32_t>(e.len));  // length
  le::put32(h + 36, static_cast<std::uint32_t>(e.len));  // len_cap
}
}  // namespace

std::unique_ptr<UsbmonWriter> UsbmonWriter::create(const std::string& path, std::string* err) {
  std::unique_ptr<UsbmonWriter> w(new UsbmonWriter());
  w->path_ = path;
  w->f_ = std::fopen(path.c_str(), "wb");
  if (w->f_ == nullptr) {
    *err = path + ": cannot create: " + std::strerror(errno);
    return nullptr;
  }
  std::uint8_t shb[28];
  le::put32(shb + 0, 0x0A0D0D0Au);  // section header block
  le::put32(shb + 4, 28);
  le::put32(shb + 8, 0x1A2B3C4Du);  // byte-order magic
  le::put16(shb + 12, 1);
  le::put16(shb + 14, 0);
  le::put64(shb + 16, ~std::uint64_t{0});  // section length unknown
  le::put32(shb + 24, 28);
  std::uint8_t idb[20];
  le::put32(idb + 0, 1);  // interface description block
  le::put32(idb + 4, 20);
  le::put16(idb + 8, kLinktypeUsbLinuxMmapped);
  le::put16(idb + 10, 0);
  le::put32(idb + 12, 0);  // snaplen: no limit
  le::put32(idb + 16, 20);
  if (!w->put(shb, sizeof shb) || !w->put(idb, sizeof idb)) {
    *err = w->error_;
    return nullptr;
  }
  return w;
}

bool UsbmonWriter::put(const void* d, std::size_t n) {
  if (!error_.empty()) return false;
  if (std::fwrite(d, 1, n, f_) != n) {
    error_ = path_ + ": write failed: " + std::strerror(errno);
    return false;
  }
  return true;
}

bool UsbmonWriter::write(const UsbmonEvent& e) {
  const std::size_t cap = kUsbmonHeader + e.len, pad = (4 - cap % 4) % 4, total = 28 + cap + pad + 4;
  std::uint8_t b[28];
  le::put32(b + 0, 6);  // enhanced packet block
  le::put32(b + 4, static_cast<std::uint32_t>(total));
  le::put32(b + 8, 0);  // interface 0
  const std::uint64_t us = e.ts_ns / 1000ull;  // the default resolution: microseconds
  le::put32(b + 12, static_cast<std::uint32_t>(us >> 32));
  le::put32(b + 16, static_cast<std::uint32_t>(us));
  le::put32(b + 20, static_cast<std::uint32_t>(cap));
  le::put32(b + 24, static_cast<std::uint32_t>(cap));
  std::uint8_t h[kUsbmonHeader];
  usbmon_header(e, h);
  const std::uint8_t zero[4] = {0, 0, 0, 0};
  std::uint8_t t[4];
  le::put32(t, static_cast<std::uint32_t>(total));
  const bool ok = put(b, sizeof b) && put(h, sizeof h) && (e.len == 0 || put(e.data, e.len)) && put(zero, pad) && put(t, 4);
  if (ok) ++events_;
  return ok;
}

bool UsbmonWriter::close(std::string* err) {
  if (f_ == nullptr) return error_.empty();
  if (std::fclose(f_) != 0 && error_.empty()) error_ = path_ + ": " + std::strerror(errno);
  f_ = nullptr;
  if (!error_.empty()) *err = error_;
  return error_.empty();
}

UsbmonWriter::~UsbmonWriter() {
  if (f_ != nullptr) std::fclose(f_);
}

bool read_usbmon(const std::string& path, UsbmonFn fn, void* ctx, UsbmonReadStats* st, std::string* err) {
  char e[PCAP_ERRBUF_SIZE] = {};
  pcap_t* p = pcap_open_offline(path.c_str(), e);
  if (p == nullptr) {
    *err = path + ": " + e;
    return false;
  }
  const int dlt = pcap_datalink(p);
  const std::size_t hdr = dlt == kLinktypeUsbLinuxMmapped ? 64 : (dlt == 189 ? 48 : 0);
  if (hdr == 0) {
    pcap_close(p);
    *err = path + ": link type " + std::to_string(dlt) + " is not usbmon (220 or 189): capture with tcpdump -i usbmonN or record --source usb:";
    return false;
  }
  pcap_pkthdr* ph = nullptr;
  const u_char* d = nullptr;
  int r;
  while ((r = pcap_next_ex(p, &ph, &d)) == 1) {
    ++st->frames;
    if (ph->caplen < hdr) {
      ++st->short_frames;
      continue;
    }
    UsbmonEvent ev;
    ev.urb_id = le::u64(d);
    ev.type = static_cast<char>(d[8]);
    ev.xfer_type = d[9];
    ev.endpoint = d[10];
    ev.device = d[11];
    ev.bus = le::u16(d + 12);
    ev.ts_ns = static_cast<std::uint64_t>(ph->ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ph->ts.tv_usec) * 1000ull;
    ev.status = static_cast<std::int32_t>(le::u32(d + 28));
    const std::size_t len_cap = le::u32(d + 36);
    ev.data = d + hdr;
    ev.len = std::min<std::size_t>(len_cap, ph->caplen - hdr);  // never past what the file holds
    if (len_cap > ph->caplen - hdr) ++st->claimed_more;
    if (ev.type == 'C' && ev.xfer_type == 3 && (ev.endpoint & 0x80) && ev.len != 0) {
      ++st->bulk_in;
      fn(ctx, ev);
    } else {
      ++st->other;
    }
  }
  const bool ok = r == PCAP_ERROR_BREAK || r == -2;
  if (!ok) *err = path + ": " + pcap_geterr(p);
  pcap_close(p);
  return ok;
}

}  // namespace seamstream::drivers
