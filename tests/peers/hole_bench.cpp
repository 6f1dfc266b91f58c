// The flat plate's holes against PCL 1.13's VoxelGrid at equal keep (scripts/bench_holes.sh): a
// gen_tprofile scan (tests/tools/README_gen_tprofile.md), its truth seam, and what `seamstream
// simplify` kept of it. PCL's VoxelGrid runs on the same scan with the leaf searched until it keeps
// as many points; both are judged in the same run:
//  - weld-zone retention: kept points in the weld zone (below), seamstream's over VoxelGrid's;
//  - surface error (paper 002's, as tests/lib/table2_test.cpp takes it from geometric_error): the
//    distance from every input point to its nearest kept point, max and mean, ratio to VoxelGrid's;
//  - seamstream's kept points are distinct original points (an exact copy of an input point each);
//  - the worst hole: the input point farthest from a kept point, where it lies (travel, across, up),
//    whether weld zone, in point spacings (the median neighbour distance of the scan), and how many
//    input points lie farther than VoxelGrid's maximum from a kept point.
// Weld zone: within 1 mm (plus the sag of a convex bead) of the triangle root / flange toe / web toe
// of either side, in the profile plane at the point's travel (the truth rows interpolated): the
// bead and the plate within about 1 mm of its toes, as the simulator's weld label (sim.hpp,
// weld_zone_margin_mm). VoxelGrid's centroids are labelled by the same rule.
//   seamstream_hole_bench SCAN.ply|SCAN.pcd SEAM.csv|- KEPT.ply CONVEX_SAG_MM   (-: no weld zone)
// With --time (scripts/bench_user.sh): VoxelGrid alone, as a user would time it in its own process:
// the leaf searched to KEPT points as above, then REPEAT runs of the filter (setInputCloud, the leaf,
// filter into a fresh cloud; file I/O and the search excluded), each timed by the wall clock and by
// this thread's CPU time (VoxelGrid runs on one thread); the medians.
//   seamstream_hole_bench --time SCAN.ply|SCAN.pcd KEPT [REPEAT=3]
// One line of JSON on stdout. Reads binary little-endian or ASCII PLY with float x, y, z.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <chrono>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <malloc.h>
#include <time.h>

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

[[noreturn]] void die(const std::string& m) {
  std::fprintf(stderr, "seamstream_hole_bench: %s\n", m.c_str());
  std::exit(1);
}

std::size_t type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  die("unknown PLY type " + t);
}

Cloud::Ptr read_ply(const std::string& path);

// A cloud: PCD through PCL's reader, else PLY; finite points only.
Cloud::Ptr read_cloud(const std::string& path) {
  Cloud::Ptr c;
  if (path.size() > 4 && path.compare(path.size() - 4, 4, ".pcd") == 0) {
    c = std::make_shared<Cloud>();
    if (pcl::io::loadPCDFile(path, *c) != 0) die("cannot read " + path);
  } else {
    c = read_ply(path);
  }
  auto f = std::make_shared<Cloud>();
  for (const auto& p : *c)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) f->push_back(p);
  return f;
}

