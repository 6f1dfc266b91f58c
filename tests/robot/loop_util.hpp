// Closed-loop tests' helpers: scans from `seamstream sim`, the true seam in the robot's base frame,
// `seamstream run --robot` in the background and a robot simulator (examples/robot_sim) against it.
#pragma once

#include <gtest/gtest.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace loop {

using M4 = std::array<double, 16>;

inline M4 identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }
inline M4 rot_z(double deg, double tx, double ty, double tz) {
  const double a = deg * M_PI / 180, c = std::cos(a), s = std::sin(a);
  return {c, -s, 0, tx, s, c, 0, ty, 0, 0, 1, tz, 0, 0, 0, 1};
}
inline M4 rot_y(double deg, double tx, double ty, double tz) {
  const double a = deg * M_PI / 180, c = std::cos(a), s = std::sin(a);
  return {c, 0, s, tx, 0, 1, 0, ty, -s, 0, c, tz, 0, 0, 0, 1};
}
inline std::array<double, 3> apply(const M4& m, double x, double y, double z) {
  return {m[0] * x + m[1] * y + m[2] * z + m[3], m[4] * x + m[5] * y + m[6] * z + m[7], m[8] * x + m[9] * y + m[10] * z + m[11]};
}

inline std::string read_file(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// Runs argv with stdout and stderr to files; returns the child's pid.
inline pid_t spawn(const std::vector<std::string>& argv, const std::string& out, const std::string& err) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> a;
  for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, a[0], &fa, nullptr, a.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}
