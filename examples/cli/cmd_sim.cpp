// seamstream sim OUT.ply [sim options]: a simulated T-profile scan written to a file.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/sim.hpp"

namespace cli {

int cmd_sim(const Args& a) {
  if (a.has("--udp")) return cmd_sim_udp(a);
  check_known(a, {SIM_OPTIONS, "--quiet"});
  if (a.pos.size() != 1) die("sim needs OUT.ply");
  const ss::SimConfig sc = sim_config(a);
  ss::ProfileSim sim(sc);
  std::vector<ss::io::Property> props = {{"intensity", {'F', 4}, 0}, {"label", {'U', 1}, 4}, {"sensor", {'U', 1}, 5},
                                         {"profile", {'U', 4}, 6}};
  std::string err;
  auto w = ss::io::CloudWriter::create(a.pos[0], props, &err, false);
  if (!w) die(err, 1);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<unsigned char> ex(sim.max_points() * 10);
  ss::Scanline l;
  Progress progress(!a.has("--quiet"));
  std::size_t lines = 0;
  while (sim.next(buf.data(), &l)) {
    for (std::size_t i = 0; i < l.count; ++i) {
      unsigned char* e = ex.data() + i * 10;
      std::memcpy(e, &buf[i].intensity, 4);
      e[4] = static_cast<unsigned char>(ss::sim_label(buf[i].tag));
      e[5] = static_cast<unsigned char>(ss::sim_sensor(buf[i].tag));
      const std::uint32_t seq = l.header.sequence;
      std::memcpy(e + 6, &seq, 4);
    }
    if (!w->write(buf.data(), nullptr, ex.data(), l.count, &err)) die(err, 1);
    progress.update(static_cast<double>(++lines) / static_cast<double>(sim.scanlines()), w->written());
  }
  progress.done();
  if (!w->close(&err)) die(err, 1);
  std::fprintf(stderr, "seamstream: wrote %llu points in %zu scanlines to %s\n",
               static_cast<unsigned long long>(w->written()), lines, a.pos[0].c_str());
  return 0;
}

}  // namespace cli
