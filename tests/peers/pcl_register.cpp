// The test oracle for `seamstream register --method icp` (tests/cli/cli_test.cpp,
// Cli.RegisterIcpAgreesWithPcl): PCL 1.13's own IterativeClosestPoint on two PCD files PCL reads
// itself, run until its steps stop changing, printing its transform and time as JSON. Built only
// where PCL is installed.
//   seamstream_pcl_register SOURCE.pcd TARGET.pcd MAX_DISTANCE MAX_ITERATIONS
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s SOURCE.pcd TARGET.pcd MAX_DISTANCE MAX_ITERATIONS\n", argv[0]);
    return 2;
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  pcl::PointCloud<pcl::PointXYZ>::Ptr src(new pcl::PointCloud<pcl::PointXYZ>), tgt(new pcl::PointCloud<pcl::PointXYZ>);
  if (pcl::io::loadPCDFile(argv[1], *src) != 0 || pcl::io::loadPCDFile(argv[2], *tgt) != 0) return 1;
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(src);
  icp.setInputTarget(tgt);
  icp.setMaxCorrespondenceDistance(std::strtod(argv[3], nullptr));
  icp.setMaximumIterations(std::atoi(argv[4]));
  // Stop when a step no longer moves in float (PCL's transforms are float: every further step
  // adds its rounding, about 2e-7 an iteration, so "never stop" drifts away from the answer).
  icp.setTransformationEpsilon(1e-14);  // squared: a step under 1e-7 of the unit (0.1 um in metres)
  icp.setTransformationRotationEpsilon(1.0 - 1e-12);
  icp.setEuclideanFitnessEpsilon(-1.0);
  icp.getConvergeCriteria()->setAbsoluteMSE(0.0);
  pcl::PointCloud<pcl::PointXYZ> out;
  icp.align(out);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  const Eigen::Matrix4f t = icp.getFinalTransformation();
  std::printf("{\"converged\":%s,\"fitness_score\":%.9g,\"seconds\":%.6f,\"transform\":[", icp.hasConverged() ? "true" : "false",
              icp.getFitnessScore(), seconds);
  for (int i = 0; i < 16; ++i) std::printf("%s%.12g", i ? "," : "", static_cast<double>(t(i / 4, i % 4)));
  std::printf("]}\n");
  return 0;
}
