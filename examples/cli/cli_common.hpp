// Helpers shared by the seamstream commands: option sets (CLI11), progress, JSON.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/filter/stream_filter.hpp"
#include "seamstream/host/filters.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/registration.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/simplifier.hpp"

namespace ss = seamstream;
using Clock = std::chrono::steady_clock;

namespace cli {

/// True while a progress line (Progress, below) is on the terminal without its end.
inline bool& progress_line_open() {
  static bool open = false;
  return open;
}

/// Every message ends its line: an open progress line is ended first, the message's own trailing
/// newlines and spaces are dropped, and exactly one newline follows it.
inline void say(const std::string& msg) {
  if (progress_line_open()) std::fputc('\n', stderr);
  progress_line_open() = false;
  std::size_t n = msg.size();
  while (n > 0 && (msg[n - 1] == '\n' || msg[n - 1] == '\r' || msg[n - 1] == ' ')) --n;
  std::fprintf(stderr, "seamstream: %.*s\n", static_cast<int>(n), msg.c_str());
}

[[noreturn]] inline void die(const std::string& msg, int code = 2) {
  say(msg);
  std::exit(code);
}

/// The one number grammar of the command line, for every option and every field inside one
/// (K:MULT, AXIS:MIN:MAX, LEAF, a port): an optional '-', decimal digits with an optional fraction,
/// an optional exponent (e or E, an optional sign, digits). Not accepted, unlike strtod or stoul:
/// hexadecimal (0x10), inf, nan, a leading '+' or space, anything after the number.
bool parse_real(const std::string& s, double* x);
/// Decimal digits only, no sign, no leading zero (but "0" itself), at most `max`.
bool parse_count(const std::string& s, std::uint64_t max, std::uint64_t* v);
/// filter --sor's largest K: the whole-cloud search grows with N x K (K = 100,000 ran for minutes).
constexpr unsigned kMaxSorK = 1000;

/// A numeric option's documented range: a finite number within [lo, hi], an integer when `integer`.
/// Checked on the text before CLI11 converts it (so "-1" never wraps into an unsigned field), shown
/// in --help, and named in the one-line error (exit 2).
CLI::Validator within(double lo, double hi, bool integer = false);
/// Like within(), and 0 is also accepted (the option's help says what 0 means: derive, off, no limit).
CLI::Validator zero_or_within(double lo, double hi, bool integer = false);

/// The simulator's options, bound into `c` (sim, sim --udp, demo, table2, bench-link, bench-memory).
void add_sim_options(CLI::App* app, ss::SimConfig* c);

/// The pipeline stage's options (simplify, run).
struct StageOptions {
  ss::Config c;
  std::string mode = "octree", dilate = "cross", threshold_mode = "auto", travel_axis = "x";
  std::string voxel;  ///< --voxel LEAF:nearest: the improved voxel grid (gravity mode, one sub-cube a cell)
  double target_keep = 0;
  bool no_floor = false;
  CLI::Option* travel_axis_opt = nullptr;
  CLI::Option* target_keep_opt = nullptr;
  CLI::Option* mode_opt = nullptr;
  CLI::Option* cell_opt = nullptr;
  CLI::Option* sub_opt = nullptr;
  bool axis_given() const { return travel_axis_opt != nullptr && travel_axis_opt->count() > 0; }
  /// The stage's configuration from the parsed options.
  ss::Config config() const;
};
void add_stage_options(CLI::App* app, StageOptions* s);

/// "AXIS:MIN:MAX" of --pass-through; dies with the option's form on anything else.
ss::filters::Limit parse_limit(const std::string& s);
/// "K:MULT" of --sor (MULT 1 when left out); dies on anything else.
void parse_sor(const std::string& s, unsigned* k, double* mult);

/// Paper 003's filters in the stream, in front of the stage (simplify, run): --pass-through and
/// --sor, the scan grid's outlier test (filter/stream_filter.hpp).
struct StreamFilterOptions {
  std::vector<std::string> pass;
  std::string sor;
};
void add_stream_filter_options(CLI::App* app, StreamFilterOptions* o);

/// The stream filter the options ask for, its memory with it; inactive when none was asked for.
/// push() hands each filtered scanline to `next` (after flush(), the one held back).
/// The stream filter's configuration from the options; false when no filter was asked for. Dies on
/// an unusable one.
bool stream_filter_config(const StreamFilterOptions& o, std::uint32_t max_scanline, ss::filter::StreamFilterConfig* out);
/// {"filters": {...}} for the --stats JSON.
nlohmann::json stream_filter_json(const ss::filter::StreamFilterStats& s);

class StreamFilterStage {
 public:
  StreamFilterStage(const StreamFilterOptions& o, std::uint32_t max_scanline);
  bool active() const { return active_; }
  void push(const ss::Scanline& l, const std::function<void(const ss::Scanline&)>& next);
  void flush(const std::function<void(const ss::Scanline&)>& next);
  /// {"filters": {...}} for the --stats JSON (an empty object when inactive).
  nlohmann::json stats() const;

