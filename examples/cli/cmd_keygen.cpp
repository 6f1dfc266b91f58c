// seamstream keygen FILE: a fresh pre-shared key for the robot link.
#include "net_common.hpp"

namespace cli {

int cmd_keygen(const Args& a) {
  check_known(a, {});
  if (a.pos.size() != 1) die("keygen needs FILE");
  std::string err;
  if (!dr::Key::generate(a.pos[0], &err)) die(err, 1);
  std::fprintf(stderr, "seamstream: wrote a 32-byte key to %s (keep it secret; give the same file to both ends)\n", a.pos[0].c_str());
  return 0;
}

}  // namespace cli
