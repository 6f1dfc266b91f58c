// Weld-zone retention of a reduced cloud against PCL 1.13's pcl::VoxelGrid at the same number of points
// (scripts/bench_feature_range.sh). Reads a gen_tprofile scan (tests/tools/README_gen_tprofile.md), its
// truth seam and the cloud `seamstream simplify` kept of it; searches VoxelGrid's leaf so it keeps the same
// number of points (the closest count the search finds); prints one JSON line:
//   the weld zone's points in the scan, the fraction of them each method keeps, the ratio, and each one's
//   mean surface error (distance from every scan point to its nearest kept point, paper 002's metric).
// Weld zone: a scan point within MARGIN mm (default 1, the simulator's weld_zone_margin_mm) of the truth's
// triangle root / flange toe / web toe of either side, in the profile plane at its travel (the truth rows,
// 0.5 mm apart, interpolated linearly): the bead, a concave bead's inside, and the plates within MARGIN of
// the toes. A kept point (or VoxelGrid centroid) is counted by the same test.
//   seamstream_pcl_weld SCAN.ply TRUTH.csv KEPT.ply [MARGIN]
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

namespace {
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

std::size_t type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double read_as_double(const char* p, const std::string& t) {
  if (t == "float" || t == "float32") { float f; std::memcpy(&f, p, 4); return f; }
  if (t == "double" || t == "float64") { double d; std::memcpy(&d, p, 8); return d; }
  return 0.0;  // x, y, z are floats or doubles in every file this reads
}

// A PLY file's vertices (x, y, z; other properties skipped): binary little-endian or ASCII.
bool read_ply(const char* path, Cloud* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) { std::fprintf(stderr, "pcl_weld: cannot open %s\n", path); return false; }
  std::string line, format;
  std::size_t n = 0;
  bool in_vertex = false;
  std::vector<std::string> types, names;
  while (std::getline(f, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if (w == "format") ls >> format;
    else if (w == "element") { std::string e; ls >> e >> n; in_vertex = e == "vertex"; if (!in_vertex && n) { std::fprintf(stderr, "pcl_weld: %s: only vertices are read\n", path); return false; } }
    else if (w == "property" && in_vertex) { std::string t, nm; ls >> t >> nm; types.push_back(t); names.push_back(nm); }
    else if (w == "end_header") break;
  }
  int ix = -1, iy = -1, iz = -1;
  std::vector<std::size_t> off(types.size());
  std::size_t stride = 0;
  for (std::size_t i = 0; i < types.size(); ++i) {
    off[i] = stride;
    stride += type_size(types[i]);
    if (names[i] == "x") ix = int(i); else if (names[i] == "y") iy = int(i); else if (names[i] == "z") iz = int(i);
  }
  if (ix < 0 || iy < 0 || iz < 0) { std::fprintf(stderr, "pcl_weld: %s has no x, y, z\n", path); return false; }
  out->resize(n);
  if (format == "ascii") {
    std::vector<double> v(types.size());
    for (std::size_t k = 0; k < n; ++k) {
      for (auto& d : v) if (!(f >> d)) { std::fprintf(stderr, "pcl_weld: %s: short at vertex %zu\n", path, k); return false; }
      (*out)[k] = pcl::PointXYZ(float(v[std::size_t(ix)]), float(v[std::size_t(iy)]), float(v[std::size_t(iz)]));
    }
    return true;
  }
  if (format != "binary_little_endian") { std::fprintf(stderr, "pcl_weld: %s: format %s not read\n", path, format.c_str()); return false; }
  std::vector<char> buf(stride * n);
  if (!f.read(buf.data(), std::streamsize(buf.size()))) { std::fprintf(stderr, "pcl_weld: %s: short body\n", path); return false; }
  for (std::size_t k = 0; k < n; ++k) {
    const char* r = buf.data() + k * stride;
    (*out)[k] = pcl::PointXYZ(float(read_as_double(r + off[std::size_t(ix)], types[std::size_t(ix)])),
                              float(read_as_double(r + off[std::size_t(iy)], types[std::size_t(iy)])),
                              float(read_as_double(r + off[std::size_t(iz)], types[std::size_t(iz)])));
  }
  return true;
}

struct Row { double v[9]; };  // root, toe_flange, toe_web (x, y, z each)
struct Truth { std::vector<Row> side[2]; double step = 0.5; };

bool read_truth(const char* path, Truth* t) {
  std::ifstream f(path);
  if (!f) { std::fprintf(stderr, "pcl_weld: cannot open %s\n", path); return false; }
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    double c[12];
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &c[0], &c[1], &c[2], &c[3], &c[4],
                    &c[5], &c[6], &c[7], &c[8], &c[9], &c[10], &c[11]) != 12) continue;
    Row r;
    std::copy(c + 2, c + 11, r.v);
    t->side[c[1] > 0 ? 1 : 0].push_back(r);
  }
  if (t->side[0].size() < 2 || t->side[0].size() != t->side[1].size()) {
    std::fprintf(stderr, "pcl_weld: %s: no seam rows\n", path);
    return false;
  }
  return true;
}

