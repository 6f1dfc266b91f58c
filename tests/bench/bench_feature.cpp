// Paper 002's Tables 1 and 2 as offline data allow (scripts/bench_feature.sh; README "Feature mode"):
//   seamstream_bench_feature CLI FILE[:RATES[:UNITS]] [FILE[:RATES[:UNITS]]...]
// For each cloud and each simplification rate rho (the paper's: the fraction of points deleted,
// default 17.6,53,71.4; UNITS mm or m, the file's length unit, default mm), every method is run through the CLI as a user runs it (`CLI simplify FILE
// OUT --mode M --target-keep K`), K searched until rho is met (small clouds are too short for the
// rate controller to converge on its own), and the simplified cloud is measured against the
// original. The paper never defines its error; the one used here: for every original point the
// distance to the nearest point of the simplified cloud (a one-sided Hausdorff distance: max, mean,
// RMS), in the file's unit and as a share of the bounding box's diagonal.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/metrics.hpp"

namespace ss = seamstream;

namespace {

std::vector<ss::Point> read_cloud(const std::string& path) {
  std::string err;
  auto r = ss::io::CloudReader::open(path, &err);
  if (!r) {
    std::fprintf(stderr, "bench_feature: %s\n", err.c_str());
    std::exit(1);
  }
  std::vector<ss::Point> all, buf(65536);
  std::vector<unsigned char> ex(65536 * std::max<std::size_t>(r->info().extras_stride, 1));
  for (;;) {
    const long n = r->read(buf.data(), r->info().extras_stride ? ex.data() : nullptr, buf.size(), &err);
    if (n < 0) {
      std::fprintf(stderr, "bench_feature: %s\n", err.c_str());
      std::exit(1);
    }
    if (n == 0) break;
    for (long i = 0; i < n; ++i)
      if (std::isfinite(buf[static_cast<std::size_t>(i)].x_mm) && std::isfinite(buf[static_cast<std::size_t>(i)].y_mm) &&
          std::isfinite(buf[static_cast<std::size_t>(i)].z_mm))
        all.push_back(buf[static_cast<std::size_t>(i)]);
  }
  return all;
}

struct Run {
  double rho = 0, seconds = 0;
  std::vector<ss::Point> kept;
};

// One CLI run at keep rate k; the kept cloud and the fraction deleted.
Run simplify(const std::string& cli, const std::string& in, const std::string& units, const std::string& mode, double k,
             std::size_t n_in) {
  const std::string out = "/tmp/seamstream_bench_feature_out.ply";
  char keep[32];
  std::snprintf(keep, sizeof keep, "%.6f", k);
  const std::string cmd = "'" + cli + "' simplify '" + in + "' " + out + " --mode " + mode + " --target-keep " + keep +
                          " --units " + units + " --quiet 2>/dev/null";
  const auto t0 = std::chrono::steady_clock::now();
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "bench_feature: failed: %s\n", cmd.c_str());
    std::exit(1);
  }
  Run r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.kept = read_cloud(out);
  r.rho = 1.0 - static_cast<double>(r.kept.size()) / static_cast<double>(n_in);
  return r;
}

// The keep rate whose run deletes about rho (within half a percent): bisection on the target, the
// deleted fraction falling as it grows; the closest run wins.
Run at_rate(const std::string& cli, const std::string& in, const std::string& units, const std::string& mode, double rho,
            std::size_t n_in) {
  double k_lo = 0.0005, k_hi = 1.0, k = 1.0 - rho;
  Run best = simplify(cli, in, units, mode, k, n_in);
  Run r = best;
  for (int it = 0; it < 12 && std::fabs(r.rho - rho) > 0.005; ++it) {
    if (r.rho > rho) k_lo = k;  // deleted too much: keep more
    else k_hi = k;
    k = 0.5 * (k_lo + k_hi);
    r = simplify(cli, in, units, mode, k, n_in);
    if (std::fabs(r.rho - rho) < std::fabs(best.rho - rho)) best = r;
  }
  return best;
}

double diagonal(const std::vector<ss::Point>& p) {
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  for (const auto& q : p) {
    const float v[3] = {q.x_mm, q.y_mm, q.z_mm};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  }
  double d2 = 0;
  for (int a = 0; a < 3; ++a) d2 += static_cast<double>(hi[a] - lo[a]) * static_cast<double>(hi[a] - lo[a]);
  return std::sqrt(d2);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: seamstream_bench_feature CLI FILE[:RATE,RATE,...] ...\n");
    return 2;
  }
  const std::string cli = argv[1];
  const char* methods[] = {"feature", "bbox", "gravity", "curvature", "octree"};
  std::printf("| model | points | method | rho (deleted) | max | mean | RMS | max / diagonal | mean / diagonal | s |\n");
  // (max, mean, RMS in the file's unit)
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (int a = 2; a < argc; ++a) {
    std::string arg = argv[a], rates = "17.6,53,71.4", units = "mm";
    const auto colon = arg.find(':');
    if (colon != std::string::npos) {
      rates = arg.substr(colon + 1);
      arg = arg.substr(0, colon);
      const auto c2 = rates.find(':');
      if (c2 != std::string::npos) {
        units = rates.substr(c2 + 1);
        rates = rates.substr(0, c2);
      }
    }
    const std::vector<ss::Point> in = read_cloud(arg);
    const double diag = diagonal(in);
    const std::string name = arg.substr(arg.find_last_of('/') + 1);
    std::stringstream rs(rates);
    for (std::string r; std::getline(rs, r, ',');) {
      const double rho = std::atof(r.c_str()) / 100.0;
      for (const char* m : methods) {
        std::fprintf(stderr, "bench_feature: %s rho %.1f%% %s...\n", name.c_str(), 100 * rho, m);
        const Run run = at_rate(cli, arg, units, m, rho, in.size());
        const ss::GeometricError e = ss::geometric_error(in, run.kept);
        std::printf("| %s | %zu | %s | %.1f%% | %.4g | %.4g | %.4g | %.3f%% | %.4f%% | %.2f |\n", name.c_str(), in.size(), m,
                    100 * run.rho, e.max_mm, e.mean_mm, e.rms_mm, 100 * e.max_mm / diag, 100 * e.mean_mm / diag, run.seconds);
        std::fflush(stdout);
      }
    }
  }
  return 0;
}
