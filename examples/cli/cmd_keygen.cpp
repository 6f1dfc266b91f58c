// seamstream keygen FILE: a fresh pre-shared key for the robot link.
#include "net_common.hpp"

namespace cli {

Command add_keygen(CLI::App& app) {
  auto file = std::make_shared<std::string>();
  CLI::App* c = app.add_subcommand("keygen", "a fresh 32-byte pre-shared key for the robot link (hex)");
  c->add_option("FILE", *file, "where to write the key")->required();
  return {c, [file] {
            std::string err;
            if (!dr::Key::generate(*file, &err)) die(err, 1);
            std::fprintf(stderr, "seamstream: wrote a 32-byte key to %s (keep it secret; give the same file to both ends)\n",
                         file->c_str());
            return 0;
          }};
}

}  // namespace cli
