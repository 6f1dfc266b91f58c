// Registration figures (scripts/bench_register.sh; README "Registration and inspection"):
//   seamstream_bench_register range [NAME [TRIALS]] accuracy of sac-ia+icp over the simulator's range, scan onto the nominal
//                                         [TRIALS] (NAME: only the cases whose name contains it; 3 trials)
//   seamstream_bench_register iterations  paper 003's Table 5 and 6 shape: error and time against iterations
//   seamstream_bench_register pair DIR [BUNNY.pcd]  writes DIR/source.pcd and DIR/target.pcd (metres), and
//                                         the bunny and a moved copy, for the time against PCL
// Every case is a simulated scan (tilt and warp 0, so its frame is the nominal's: the truth is the
// transform the bench applies), turned and moved at random by up to 30 degrees and 50 mm.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "seamstream/core/rng.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/inspect.hpp"
#include "seamstream/host/registration.hpp"
#include "seamstream/host/sim.hpp"

namespace ss = seamstream;
namespace reg = seamstream::reg;

namespace {

constexpr double kPi = 3.14159265358979323846;
using Clock = std::chrono::steady_clock;

std::vector<ss::Point> scan_of(const ss::SimConfig& sc) {
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points()), out;
  ss::Scanline l;
  while (sim.next(buf.data(), &l))
    for (std::uint32_t i = 0; i < l.count; ++i)
      if (std::isfinite(buf[i].y_mm) && std::isfinite(buf[i].z_mm)) out.push_back(buf[i]);
  return out;
}

ss::inspect::TProfile nominal_of(const ss::SimConfig& sc) {
  ss::inspect::TProfile t;
  t.length = sc.length_mm;
  t.flange_width = sc.flange_width_mm;
  t.flange_thickness = sc.flange_thickness_mm;
  t.web_height = sc.web_height_mm;
  t.web_thickness = sc.web_thickness_mm;
  t.weld_leg = sc.weld_leg_mm;
  t.convexity = sc.weld_convexity_mm;
  return t;
}

reg::Transform random_transform(ss::Rng& rng, const Eigen::Vector3d& centre) {
  Eigen::Vector3d axis(rng.normal(), rng.normal(), rng.normal());
  axis.normalize();
  const double angle = (rng.uniform_d() * 2 - 1) * 30.0 * kPi / 180.0;
  Eigen::Vector3d move(rng.normal(), rng.normal(), rng.normal());
  move *= 50.0 * rng.uniform_d() / move.norm();
  reg::Transform t = reg::Transform::Identity();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  t.topLeftCorner<3, 3>() = r;
  t.topRightCorner<3, 1>() = centre - r * centre + move;
  return t;
}

std::vector<ss::Point> moved(const std::vector<ss::Point>& pts, const reg::Transform& t) {
  std::vector<ss::Point> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.push_back(reg::apply(t, p));
  return out;
}

Eigen::Vector3d centroid(const std::vector<ss::Point>& pts) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += Eigen::Vector3d(p.x_mm, p.y_mm, p.z_mm);
  return c / double(pts.size());
}

// found * applied is the identity when exact: its angle, and the largest move it gives a point.
void error_of(const reg::Transform& found, const reg::Transform& applied, const std::vector<ss::Point>& cloud, double* deg,
              double* mm) {
  const reg::Transform e = found * applied;
  *deg = reg::rotation_deg(e);
  *mm = 0;
  for (std::size_t i = 0; i < cloud.size(); i += 31) {
    const Eigen::Vector3d p(cloud[i].x_mm, cloud[i].y_mm, cloud[i].z_mm);
    *mm = std::max(*mm, (e.topLeftCorner<3, 3>() * p + e.topRightCorner<3, 1>() - p).norm());
  }
}

ss::SimConfig base() {
  ss::SimConfig sc;
  sc.length_mm = 300;
  sc.travel_step_mm = 1.0f;
  sc.points_per_profile = 400;
  sc.tilt_deg = 0;
  sc.warp_mm = 0;
  return sc;
}