double seg_dist(double py, double pz, double ay, double az, double by, double bz) {
  const double dy = by - ay, dz = bz - az, l2 = dy * dy + dz * dz;
  double t = l2 > 0 ? ((py - ay) * dy + (pz - az) * dz) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(py - ay - t * dy, pz - az - t * dz);
}

// Distance in the (y, z) plane from the point to the triangle (0 inside).
double tri_dist(double py, double pz, const double* r) {
  const double ay = r[1], az = r[2], by = r[4], bz = r[5], cy = r[7], cz = r[8];
  const double d1 = (by - ay) * (pz - az) - (bz - az) * (py - ay);
  const double d2 = (cy - by) * (pz - bz) - (cz - bz) * (py - by);
  const double d3 = (ay - cy) * (pz - cz) - (az - cz) * (py - cy);
  const bool neg = d1 < 0 || d2 < 0 || d3 < 0, pos = d1 > 0 || d2 > 0 || d3 > 0;
  if (!(neg && pos)) return 0.0;
  return std::min({seg_dist(py, pz, ay, az, by, bz), seg_dist(py, pz, by, bz, cy, cz), seg_dist(py, pz, cy, cz, ay, az)});
}

bool in_weld(const pcl::PointXYZ& p, const Truth& t, double margin) {
  const auto n = t.side[0].size();
  const double u = std::clamp(double(p.x) / t.step, 0.0, double(n - 1));
  const std::size_t i = std::min(std::size_t(u), n - 2);
  const double f = u - double(i);
  for (const auto& s : t.side) {
    double r[9];
    for (int k = 0; k < 9; ++k) r[k] = (1 - f) * s[i].v[k] + f * s[i + 1].v[k];
    if (tri_dist(p.y, p.z, r) <= margin) return true;
  }
  return false;
}

std::size_t count_weld(const Cloud& c, const Truth& t, double margin) {
  std::size_t n = 0;
  for (const auto& p : c) n += in_weld(p, t, margin);
  return n;
}

double mean_error(const Cloud& scan, const Cloud::Ptr& kept) {
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(kept);
  std::vector<int> idx(1);
  std::vector<float> d2(1);
  double sum = 0;
  for (const auto& p : scan) {
    tree.nearestKSearch(p, 1, idx, d2);
    sum += std::sqrt(double(d2[0]));
  }
  return sum / double(scan.size());
}

// The leaf whose VoxelGrid count is closest to `target` (bisection on a log scale; counts fall with the leaf).
float match_leaf(const Cloud::Ptr& scan, std::size_t target, Cloud* best) {
  float lo = 0.01f, hi = 50.0f, best_leaf = hi;
  std::size_t best_diff = SIZE_MAX;
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(scan);
  for (int it = 0; it < 40; ++it) {
    const float leaf = std::sqrt(lo * hi);
    Cloud out;
    vg.setLeafSize(leaf, leaf, leaf);
    vg.filter(out);
    const std::size_t diff = out.size() > target ? out.size() - target : target - out.size();
    if (diff < best_diff) { best_diff = diff; best_leaf = leaf; *best = out; }
    if (diff == 0) break;
    (out.size() > target ? lo : hi) = leaf;
  }
  return best_leaf;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) {
    std::fprintf(stderr, "usage: %s SCAN.ply TRUTH.csv KEPT.ply [MARGIN]\n", argv[0]);
    return 2;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  const double margin = argc == 5 ? std::strtod(argv[4], nullptr) : 1.0;
  Cloud::Ptr scan(new Cloud), kept(new Cloud), vox(new Cloud);
  Truth truth;
  if (!read_ply(argv[1], scan.get()) || !read_truth(argv[2], &truth) || !read_ply(argv[3], kept.get())) return 1;
  if (scan->empty() || kept->empty()) { std::fprintf(stderr, "pcl_weld: an empty cloud\n"); return 1; }
  const float leaf = match_leaf(scan, kept->size(), vox.get());
  const std::size_t w_in = count_weld(*scan, truth, margin);
  if (w_in == 0) { std::fprintf(stderr, "pcl_weld: no scan point in the weld zone\n"); return 1; }
  const double r_kept = double(count_weld(*kept, truth, margin)) / double(w_in);
  const double r_vox = double(count_weld(*vox, truth, margin)) / double(w_in);
  std::printf("{\"points\":%zu,\"weld_points\":%zu,\"kept\":%zu,\"voxel\":%zu,\"leaf_mm\":%.4f,"
              "\"weld_kept\":%.4f,\"weld_voxel\":%.4f,\"ratio\":%.3f,\"mean_err_kept\":%.4f,\"mean_err_voxel\":%.4f}\n",
              scan->size(), w_in, kept->size(), vox->size(), double(leaf), r_kept, r_vox,
              r_vox > 0 ? r_kept / r_vox : 0.0, mean_error(*scan, kept), mean_error(*scan, vox));
  return 0;
}