 private:
  bool active_ = false;
  std::vector<unsigned char> mem_;
  ss::filter::StreamFilter f_;
  const std::function<void(const ss::Scanline&)>* next_ = nullptr;
};

/// A command: its CLI11 subcommand and what runs when it was given.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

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
    progress_line_open() = true;
  }
  void done() {
    if (shown_) std::fprintf(stderr, "\r%60s\r", "");
    progress_line_open() = false;
  }

 private:
  bool on_;
  bool shown_ = false;
  Clock::time_point last_{};
};

/// More than 1% of the finite input rejected as late or outside: said on stderr, with `hint` (what to
/// try) after the counts. `what` names the input.
void warn_on_loss(const ss::Stats& s, const std::string& what, const std::string& hint);
/// A --target-keep missed by more than 20% (or kept above by the one-point floor): said on stderr.
void warn_on_target(const ss::Stats& s, float target, const std::string& path);
/// More than 5% of the finite input thinned in full cells: said on stderr, with `hint` (what to try).
void warn_on_full_cells(const ss::Stats& s, float cell_mm, std::uint32_t cell_points, const std::string& path,
                        const char* hint);
/// The stage's counters and derived figures as one JSON object (the --stats output).
nlohmann::json stats_json(const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                          std::size_t state_bytes);

/// Prints stats_json() with the fields of `extra` (a JSON object) added, on one line.
void print_stats_json(std::FILE* o, const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                      std::size_t state_bytes, const nlohmann::json& extra);

/// True when both paths name the same existing file (also through links).
bool same_file(const std::string& a, const std::string& b);

/// A named file of a command line: the option that gave it ("IN", "--out") and its path (empty:
/// not given, skipped).
struct NamedFile {
  std::string option, path;
};
/// The rule every command follows before it opens an output: no output names an input, and no two
/// outputs name one file. Two names are one file when both exist and have one st_dev/st_ino (a
/// hard link, a symbolic link, another spelling), or when their canonical paths agree. Character
/// devices (/dev/null, a terminal) are exempt. Dies with exit 2 (a bad command line) naming both options otherwise,
/// before anything is written, so the input is untouched.
void refuse_outputs_over_inputs(const char* command, const std::vector<NamedFile>& inputs, const std::vector<NamedFile>& outputs);
/// The file a --source names (pcap:F, usbcap:F, file:F), or "" for a live or directory source.
std::string source_file(const std::string& source);

/// Every point of a cloud file (any format simplify reads), with a progress line; dies with the
/// reader's message on an error.
std::vector<ss::Point> read_whole_cloud(const std::string& path, bool quiet);

/// The length unit of a cloud file (docs/cli.md, "Units"): --units when given ("mm", "m"; "auto"
/// or empty: not given); else a unit a header comment names (CloudInfo::units); else the format's
/// convention: PCD metres (PCL's, which its grabbers and tools write), unless the first 65,536
/// points span more than kPcdMmExtent units along an axis (the central 98% stretched to 100%: no
/// depth camera sees 50 m, so such a file is in mm); PLY and XYZ mm (the project's own).
struct CloudUnits {
  std::string name = "mm";  ///< "mm" or "m"
  std::string from;         ///< given, header, extent, pcd, ply, xyz
  float to_mm = 1.0f;
  std::string why;          ///< the reason, for the stderr line
};
constexpr double kPcdMmExtent = 50.0;
CloudUnits cloud_units(const std::string& given, const std::string& path, const ss::io::CloudInfo& info);
/// "seamstream: PATH: lengths in metres (why); --units mm if not" on stderr.
void say_units(const std::string& path, const CloudUnits& u);
/// The option every cloud command shares: --units auto|mm|m, default auto.
CLI::Option* add_units_option(CLI::App* c, std::string* units, const std::string& help);