inline int wait_exit(pid_t pid) {
  int st = 0;
  if (waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/// Waits (up to timeout_s) for a line containing `what` in a file; the line, empty on timeout.
inline std::string wait_line(const std::string& file, const std::string& what, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
    std::istringstream s(read_file(file));
    for (std::string l; std::getline(s, l);)
      if (l.find(what) != std::string::npos) return l;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return "";
}

/// The port in "listening on A.B.C.D:PORT".
inline int port_of(const std::string& line) {
  const auto at = line.find("listening on ");
  if (at == std::string::npos) return 0;
  const auto colon = line.find(':', at);
  return colon == std::string::npos ? 0 : std::atoi(line.c_str() + colon + 1);
}

inline void write_transform(const std::string& path, const M4& m) {
  std::ofstream f(path);
  for (int r = 0; r < 4; ++r) f << m[4 * r] << ' ' << m[4 * r + 1] << ' ' << m[4 * r + 2] << ' ' << m[4 * r + 3] << '\n';
}

/// The simulator's true seam of one side (its --truth-seam CSV) through m, as the robot simulator's
/// --truth (travel along +X from start_x, base y, base z); the base point at travel 0 in *first.
inline void write_truth(const std::string& seam_csv, int side, const M4& m, const std::string& out,
                        std::array<double, 3>* first) {
  std::istringstream s(read_file(seam_csv));
  std::string l;
  std::getline(s, l);  // header
  std::vector<std::array<double, 3>> pts;
  while (std::getline(s, l)) {
    double v[5];
    if (std::sscanf(l.c_str(), "%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3], &v[4]) != 5) continue;
    if (static_cast<int>(v[0]) != side) continue;
    pts.push_back(apply(m, v[2], v[3], v[4]));
  }
  ASSERT_GT(pts.size(), 10u);
  *first = pts.front();
  std::ofstream f(out);
  f << "travel_mm,y,z\n";
  char b[128];
  for (const auto& p : pts) {
    std::snprintf(b, sizeof b, "%.5f,%.5f,%.5f\n", p[0] - first->at(0), p[1], p[2]);
    f << b;
  }
}

/// Makes `path` by `cmd` once (ctest runs every test in a process of its own, maybe at once).
inline bool make_once(const std::string& path, const std::string& cmd) {
  struct stat st{};
  if (stat(path.c_str(), &st) == 0) return true;
  return std::system(cmd.c_str()) == 0;
}

}  // namespace loop

namespace loop {

/// One closed loop: seamstream run --robot URL on `scan` through `xf`, the simulator `sim_argv`
/// (its --sensor, --start, --truth, --log added) against it.
struct Loop {
  std::string dir, tag, scan;  // scan: path without .ply / .csv
  M4 xf = identity();
  int side = -1;
  std::string url;             // rsi://127.0.0.1:0?... or egm://...
  std::vector<std::string> sim_argv;
  double offset_y = 1.5, offset_z = 1.0;  // the robot's start off the seam
  nlohmann::json sim, run;
  int sim_rc = -1, run_rc = -1;
  std::string run_err, sim_err;
};

inline void run_loop(Loop& l) {
  const std::string w = l.dir + "/" + l.tag;
  write_transform(w + ".xf", l.xf);
  std::array<double, 3> first{};
  write_truth(l.scan + ".csv", l.side, l.xf, w + ".truth.csv", &first);
  const pid_t ss = spawn({SEAMSTREAM_CLI, "run", "--source", "file:" + l.scan + ".ply", "--seam", "--transform", w + ".xf",
                          "--robot", l.url, "--robot-idle-ms", "400", "--stats", "--quiet"},
                         w + ".run.json", w + ".run.err");
  ASSERT_GT(ss, 0);
  const int port = port_of(wait_line(w + ".run.err", "listening on", 20));
  ASSERT_GT(port, 0) << read_file(w + ".run.err");
  ASSERT_FALSE(wait_line(w + ".run.err", "seam vertices from", 60).empty()) << read_file(w + ".run.err");
  char start[96];
  std::snprintf(start, sizeof start, "%.4f,%.4f,%.4f", first[0], first[1] + l.offset_y, first[2] + l.offset_z);
  // The simulated controller runs real-time as a controller does (chrt), so that a loaded host's
  // scheduling does not make its own deadlines late.
  std::vector<std::string> a = {"/usr/bin/chrt", "-f", "10"};
  a.insert(a.end(), l.sim_argv.begin(), l.sim_argv.end());
  for (const std::string& x : {std::string("--sensor"), "127.0.0.1:" + std::to_string(port), std::string("--start"),
                               std::string(start), std::string("--dir"), std::string("1,0,0"), std::string("--truth"),
                               w + ".truth.csv", std::string("--settle-mm"), std::string("20"), std::string("--log"),
                               w + ".robot.csv"})
    a.push_back(x);
  const pid_t sim = spawn(a, w + ".sim.json", w + ".sim.err");
  ASSERT_GT(sim, 0);
  l.sim_rc = wait_exit(sim);
  l.run_rc = wait_exit(ss);
  l.sim_err = read_file(w + ".sim.err");
  l.run_err = read_file(w + ".run.err");
  l.sim = nlohmann::json::parse(read_file(w + ".sim.json"), nullptr, false);
  l.run = nlohmann::json::parse(read_file(w + ".run.json"), nullptr, false);
  ASSERT_FALSE(l.sim.is_discarded()) << l.sim_err;
  ASSERT_FALSE(l.run.is_discarded()) << l.run_err;
}

}  // namespace loop

namespace loop {

inline const std::string kDir = SEAMSTREAM_LOOP_DIR;

// The scans, made once: 125 mm of T-joint (two sensors, one a weld side), plain and tacked.
inline void scans() {
  ASSERT_EQ(std::system(("mkdir -p " + kDir).c_str()), 0);
  const std::string sim = std::string(SEAMSTREAM_CLI) + " sim --length-mm 125 --points-per-profile 400 --quiet ";
  for (const char* n : {"plain", "tack"}) {
    const std::string base = kDir + "/" + n;
    const std::string extra = std::string(n) == "tack" ? "--tack-every-mm 25 --seed 11 " : "--seed 5 ";
    ASSERT_TRUE(loop::make_once(base + ".ply", "cd " + kDir + " && " + sim + extra + "--truth-seam " + base + ".tmp.csv " + base +
                                                   ".tmp.ply > /dev/null && mv " + base + ".tmp.csv " + base + ".csv && mv " +
                                                   base + ".tmp.ply " + base + ".ply"));
  }
}

}  // namespace loop
