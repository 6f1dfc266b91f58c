// seamstream keygen FILE: a fresh pre-shared key for the robot link.
#include "net_common.hpp"

namespace cli {

Command add_keygen(CLI::App& app) {
  struct Options {
    std::string file;
    bool force = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand("keygen", "a fresh 32-byte pre-shared key for the robot link (hex, mode 0600)");
  c->add_option("FILE", o->file, "where to write the key (an existing file is refused)")->required();
  c->add_flag("--force", o->force, "replace an existing FILE (by a rename: a symlink is replaced, not followed)");
  return {c, [o] {
            std::string err;
            const std::string* file = &o->file;
            if (!dr::Key::generate(*file, o->force, &err)) die(err, 1);
            std::fprintf(stderr, "seamstream: wrote a 32-byte key to %s (keep it secret; give the same file to both ends)\n",
                         file->c_str());
            return 0;
          }};
}

}  // namespace cli