/// The commands, one file each (cmd_NAME.cpp): each adds its subcommand and options to `app`.
Command add_simplify(CLI::App& app);
Command add_sim(CLI::App& app);  // sim OUT, and sim --udp (cmd_sim_udp.cpp)
Command add_demo(CLI::App& app);
Command add_table2(CLI::App& app);
Command add_bench_memory(CLI::App& app);
Command add_record(CLI::App& app);
Command add_run(CLI::App& app);
Command add_receive(CLI::App& app);
Command add_keygen(CLI::App& app);
Command add_bench_link(CLI::App& app);
Command add_laser_line(CLI::App& app);
Command add_bench_line(CLI::App& app);
Command add_calibrate_plane(CLI::App& app);
Command add_usb_list(CLI::App& app);
Command add_genicam_list(CLI::App& app);
Command add_seam(CLI::App& app);
Command add_filter(CLI::App& app);
Command add_register(CLI::App& app);
/// register's and inspect's JSON: the directions point to plane left alone ("rx" .. "tz"), and a
/// transform as four rows (cmd_register.cpp).
nlohmann::json unconstrained_json(unsigned bits);
nlohmann::json transform_json(const seamstream::reg::Transform& t);
/// register's and inspect's --method: the option (icp, point-to-plane, sac-ia+icp) and its value.
void add_method_option(CLI::App* c, std::string* method, const std::string& help);
seamstream::reg::Method method_of(const std::string& name);
Command add_inspect(CLI::App& app);

/// simplify's work, also behind run --source file:CLOUD.
struct SimplifyOptions {
  std::string in, out, units = "auto", picture;
  StageOptions stage;
  StreamFilterOptions filt;
  double slice_mm = 0;
  std::uint32_t threads = 1;  ///< --threads: lanes of the split simplifier (1: the Simplifier itself)
  bool stats = false, quiet = false;
  /// run --source file: --sink: lib's pipeline also encodes the robot link's frames with *frames,
  /// every scanline stamped by now_ns(); each frame goes to on_frame, and on_encoder is told the
  /// pipeline's encoder once it exists. finish() runs at the end, before the counters are printed;
  /// its JSON object is added to them.
  const ss::proto::frame::EncoderConfig* frames = nullptr;
  std::uint64_t (*now_ns)() = nullptr;
  std::function<void(const std::uint8_t*, std::size_t)> on_frame;
  std::function<void(ss::proto::frame::Encoder*)> on_encoder;
  std::function<nlohmann::json()> finish;
};
int simplify_file(const SimplifyOptions& o);

/// The scanner emulator (sim --udp).
struct SimUdpOptions {
  std::string udp, encoding = "int16";
  double rate = 1000;
  std::uint32_t loops = 1, mtu = 1500;
  bool intensity = false, quiet = false;
};
int sim_udp(const SimUdpOptions& o, const ss::SimConfig& sc);

/// Camera frames of the simulated scan (sim --frames DIR, cmd_sim_frames.cpp).
/// flat_mm finite: frames of a flat calibration target at that height instead (calibrate-plane's input).
/// How the frames look: bit depth, stripe brightness (of full scale; above 1 it clips), speckle
/// contrast, and the web's reflection in the flange (of the stripe's brightness; 0: none).
struct FrameLook {
  unsigned bits = 8;
  double peak = 0.75, speckle = 0.1, reflection = 0.25;
  double full() const { return bits == 8 ? 255.0 : (bits == 12 ? 4095.0 : 65535.0); }
};
int sim_frames(const std::string& dir, const ss::SimConfig& sc, std::uint32_t width, std::uint32_t height, double flat_mm,
               const FrameLook& look);

/// Table 2 helpers (cmd_table2.cpp), shared with the demo.
std::vector<ss::MethodResult> table2(const ss::SimConfig& sc, float target, bool with_error, const ss::Config& base = ss::Config{});
void print_table2(const std::vector<ss::MethodResult>& rows, bool with_error);

}  // namespace cli
