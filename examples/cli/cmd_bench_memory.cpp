// seamstream bench-memory [--scale N] [--target-keep F] [sim options]: the pipeline's peak RSS must
// not grow with the scan's length. Also the workload under callgrind for instructions per point.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"

namespace cli {
namespace {
void discard(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(ctx) += n; }
}  // namespace

int cmd_bench_memory(const Args& a) {
  check_known(a, {"--scale", "--target-keep", SIM_OPTIONS});
  const double scale = num(a, "--scale", 1);
  if (!(scale > 0)) die("--scale must be positive");
  ss::SimConfig sc = sim_config(a);
  sc.length_mm = static_cast<float>(sc.length_mm * scale);
  ss::ProfileSim sim(sc);
  ss::Config cfg;
  cfg.target_keep = static_cast<float>(num(a, "--target-keep", 0));
  if (!(cfg.target_keep >= 0 && cfg.target_keep <= 1)) die("--target-keep must be within 0..1");
  const ss::Budget bud = ss::budget_for_sim(sc);
  std::uint64_t kept = 0;
  std::string err;
  auto h = ss::Harness::make(cfg, bud, &err, discard, &kept);
  if (!h) die(err);
  ss::Simplifier* s = &h->stage();
  const std::size_t need = s->state_bytes();
  std::vector<ss::Point> buf(sim.max_points());
  ss::Scanline l;
  while (sim.next(buf.data(), &l)) (void)s->push(l);
  (void)s->flush();
  const nlohmann::json j = {{"scale", scale}, {"points_in", s->stats().points_in}, {"points_out", kept},
                            {"state_bytes", need}, {"peak_rss_mib", peak_rss_mib()}, {"balanced", s->stats().balanced()}};
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

}  // namespace cli
