// Helpers shared by the seamstream commands: argument parsing, option sets, progress, JSON.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"

namespace ss = seamstream;
using Clock = std::chrono::steady_clock;

namespace cli {

struct Args {
  std::vector<std::string> pos;
  std::map<std::string, std::string> opt;
  bool has(const char* k) const { return opt.count(k) != 0; }
  std::string get(const char* k, const std::string& d = "") const {
    auto it = opt.find(k);
    return it == opt.end() ? d : it->second;
  }
};

inline const char* kFlags[] = {"--stats", "--quiet", "--error", "--no-error", "--deliver-incomplete", "--intensity",
                               "--no-floor"};

inline bool is_flag(const std::string& s) {
  for (const char* f : kFlags)
    if (s == f) return true;
  return false;
}

[[noreturn]] inline void die(const std::string& msg, int code = 2) {
  std::fprintf(stderr, "seamstream: %s\n", msg.c_str());
  std::exit(code);
}

inline Args parse(int argc, char** argv, int from) {
  Args a;
  for (int i = from; i < argc; ++i) {
    std::string s = argv[i];
    if (s.rfind("--", 0) == 0) {
      const auto eq = s.find('=');
      if (eq != std::string::npos) {
        a.opt[s.substr(0, eq)] = s.substr(eq + 1);
      } else if (is_flag(s)) {
        a.opt[s] = "1";
      } else {
        if (i + 1 >= argc) die("option " + s + " needs a value");
        a.opt[s] = argv[++i];
      }
    } else {
      a.pos.push_back(s);
    }
  }
  return a;
}

inline double num(const Args& a, const char* k, double d) {
  if (!a.has(k)) return d;
  const std::string v = a.get(k);
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !std::isfinite(x)) die(std::string("option ") + k + ": '" + v + "' is not a number");
  return x;
}

inline void check_known(const Args& a, std::initializer_list<const char*> known) {
  for (const auto& kv : a.opt) {
    bool ok = false;
    for (const char* k : known) ok = ok || kv.first == k;
    if (!ok) die("unknown option " + kv.first + " (see 'seamstream help')");
  }
}

#define SIM_OPTIONS "--length-mm", "--flange-width-mm", "--web-height-mm", "--weld-leg-mm", "--convexity-mm", \
    "--step-mm", "--points-per-profile", "--sensors", "--noise-mm", "--dropout", "--outlier", "--tilt-deg",     \
    "--warp-mm", "--sensor-tilt-deg", "--standoff-mm", "--seed"

inline ss::SimConfig sim_config(const Args& a) {
  ss::SimConfig c;
  c.length_mm = static_cast<float>(num(a, "--length-mm", c.length_mm));
  c.flange_width_mm = static_cast<float>(num(a, "--flange-width-mm", c.flange_width_mm));
  c.web_height_mm = static_cast<float>(num(a, "--web-height-mm", c.web_height_mm));
  c.weld_leg_mm = static_cast<float>(num(a, "--weld-leg-mm", c.weld_leg_mm));
  c.weld_convexity_mm = static_cast<float>(num(a, "--convexity-mm", c.weld_convexity_mm));
  c.travel_step_mm = static_cast<float>(num(a, "--step-mm", c.travel_step_mm));
  c.points_per_profile = static_cast<std::uint32_t>(num(a, "--points-per-profile", c.points_per_profile));
  c.sensors = static_cast<std::uint32_t>(num(a, "--sensors", c.sensors));
  c.range_noise_mm = static_cast<float>(num(a, "--noise-mm", c.range_noise_mm));
  c.dropout = static_cast<float>(num(a, "--dropout", c.dropout));
  c.outlier = static_cast<float>(num(a, "--outlier", c.outlier));
  c.tilt_deg = static_cast<float>(num(a, "--tilt-deg", c.tilt_deg));
  c.warp_mm = static_cast<float>(num(a, "--warp-mm", c.warp_mm));
  c.sensor_tilt_deg = static_cast<float>(num(a, "--sensor-tilt-deg", c.sensor_tilt_deg));
  c.standoff_mm = static_cast<float>(num(a, "--standoff-mm", c.standoff_mm));
  c.seed = static_cast<std::uint64_t>(num(a, "--seed", static_cast<double>(c.seed)));
  if (c.points_per_profile < 2 || c.points_per_profile > 65536) die("--points-per-profile must be 2..65536");
  if (c.sensors < 1 || c.sensors > 2) die("--sensors must be 1 or 2");
  if (!(c.travel_step_mm > 0) || !(c.length_mm > 0)) die("--step-mm and --length-mm must be positive");
  return c;
}

