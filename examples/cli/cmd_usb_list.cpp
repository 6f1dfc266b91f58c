// seamstream usb-list [--device VID:PID]: the USB profilers attached (a vendor interface with a bulk
// IN endpoint) and their descriptions (docs/usb_protocol.md).
#include "net_common.hpp"
#include "seamstream/drivers/usb_source.hpp"

namespace cli {

Command add_usb_list(CLI::App& app) {
  auto dev = std::make_shared<std::string>();
  CLI::App* c = app.add_subcommand("usb-list", "the USB profilers attached and their descriptions");
  c->add_option("--device", *dev, "only VID:PID (hex)");
  return {c, [dev] {
            unsigned vid = 0, pid = 0;
            char tail = 0;
            if (!dev->empty() && (std::sscanf(dev->c_str(), "%x:%x%c", &vid, &pid, &tail) != 2 || vid > 0xFFFF || pid > 0xFFFF))
              die("--device: give VID:PID in hex (1209:5353), not '" + *dev + "'");
            std::string err;
            const auto list = dr::usb_list(static_cast<std::uint16_t>(vid), static_cast<std::uint16_t>(pid), &err);
            if (!err.empty()) die(err, 1);
            std::size_t profilers = 0;
            for (const dr::UsbDeviceInfo& d : list) {
              if (!d.described) {  // a vendor interface, but not a seamstream profiler's description
                std::fprintf(stderr, "seamstream: usb:%04x:%04x bus %03u device %03u: not listed: %s\n", d.vid, d.pid, d.bus,
                             d.address, d.why.c_str());
                continue;
              }
              ++profilers;
              std::printf("usb:%04x:%04x  bus %03u device %03u  serial %s  %s  firmware %u.%u  %u points at %.3f profiles/s  "
                          "endpoint 0x%02x (%u-byte packets)\n",
                          d.vid, d.pid, d.bus, d.address, d.serial.empty() ? "?" : d.serial.c_str(),
                          d.product.empty() ? "?" : d.product.c_str(), d.firmware >> 8, d.firmware & 0xFF,
                          d.points_per_profile, d.profile_rate_mhz / 1000.0, d.endpoint, d.max_packet);
            }
            if (profilers == 0) std::fprintf(stderr, "seamstream: no USB profiler attached (a vendor interface with a bulk IN endpoint)\n");
            return 0;
          }};
}

}  // namespace cli
