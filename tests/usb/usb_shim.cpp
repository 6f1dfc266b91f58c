// The emulated USB profiler (usb_emu.hpp) inside an unchanged seamstream binary, for the CLI tests:
// preloaded after umockdev's own preload library,
//
//   LD_PRELOAD="libumockdev-preload.so.0 libseamstream_usb_shim.so" SEAMSTREAM_USB_EMU_SIM_MM=30 \
//     SEAMSTREAM_USB_EMU_PCAP=same.pcap seamstream run --source usb:1209:5353 ...
//
// it builds a testbed at load time with a device that streams the simulator's scan (length from
// SEAMSTREAM_USB_EMU_SIM_MM) as records, and writes the same datagrams to SEAMSTREAM_USB_EMU_PCAP
// (if set) so a test can run them through the UDP path's replay too. Test tooling only.
#include <cstdlib>
#include <memory>
#include <string>

#include "seamstream/drivers/pcap_io.hpp"
#include "usb_emu.hpp"

namespace {

std::unique_ptr<usbemu::Device> g_dev;

__attribute__((constructor)) void plug_emulated_profiler() {
  const char* mm = std::getenv("SEAMSTREAM_USB_EMU_SIM_MM");
  if (mm == nullptr) return;
  seamstream::SimWire wire;
  g_dev = std::make_unique<usbemu::Device>();
  g_dev->stream = usbemu::sim_records(static_cast<float>(std::atof(mm)), &wire);
  std::unique_ptr<seamstream::drivers::PcapWriter> pcap;
  std::string err;
  if (const char* p = std::getenv("SEAMSTREAM_USB_EMU_PCAP")) pcap = seamstream::drivers::PcapWriter::create(p, &err);
  std::uint64_t k = 0;
  for (const seamstream::SimDatagram& d : wire.dgs) {  // the same datagrams for the UDP path's replay
    if (!pcap) break;
    seamstream::drivers::Datagram dg;
    dg.ts_ns = 1000000000ull + 1000000ull * ++k;  // 1 kHz
    dg.src_ip = dg.dst_ip = 0x7F000001;
    dg.src_port = 47001;
    dg.dst_port = 47000;
    dg.data = wire.bytes.data() + d.off;
    dg.len = d.len;
    pcap->write(dg);
  }
  if (pcap) pcap->close(&err);
  g_dev->chunk = 16384;
  g_dev->plug();
}

__attribute__((destructor)) void unplug_emulated_profiler() { g_dev.reset(); }

}  // namespace