Cloud::Ptr read_ply(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) die("cannot open " + path);
  std::string line, fmt;
  std::size_t n = 0, stride = 0;
  int ix = -1, iy = -1, iz = -1;
  std::vector<std::size_t> offs;
  bool in_vertex = false;
  while (std::getline(f, line)) {
    std::istringstream s(line);
    std::string w;
    s >> w;
    if (w == "format") s >> fmt;
    else if (w == "element") {
      std::string name;
      s >> name;
      in_vertex = name == "vertex";
      if (in_vertex) s >> n;
    } else if (w == "property" && in_vertex) {
      std::string t, name;
      s >> t >> name;
      if (t == "list") die("list property in vertex");
      if (name == "x") ix = static_cast<int>(offs.size());
      if (name == "y") iy = static_cast<int>(offs.size());
      if (name == "z") iz = static_cast<int>(offs.size());
      if ((name == "x" || name == "y" || name == "z") && t != "float" && t != "float32") die("x, y, z must be float");
      offs.push_back(stride);
      stride += type_size(t);
    } else if (w == "end_header") break;
  }
  if (ix < 0 || iy < 0 || iz < 0) die(path + ": no x, y, z");
  auto c = std::make_shared<Cloud>();
  c->resize(n);
  if (fmt == "ascii") {
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<double> v(offs.size());
      for (double& d : v) f >> d;
      (*c)[i] = {static_cast<float>(v[static_cast<std::size_t>(ix)]), static_cast<float>(v[static_cast<std::size_t>(iy)]),
                 static_cast<float>(v[static_cast<std::size_t>(iz)])};
    }
  } else if (fmt == "binary_little_endian") {
    std::vector<char> buf(stride);
    for (std::size_t i = 0; i < n; ++i) {
      if (!f.read(buf.data(), static_cast<std::streamsize>(stride))) die(path + ": short");
      float x, y, z;
      std::memcpy(&x, buf.data() + offs[static_cast<std::size_t>(ix)], 4);
      std::memcpy(&y, buf.data() + offs[static_cast<std::size_t>(iy)], 4);
      std::memcpy(&z, buf.data() + offs[static_cast<std::size_t>(iz)], 4);
      (*c)[i] = {x, y, z};
    }
  } else {
    die(path + ": format " + fmt);
  }
  return c;
}

// One truth row: travel, side, root, flange toe, web toe (y, z in the profile plane).
struct Row {
  double t;
  double r[2], f[2], w[2];
};

std::map<int, std::vector<Row>> read_seam(const std::string& path) {
  if (path == "-") return {};  // no seam: no weld zone (a real scan)
  std::ifstream f(path);
  if (!f) die("cannot open " + path);
  std::string line;
  std::map<int, std::vector<Row>> by_side;
  while (std::getline(f, line)) {
    if (line.empty() || !(std::isdigit(static_cast<unsigned char>(line[0])) || line[0] == '-')) continue;
    std::vector<double> v;
    std::stringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) v.push_back(std::strtod(cell.c_str(), nullptr));
    if (v.size() < 11) continue;
    by_side[static_cast<int>(v[1])].push_back(Row{v[0], {v[3], v[4]}, {v[6], v[7]}, {v[9], v[10]}});
  }
  if (by_side.empty()) die(path + ": no rows");
  return by_side;
}

