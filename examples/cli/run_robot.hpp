// run --robot rsi://|egm://: the robot controller's own real-time interface beside the pipeline
// (docs/robot_interfaces.md). run keeps answering after the source ended until the robot is silent.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "seamstream/seam/vertex.hpp"

namespace CLI {
class App;
}
namespace seamstream::drivers {
class RobotServer;
}

namespace cli {

struct RobotRunOptions {
  std::string spec;              ///< --robot
  std::uint32_t idle_ms = 2000;  ///< --robot-idle-ms
};
void add_robot_options(CLI::App* c, RobotRunOptions* o);

/// The robot's server, started at once (a zero correction is answered before the first vertex).
class RobotRun {
 public:
  /// Dies with the reason when the spec is wrong or the address cannot be bound.
  explicit RobotRun(const RobotRunOptions& o);
  ~RobotRun();
  void vertex(const seamstream::seam::SeamVertex& v);
  /// The source ended: hold past its last vertex, answer until the robot has been silent for
  /// --robot-idle-ms (or SIGINT), stop; the counters as JSON (what --stats prints as "robot").
  nlohmann::json finish();

 private:
  RobotRunOptions o_;
  std::unique_ptr<seamstream::drivers::RobotServer> srv_;
  bool first_vertex_ = false;
};

/// run --source file: --robot: the file's seam (seam_of_file, with --transform), every vertex to the
/// robot, then answering until it is silent. Returns the exit status.
struct SeamFileOptions;
int run_file_robot(const RobotRunOptions& o, const SeamFileOptions& so, bool stats);

}  // namespace cli