inline ss::Config stage_config(const Args& a) {
  ss::Config c;
  if (a.has("--mode") && !ss::parse_mode(a.get("--mode").c_str(), &c.mode))
    die("--mode: '" + a.get("--mode") + "' is not one of octree, bbox, random, gravity, curvature");
  c.cell_mm = static_cast<float>(num(a, "--cell-mm", 0));
  c.sub_mm = static_cast<float>(num(a, "--sub-mm", 0));
  c.flat_keep = static_cast<float>(num(a, "--flat-keep", c.flat_keep));
  c.steep_keep = static_cast<float>(num(a, "--steep-keep", c.steep_keep));
  c.threshold = static_cast<float>(num(a, "--threshold", c.threshold));
  c.target_keep = static_cast<float>(num(a, "--target-keep", 0));
  c.seed = static_cast<std::uint64_t>(num(a, "--seed", 1));
  const std::string dl = a.get("--dilate", "cross");
  if (dl == "cross") c.dilate = ss::Dilate::kCrossSection;
  else if (dl == "full") c.dilate = ss::Dilate::kFull;
  else if (dl == "none") c.dilate = ss::Dilate::kNone;
  else die("--dilate: '" + dl + "' is not cross, full or none");
  const std::string tm = a.get("--threshold-mode", "auto");
  if (tm == "mean") c.threshold_mode = ss::ThresholdMode::kMean;
  else if (tm != "auto") die("--threshold-mode: '" + tm + "' is not auto or mean");
  const std::string ax = a.get("--travel-axis", "x");
  if (ax == "x") c.travel_axis = 0;
  else if (ax == "y") c.travel_axis = 1;
  else if (ax == "z") c.travel_axis = 2;
  else die("--travel-axis: '" + ax + "' is not x, y or z");
  c.cell_floor = !a.has("--no-floor");
  if (c.cell_mm < 0 || c.sub_mm < 0) die("--cell-mm and --sub-mm must not be negative");
  if (c.flat_keep < 0 || c.flat_keep > 1) die("--flat-keep must be within 0..1");
  if (!(c.steep_keep > 0) || c.steep_keep > 1) die("--steep-keep must be within (0, 1]");
  if (c.target_keep < 0 || c.target_keep > 1) die("--target-keep must be within 0..1");
  if (c.threshold < 0) die("--threshold must not be negative");
  return c;
}

inline double peak_rss_mib() {
  struct rusage ru {};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;
}

// Progress on stderr, only when stderr is a terminal, at most four times a second.
class Progress {
 public:
  explicit Progress(bool enabled) : on_(enabled && isatty(2) != 0) {}
  void update(double fraction, std::uint64_t points) {
    if (!on_) return;
    const auto now = Clock::now();
    if (now - last_ < std::chrono::milliseconds(250)) return;
    last_ = now;
    std::fprintf(stderr, "\rseamstream: %5.1f%%  %.2f M points", 100.0 * fraction, static_cast<double>(points) / 1e6);
    std::fflush(stderr);
    shown_ = true;
  }
  void done() {
    if (shown_) std::fprintf(stderr, "\r%60s\r", "");
  }

 private:
  bool on_;
  bool shown_ = false;
  Clock::time_point last_{};
};

/// The stage's counters and derived figures as one JSON object (the --stats output).
nlohmann::json stats_json(const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                          std::size_t state_bytes);

/// Prints stats_json() with the fields of `extra` (a JSON object) added, on one line.
void print_stats_json(std::FILE* o, const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                      std::size_t state_bytes, const nlohmann::json& extra);

/// True when both paths name the same existing file (also through links).
bool same_file(const std::string& a, const std::string& b);

/// The commands, one file each (cmd_NAME.cpp).
int cmd_simplify(const Args& a);
int cmd_sim(const Args& a);
int cmd_sim_udp(const Args& a);
int cmd_demo(const Args& a);
int cmd_table2(const Args& a);
int cmd_bench_memory(const Args& a);
int cmd_record(const Args& a);
int cmd_run(const Args& a);
int cmd_receive(const Args& a);
int cmd_keygen(const Args& a);
int cmd_bench_link(const Args& a);

/// Table 2 helpers (cmd_table2.cpp), shared with the demo.
std::vector<ss::MethodResult> table2(const ss::SimConfig& sc, float target, bool with_error);
void print_table2(const std::vector<ss::MethodResult>& rows, bool with_error);

}  // namespace cli