double seg_dist(const double p[2], const double a[2], const double b[2]) {
  const double ux = b[0] - a[0], uy = b[1] - a[1], l2 = ux * ux + uy * uy;
  double t = l2 > 0 ? ((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double dx = p[0] - a[0] - t * ux, dy = p[1] - a[1] - t * uy;
  return std::sqrt(dx * dx + dy * dy);
}

// Distance from p to the filled triangle abc (0 inside).
double tri_dist(const double p[2], const double a[2], const double b[2], const double c[2]) {
  auto cross = [](const double o[2], const double u[2], const double v[2]) {
    return (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0]);
  };
  const double d1 = cross(a, b, p), d2 = cross(b, c, p), d3 = cross(c, a, p);
  const bool neg = d1 < 0 || d2 < 0 || d3 < 0, pos = d1 > 0 || d2 > 0 || d3 > 0;
  if (!(neg && pos)) return 0.0;
  return std::min({seg_dist(p, a, b), seg_dist(p, b, c), seg_dist(p, c, a)});
}

struct WeldZone {
  std::map<int, std::vector<Row>> rows;
  double margin;
  bool contains(const pcl::PointXYZ& q) const {
    const double p[2] = {q.y, q.z};
    for (const auto& [side, v] : rows) {
      auto it = std::lower_bound(v.begin(), v.end(), static_cast<double>(q.x), [](const Row& r, double t) { return r.t < t; });
      const Row& b = it == v.end() ? v.back() : *it;
      const Row& a = it == v.begin() ? b : *(it - 1);
      const double s = b.t > a.t ? std::clamp((q.x - a.t) / (b.t - a.t), 0.0, 1.0) : 0.0;
      double r[2], f[2], w[2];
      for (int k = 0; k < 2; ++k) {
        r[k] = a.r[k] + s * (b.r[k] - a.r[k]);
        f[k] = a.f[k] + s * (b.f[k] - a.f[k]);
        w[k] = a.w[k] + s * (b.w[k] - a.w[k]);
      }
      if (tri_dist(p, r, f, w) <= margin) return true;
    }
    return false;
  }
};

std::size_t voxel(const Cloud::Ptr& in, float leaf, Cloud* out) {
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(in);
  vg.setLeafSize(leaf, leaf, leaf);
  vg.filter(*out);
  return out->size();
}

// The leaf at which VoxelGrid keeps the count nearest `want` (bisection on log leaf).
float leaf_for(const Cloud::Ptr& in, std::size_t want) {
  double lo = 0.02, hi = 20.0;
  Cloud tmp;
  float best = static_cast<float>(hi);
  std::size_t best_gap = static_cast<std::size_t>(-1);
  for (int i = 0; i < 40; ++i) {
    const double mid = std::sqrt(lo * hi);
    const std::size_t k = voxel(in, static_cast<float>(mid), &tmp);
    const std::size_t gap = k > want ? k - want : want - k;
    if (gap < best_gap) {
      best_gap = gap;
      best = static_cast<float>(mid);
    }
    (k > want ? lo : hi) = mid;
  }
  return best;
}

struct Err {
  double max = 0, mean = 0;
  std::size_t far = 0;  // input points farther than `limit`
  std::size_t worst = 0;
};

Err error(const Cloud& in, const Cloud::Ptr& kept, double limit) {
  pcl::KdTreeFLANN<pcl::PointXYZ> kd;
  kd.setInputCloud(kept);
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  Err e;
  double sum = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    kd.nearestKSearch(in[i], 1, idx, d2);
    const double d = std::sqrt(static_cast<double>(d2[0]));
    sum += d;
    if (d > e.max) {
      e.max = d;
      e.worst = i;
    }
    e.far += d > limit;
  }
  e.mean = in.empty() ? 0 : sum / static_cast<double>(in.size());
  return e;
}

