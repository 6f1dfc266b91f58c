// seamstream genicam-list: every GenICam camera Aravis finds (GigE Vision discovery on every
// interface, USB3 Vision on USB): vendor, model, serial, transport, address, the id to open it by.
#include "cli_common.hpp"
#include "seamstream/drivers/genicam_source.hpp"

namespace cli {

Command add_genicam_list(CLI::App& app) {
  CLI::App* c = app.add_subcommand("genicam-list", "the GigE Vision and USB3 Vision cameras Aravis finds");
  return {c, [] {
            const auto list = seamstream::drivers::genicam_list();
            for (const auto& d : list)
              std::printf("%s:%s  vendor %s  model %s  serial %s  transport %s  address %s  id %s\n",
                          d.transport == "u3v" ? "u3v" : "gige", d.transport == "u3v" ? d.id.c_str() : d.address.c_str(),
                          d.vendor.c_str(), d.model.c_str(), d.serial.c_str(), d.transport.c_str(),
                          d.address.empty() ? "-" : d.address.c_str(), d.id.c_str());
            if (list.empty())
              std::fprintf(stderr, "seamstream: no GenICam camera found (GigE Vision discovery on every interface, USB3 Vision on USB)\n");
            return 0;
          }};
}

}  // namespace cli
