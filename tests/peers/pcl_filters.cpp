// The test oracle for `seamstream filter` (tests/cli/cli_test.cpp, Cli.FilterKeepsWhatPclKeeps):
// PCL 1.13's own PassThrough, StatisticalOutlierRemoval and VoxelGrid on a PCD file PCL reads
// itself, printing what each keeps as JSON. Built only where PCL is installed.
//   seamstream_pcl_filters FILE.pcd AXIS MIN MAX K MULT LEAF
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <pcl/filters/passthrough.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

namespace {
std::size_t finite(const pcl::PointCloud<pcl::PointXYZ>& c) {
  std::size_t n = 0;
  for (const auto& p : c) n += std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  return n;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 8) {
    std::fprintf(stderr, "usage: %s FILE.pcd AXIS MIN MAX K MULT LEAF\n", argv[0]);
    return 2;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
  if (pcl::io::loadPCDFile(argv[1], *in) != 0) return 1;
  pcl::PointCloud<pcl::PointXYZ> pass, sor, vox;
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  double t_pass, t_sor, t_vox;
  auto t = Clock::now();
  pcl::PassThrough<pcl::PointXYZ> pt;
  pt.setInputCloud(in);
  pt.setFilterFieldName(argv[2]);
  pt.setFilterLimits(std::strtof(argv[3], nullptr), std::strtof(argv[4], nullptr));
  pt.filter(pass);
  t_pass = since(t);
  t = Clock::now();
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> so;
  so.setInputCloud(in);
  so.setMeanK(std::atoi(argv[5]));
  so.setStddevMulThresh(std::strtod(argv[6], nullptr));
  so.filter(sor);
  t_sor = since(t);
  t = Clock::now();
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(in);
  const float leaf = std::strtof(argv[7], nullptr);
  vg.setLeafSize(leaf, leaf, leaf);
  vg.filter(vox);
  t_vox = since(t);
  // PCL's outlier removal passes NaN points through (their distance is taken as 0): the finite
  // count is what compares with a filter that drops them.
  std::printf("{\"finite_in\":%zu,\"pass_through\":%zu,\"sor\":%zu,\"sor_finite\":%zu,\"voxel\":%zu,"
              "\"seconds\":{\"pass_through\":%.6f,\"sor\":%.6f,\"voxel\":%.6f}}\n",
              finite(*in), pass.size(), sor.size(), finite(sor), vox.size(), t_pass, t_sor, t_vox);
  return 0;
}