// --time: VoxelGrid's wall clock at the leaf that keeps `want` points, the median of `repeat` runs.
int time_voxel(const std::string& path, std::size_t want, int repeat) {
  // The heap kept, as in tests/bench/bench_peers.cpp: the repeated runs reuse PCL's memory instead of
  // page-faulting fresh mappings in each (the leaf search has run VoxelGrid some 40 times before).
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
  const Cloud::Ptr in = read_cloud(path);
  if (in->empty()) die(path + ": no finite point");
  const float leaf = leaf_for(in, want);
  std::vector<double> t, cpu;
  std::size_t kept = 0;
  const auto thread_cpu = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
  };
  for (int r = 0; r < repeat; ++r) {
    Cloud out;
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu();
    kept = voxel(in, leaf, &out);
    cpu.push_back(thread_cpu() - c0);
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const double med = median(t), med_cpu = median(cpu);
  const double n = static_cast<double>(in->size());
  std::printf("{\"points\":%zu,\"want\":%zu,\"voxel_kept\":%zu,\"leaf_mm\":%.5f,\"seconds\":%.6f,\"mpts_per_s\":%.3f,"
              "\"cpu_seconds\":%.6f,\"cpu_mpts_per_s\":%.3f,\"runs\":[",
              in->size(), want, kept, static_cast<double>(leaf), med, n / med / 1e6, med_cpu, n / med_cpu / 1e6);
  for (std::size_t i = 0; i < t.size(); ++i) std::printf("%s%.6f", i ? "," : "", t[i]);
  std::printf("]}\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 4 && std::strcmp(argv[1], "--time") == 0) {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const long want = std::strtol(argv[3], nullptr, 10), repeat = argc > 4 ? std::strtol(argv[4], nullptr, 10) : 3;
    if (want <= 0 || repeat <= 0 || repeat > 100) die("--time SCAN KEPT [REPEAT]: KEPT > 0, REPEAT in 1..100");
    return time_voxel(argv[2], static_cast<std::size_t>(want), static_cast<int>(repeat));
  }
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s SCAN.ply SEAM.csv KEPT.ply CONVEX_SAG_MM | --time SCAN.ply KEPT [REPEAT]\n", argv[0]);
    return 2;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  const Cloud::Ptr in = read_cloud(argv[1]), kept = read_cloud(argv[3]);
  const WeldZone zone{read_seam(argv[2]), 1.0 + std::max(0.0, std::strtod(argv[4], nullptr))};
  if (kept->empty()) die("nothing kept");
  // Distinct original points: each kept point an input point (its nearest input point at the same
  // place, up to the float rounding of a unit's conversion: a PCD in metres goes through the core in
  // millimetres and back), and no input point kept twice.
  std::size_t not_orig = 0, dup = 0;
  {
    pcl::KdTreeFLANN<pcl::PointXYZ> kin;
    kin.setInputCloud(in);
    std::vector<int> ix(1);
    std::vector<float> dd(1);
    std::vector<char> used(in->size(), 0);
    for (const auto& p : *kept) {
      kin.nearestKSearch(p, 1, ix, dd);
      const double tol = 1e-6 * (std::fabs(p.x) + std::fabs(p.y) + std::fabs(p.z)) + 1e-12;
      if (std::sqrt(static_cast<double>(dd[0])) > tol) ++not_orig;
      else if (used[static_cast<std::size_t>(ix[0])]++) ++dup;
    }
  }
  Cloud::Ptr vg(new Cloud);
  const float leaf = leaf_for(in, kept->size());
  voxel(in, leaf, vg.get());
  std::size_t weld_in = 0, weld_ss = 0, weld_vg = 0;
  for (const auto& p : *in) weld_in += zone.contains(p);
  for (const auto& p : *kept) weld_ss += zone.contains(p);
  for (const auto& p : *vg) weld_vg += zone.contains(p);
  const Err ev = error(*in, vg, 1e30);
  const Err es = error(*in, kept, ev.max);
  // The scan's point spacing: the median distance from a point to its nearest other point.
  pcl::KdTreeFLANN<pcl::PointXYZ> kd;
  kd.setInputCloud(in);
  std::vector<double> nn;
  std::vector<int> idx(2);
  std::vector<float> d2(2);
  for (std::size_t i = 0; i < in->size(); i += 97) {
    kd.nearestKSearch((*in)[i], 2, idx, d2);
    nn.push_back(std::sqrt(static_cast<double>(d2[1])));
  }
  std::nth_element(nn.begin(), nn.begin() + static_cast<long>(nn.size() / 2), nn.end());
  const double spacing = nn[nn.size() / 2];
  const pcl::PointXYZ w = (*in)[es.worst];
  std::printf("{\"points\":%zu,\"kept\":%zu,\"voxel_kept\":%zu,\"leaf_mm\":%.4f,\"not_original\":%zu,\"duplicates\":%zu,"
              "\"weld_in\":%zu,\"weld_kept\":%zu,\"weld_voxel\":%zu,\"weld_ratio\":%.3f,"
              "\"max_mm\":%.4f,\"voxel_max_mm\":%.4f,\"max_ratio\":%.3f,\"mean_mm\":%.5f,\"voxel_mean_mm\":%.5f,"
              "\"mean_ratio\":%.3f,\"spacing_mm\":%.4f,\"worst\":{\"x\":%.3f,\"y\":%.3f,\"z\":%.3f,\"weld\":%d,"
              "\"spacings\":%.2f,\"points_over_voxel_max\":%zu}}\n",
              in->size(), kept->size(), vg->size(), static_cast<double>(leaf), not_orig, dup, weld_in, weld_ss, weld_vg,
              weld_vg ? static_cast<double>(weld_ss) / static_cast<double>(weld_vg) : 0.0, es.max, ev.max,
              ev.max > 0 ? es.max / ev.max : 0.0, es.mean, ev.mean, ev.mean > 0 ? es.mean / ev.mean : 0.0, spacing,
              static_cast<double>(w.x), static_cast<double>(w.y), static_cast<double>(w.z), zone.contains(w) ? 1 : 0,
              es.max / spacing, es.far);
  return not_orig == 0 && dup == 0 ? 0 : 3;
}
