// run --robot (run_robot.hpp).
#include "run_robot.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>

#include "cli_common.hpp"
#include "net_common.hpp"
#include "seam_common.hpp"
#include "seamstream/drivers/robot_server.hpp"

namespace cli {

namespace dr = seamstream::drivers;
namespace rb = seamstream::robot;

void add_robot_options(CLI::App* c, RobotRunOptions* o) {
  c->add_option("--robot", o->spec,
                "rsi://ADDR:PORT[?config=FILE&side=-1|1&mode=relative|absolute&...] (KUKA RSI) or egm://ADDR:PORT[?side=..] "
                "(ABB EGM path correction): answer the robot controller's cycle with the seam correction "
                "(docs/robot_interfaces.md); needs --seam");
  c->add_option("--robot-idle-ms", o->idle_ms, "with --robot: after the source ended, answer until the robot has been "
                "silent this long (from its last datagram; waits for the first)")
      ->check(CLI::Range(1u, 3600000u))->capture_default_str();
}

RobotRun::RobotRun(const RobotRunOptions& o) : o_(o) {
  dr::RobotSpec spec;
  std::string err;
  if (!dr::parse_robot_spec(o.spec, &spec, &err)) die(err);
  srv_ = dr::RobotServer::open(spec, &err);
  if (!srv_) die(err, 1);
  srv_->start();
  std::fprintf(stderr, "seamstream: robot: listening on %u.%u.%u.%u:%u (%s, side %d, %s)\n", spec.ip >> 24, (spec.ip >> 16) & 255u,
               (spec.ip >> 8) & 255u, spec.ip & 255u, srv_->port(), spec.kind == dr::RobotSpec::Kind::kRsi ? "RSI" : "EGM",
               spec.cc.side, spec.cc.mode == rb::CorrMode::kRelative ? "relative" : "absolute");
}

RobotRun::~RobotRun() = default;

void RobotRun::vertex(const seamstream::seam::SeamVertex& v) {
  if (!first_vertex_ && v.joints != 0) {
    first_vertex_ = true;
    std::fprintf(stderr, "seamstream: robot: first seam vertex (side %d, root %.3f %.3f %.3f)\n", v.side, static_cast<double>(v.root[0]),
                 static_cast<double>(v.root[1]), static_cast<double>(v.root[2]));
  }
  srv_->push_vertex(v);
}

namespace {

nlohmann::json robot_json(const dr::RobotServer& s) {
  const dr::RobotStats& r = s.stats();
  const rb::CorrectionStats& c = s.stage_stats();
  nlohmann::json bad = nlohmann::json::object();
  for (int i = 1; i < static_cast<int>(dr::RobotBad::kCount); ++i)
    bad[dr::robot_bad_name(static_cast<dr::RobotBad>(i))] = r.bad[i];
  return {{"datagrams", r.datagrams}, {"cycles", r.cycles}, {"answers", r.answers}, {"send_errors", r.send_errors},
          {"answer_us", {{"p50", r.times.quantile(0.5)}, {"p99", r.times.quantile(0.99)}, {"max", r.times.max_us}}},
          {"late", r.late}, {"clamped", c.clamped_step + c.clamped_total}, {"clamped_step", c.clamped_step},
          {"clamped_total", c.clamped_total},
          {"held", {{"no_seam_yet", c.held_no_seam}, {"lost", c.held_lost}, {"ended", c.held_ended},
                    {"no_motion", c.held_no_motion}, {"lag_unknown", c.held_lag}}},
          {"tracking", c.tracking}, {"stale", c.stale}, {"malformed", r.malformed()}, {"malformed_by_reason", bad},
          {"foreign", r.foreign}, {"restarts", r.restarts}, {"ipoc_jumps", r.counter_jumps}, {"silences", r.silences},
          {"resyncs", c.resyncs}, {"lag_cycles", s.lag()}, {"lag_changes", c.lag_changes},
          {"largest_correction_mm", c.largest_mm}, {"vertices", c.vertices}, {"vertices_lost", c.vertices_lost},
          {"vertices_other_side", c.vertices_other_side}, {"vertices_dropped", c.vertices_dropped + r.queue_dropped},
          {"balanced", r.balanced() && c.balanced()}};
}

}  // namespace

nlohmann::json RobotRun::finish() {
  srv_->end_of_source();
  srv_->wait_idle(o_.idle_ms, &g_stop);
  srv_->stop();
  const dr::RobotStats& r = srv_->stats();
  const rb::CorrectionStats& c = srv_->stage_stats();
  if (r.malformed() + r.foreign != 0)
    std::fprintf(stderr, "seamstream: warning: robot: %llu malformed datagrams and %llu from another address were not answered\n",
                 static_cast<unsigned long long>(r.malformed()), static_cast<unsigned long long>(r.foreign));
  if (r.late != 0)
    std::fprintf(stderr, "seamstream: warning: robot: %llu of %llu answers were later than the cycle\n",
                 static_cast<unsigned long long>(r.late), static_cast<unsigned long long>(r.answers));
  if (c.held_lost != 0)
    std::fprintf(stderr, "seamstream: warning: robot: the seam was lost at the TCP for %llu cycles (correction held)\n",
                 static_cast<unsigned long long>(c.held_lost));
  if (c.vertices_dropped + r.queue_dropped != 0)
    std::fprintf(stderr, "seamstream: warning: robot: %llu seam vertices dropped before the TCP reached them\n",
                 static_cast<unsigned long long>(c.vertices_dropped + r.queue_dropped));
  if (r.cycles == 0) std::fprintf(stderr, "seamstream: warning: robot: no datagram from the robot\n");
  return robot_json(*srv_);
}

int run_file_robot(const RobotRunOptions& o, const SeamFileOptions& so, bool stats) {
  catch_signals();
  RobotRun robot(o);
  const SeamFileRun run = seam_of_file(so);
  for (const auto& v : run.vertices) robot.vertex(v);
  std::fprintf(stderr, "seamstream: robot: %zu seam vertices from %s\n", run.vertices.size(), so.in.c_str());
  if (run.vertices.empty()) std::fprintf(stderr, "seamstream: warning: --robot: no seam in %s: the correction stays 0\n", so.in.c_str());
  nlohmann::json j;
  j["robot"] = robot.finish();
  j["seam"] = {{"profiles", run.profiles}, {"vertices", run.stats.vertices}, {"lost", run.stats.lost}, {"tacks", run.stats.tacks}};
  if (stats) std::printf("%s\n", j.dump(2).c_str());
  return 0;
}

}  // namespace cli