int range(const char* only, int trials) {
  struct Case {
    const char* name;
    ss::SimConfig sc;
  };
  std::vector<Case> cases;
  auto add = [&](const char* name, auto edit) {
    ss::SimConfig sc = base();
    edit(sc);
    cases.push_back({name, sc});
  };
  add("default (2 sensors, 0.02 mm noise)", [](ss::SimConfig&) {});
  add("one sensor", [](ss::SimConfig& s) { s.sensors = 1; });
  add("0.05 mm noise, seed 23", [](ss::SimConfig& s) { s.range_noise_mm = 0.05f, s.seed = 23; });
  add("noise-free", [](ss::SimConfig& s) { s.range_noise_mm = 0, s.dropout = 0, s.outlier = 0; });
  add("tacked, open joint", [](ss::SimConfig& s) { s.weld_leg_mm = 0, s.tack_every_mm = 130, s.tack_leg_mm = 9, s.tack_length_mm = 15; });
  add("small weld, 0.5 mm steps", [](ss::SimConfig& s) { s.weld_leg_mm = 3, s.travel_step_mm = 0.5f, s.length_mm = 150; });
  add("large weld, flat fillet", [](ss::SimConfig& s) { s.weld_leg_mm = 10, s.weld_convexity_mm = 0; });
  add("tall thin web, 2000 pts", [](ss::SimConfig& s) { s.web_height_mm = 150, s.web_thickness_mm = 6, s.points_per_profile = 2000, s.length_mm = 100; });
  add("sensors at 30 deg, 1% outliers", [](ss::SimConfig& s) { s.sensor_tilt_deg = 30, s.outlier = 0.01f; });
  std::printf("| case | points | trials | wrong (> 1 deg) | worst rotation error (deg) | worst point error (mm) | worst fitness | ambiguous | seconds (mean) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  ss::Rng rng(2026);
  double all_deg = 0, all_mm = 0;
  for (const Case& c : cases) {
    if (only && !std::strstr(c.name, only)) continue;
    const auto scan = scan_of(c.sc);
    const auto t = nominal_of(c.sc);
    const auto nominal = ss::inspect::nominal_cloud(t, 0.5, 0, t.length);
    double wdeg = 0, wmm = 0, wfit = 1, secs = 0;
    int amb = 0, bad = 0;
    for (int k = 0; k < trials; ++k) {
      const reg::Transform tr = random_transform(rng, centroid(scan));
      reg::RegisterResult r;
      std::string err;
      reg::RegisterOptions o;
      reg::Transform half = reg::Transform::Identity();  // the nominal's symmetry, as inspect gives it
      half(0, 0) = half(1, 1) = -1;
      half(0, 3) = t.length;
      o.symmetries.push_back(half);
      const auto t0 = Clock::now();
      if (!reg::register_clouds(moved(scan, tr), nominal, o, &r, &err)) {
        std::fprintf(stderr, "%s: %s\n", c.name, err.c_str());
        return 1;
      }
      secs += std::chrono::duration<double>(Clock::now() - t0).count();
      double deg = 0, mm = 0;
      error_of(r.transform, tr, scan, &deg, &mm);
      wdeg = std::max(wdeg, deg);
      wmm = std::max(wmm, mm);
      wfit = std::min(wfit, r.fine.fitness);
      amb += r.ambiguous;
      bad += deg > 1.0;
      std::fprintf(stderr, "\r%s: trial %d of %d", c.name, k + 1, trials);
    }
    std::fprintf(stderr, "\r%60s\r", "");
    all_deg = std::max(all_deg, wdeg);
    all_mm = std::max(all_mm, wmm);
    std::printf("| %s | %zu | %d | %d | %.4f | %.3f | %.4f | %d | %.2f |\n", c.name, scan.size(), trials, bad, wdeg, wmm, wfit, amb, secs / trials);
  }
  std::printf("\nworst over the range: %.4f deg, %.3f mm\n", all_deg, all_mm);
  return 0;
}

int iterations() {
  // Paper 003's Tables 5 and 6: ICP alone from 10 degrees and 20 mm off against the coarse stage
  // then ICP, by iteration count; error = ICP's RMSE over its correspondences (the paper's
  // "registration error"), and the true error of the result. Partial overlap: the first half of
  // the scan against the whole nominal.
  ss::SimConfig sc = base();
  sc.range_noise_mm = 0.02f;
  const auto scan = scan_of(sc);
  const auto t = nominal_of(sc);
  const auto nominal = ss::inspect::nominal_cloud(t, 0.5, 0, t.length);
  std::vector<ss::Point> half;
  for (const auto& p : scan)
    if (p.x_mm < 0.5f * sc.length_mm) half.push_back(p);
  reg::Transform off = reg::Transform::Identity();
  off.topLeftCorner<3, 3>() = Eigen::AngleAxisd(10.0 * kPi / 180.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  off.topRightCorner<3, 1>() = Eigen::Vector3d(12, -10, 12.5);
  for (int part = 0; part < 2; ++part) {
    const auto& src = part ? half : scan;
    std::printf("\n%s: %zu points onto the nominal (%zu points)\n\n", part ? "Table 6 shape, half the plate (partial overlap)" : "Table 5 shape, the whole plate",
                src.size(), nominal.size());
    std::printf("| method | iterations | RMSE (mm) | true error (deg / mm) | seconds |\n|---|---|---|---|---|\n");
    const auto source = moved(src, off);
    for (int m = 0; m < 2; ++m)
      for (int it : m ? std::vector<int>{1, 2, 3, 4, 5, 6} : std::vector<int>{4, 8, 12, 16, 20, 24}) {
        reg::RegisterOptions o;
        o.method = m ? reg::Method::kSacIaIcp : reg::Method::kIcp;
        o.max_iterations = unsigned(it);
        o.max_distance = m ? 0 : 30.0;  // ICP alone needs to reach 20 mm; the coarse stage brings it within 2 leaves
        reg::RegisterResult r;
        std::string err;
        const auto t0 = Clock::now();
        if (!reg::register_clouds(source, nominal, o, &r, &err)) return 1;
        const double s = std::chrono::duration<double>(Clock::now() - t0).count();
        double deg = 0, mm = 0;
        error_of(r.transform, off, src, &deg, &mm);
        std::printf("| %s | %d | %.4f | %.3f / %.2f | %.2f |\n", m ? "sac-ia + point-to-plane ICP" : "ICP (point to point)", it, r.fine.rmse, deg, mm, s);
      }
  }
  return 0;
}

bool write_pcd_m(const std::vector<ss::Point>& pts, const std::string& path) {
  std::vector<ss::Point> m = pts;
  for (auto& p : m) p.x_mm *= 1e-3f, p.y_mm *= 1e-3f, p.z_mm *= 1e-3f;
  std::string err;
  auto w = ss::io::CloudWriter::create(path, {}, &err, false);
  return w && w->write(m.data(), nullptr, nullptr, m.size(), &err) && w->close(&err);
}

std::vector<ss::Point> read_cloud(const std::string& path) {
  std::string err;
  std::vector<ss::Point> pts, batch(4096);
  auto rd = ss::io::CloudReader::open(path, &err);
  if (!rd) return pts;
  for (long got; (got = rd->read(batch.data(), nullptr, batch.size(), &err)) > 0;) pts.insert(pts.end(), batch.begin(), batch.begin() + got);
  return pts;
}

int pair(const std::string& dir, const char* bunny) {
  // A plate scan thinned to every 4th point and a second scan of it (another seed), 5 degrees and
  // 8 mm apart: ICP's case, both in metres as PCL's data.
  ss::SimConfig a = base(), b = base();
  b.seed = 99;
  std::vector<ss::Point> s, t;
  const auto sa = scan_of(a), sb = scan_of(b);
  for (std::size_t i = 0; i < sa.size(); i += 4) s.push_back(sa[i]);
  for (std::size_t i = 0; i < sb.size(); i += 4) t.push_back(sb[i]);
  reg::Transform off = reg::Transform::Identity();
  off.topLeftCorner<3, 3>() = Eigen::AngleAxisd(5.0 * kPi / 180.0, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  off.topRightCorner<3, 1>() = Eigen::Vector3d(5, -4, 4.5);
  bool ok = write_pcd_m(moved(s, off), dir + "/source.pcd") && write_pcd_m(t, dir + "/target.pcd");
  if (bunny) {
    // PCL's bunny (metres already) and itself 8 degrees and 1 cm away.
    const auto b = read_cloud(bunny);
    reg::Transform bt = reg::Transform::Identity();
    bt.topLeftCorner<3, 3>() = Eigen::AngleAxisd(8.0 * kPi / 180.0, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
    bt.topRightCorner<3, 1>() = Eigen::Vector3d(0.01, -0.005, 0.008);
    std::string err;
    for (int k = 0; k < 2 && ok; ++k) {
      const auto pts = k ? b : moved(b, bt);
      auto w = ss::io::CloudWriter::create(dir + (k ? "/bun_target.pcd" : "/bun_source.pcd"), {}, &err, false);
      ok = w && w->write(pts.data(), nullptr, nullptr, pts.size(), &err) && w->close(&err);
    }
  }
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && !std::strcmp(argv[1], "range")) return range(argc >= 3 && argv[2][0] ? argv[2] : nullptr, argc >= 4 ? std::atoi(argv[3]) : 3);
  if (argc >= 2 && !std::strcmp(argv[1], "iterations")) return iterations();
  if (argc >= 3 && !std::strcmp(argv[1], "pair")) return pair(argv[2], argc >= 4 ? argv[3] : nullptr);
  std::fprintf(stderr, "usage: %s range | iterations | pair DIR [BUNNY.pcd]\n", argv[0]);
  return 2;
}
