// Shared parts of the robot controller simulators (KUKA RSI, ABB EGM):
// options, the programmed straight path and its frame, the loopback-only UDP
// sockets, the cycle clock with deadline accounting, the fault injection, the
// CSV log, the truth comparison and the JSON summary. Each protocol supplies
// the datagrams and the decoding of answers through the Protocol interface.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <netinet/in.h>

namespace robot_sim {

struct V3 {
  double x = 0, y = 0, z = 0;
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(double s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(V3 a, V3 b);
V3 cross(V3 a, V3 b);
double norm(V3 a);

// The programmed path's frame: x along the travel direction, z along the tool,
// y = z cross x (right-handed). Columns of the rotation base <- path.
struct PathFrame {
  V3 ex, ey, ez;
  V3 to_base(V3 p) const { return p.x * ex + p.y * ey + p.z * ez; }
  // KUKA A, B, C (deg): R = Rz(A) * Ry(B) * Rx(C).
  std::array<double, 3> kuka_abc() const;
  // Unit quaternion (w, x, y, z) of the same rotation.
  std::array<double, 4> quaternion() const;
};

struct Options {
  std::string sim;  // "rsi" or "egm"
  sockaddr_in sensor{};
  std::string sensor_text;
  V3 start{800.0, 0.0, 400.0};
  V3 dir{1, 0, 0};
  V3 tool_dir{0, 0, -1};
  double speed = 50.0;      // mm/s
  long cycles = -1;         // from --cycles or --length
  double length = -1.0;     // mm
  int lag = 0;              // cycles
  int cycle_ms = 4;
  double time_scale = 1.0;
  long max_late = 100;
  std::string log_path;
  long garbage_every = 0;
  bool garbage_before = true;
  long silent_at = -1, silent_for = 0;
  long restart_at = -1;
  bool restart_reset = false;
  long second_source_every = 0;
  std::string second_source_ip = "127.0.0.2";
  std::string truth_path;
  double settle_mm = 20.0;
  double corr_limit = 50.0;  // mm, norm of the total correction; 0 = none
  bool verbose = false;
  PathFrame frame;
};

// What one cycle's datagram describes.
struct CycleState {
  long cycle = 0;           // 0-based cycle index
  uint64_t counter = 0;     // RSI: IPOC; EGM: tm (ms)
  uint32_t seqno = 0;       // EGM header seqno
  V3 actual;                // TCP after corrections (lagged)
  V3 commanded;             // programmed + latest correction total
  V3 programmed;
  long late_total = 0;      // late answers so far
};

enum class AnswerKind { valid, dropped, stale, garbage_echo };

struct Answer {
  AnswerKind kind = AnswerKind::dropped;
  V3 raw;                   // the correction as sent (RSI RKorr X,Y,Z / EGM pathCorr.pos)
  std::string why;          // for dropped answers
};

class Protocol {
 public:
  virtual ~Protocol() = default;
  virtual std::string name() const = 0;
  virtual std::string datagram(const CycleState& s) = 0;
  virtual std::vector<std::string> garbage_kinds() const = 0;
  virtual std::string garbage(const std::string& kind, const CycleState& s) = 0;
  // A valid-looking datagram as another robot would send it.
  virtual std::string second_source(const CycleState& s) = 0;
  // Decode an answer received while the window of cycle s is open.
  virtual Answer decode(const char* data, size_t len, const CycleState& s) = 0;
  // Fold a valid answer's correction into the total correction (base frame).
  virtual void apply(const Answer& a, V3& total) = 0;
  // Whether a second valid answer in the same window replaces the first.
  virtual bool latest_wins() const = 0;
  // Extra protocol-specific fields for the JSON summary (already formatted "key": value pairs).
  virtual std::vector<std::string> summary_fields() const { return {}; }
};

// Argument parsing: common options plus protocol-specific ones.
using ExtraOption = std::function<bool(const std::string& name, const std::string& value)>;
// Returns std::nullopt after printing an error; exits 0 on --help.
std::optional<Options> parse_options(int argc, char** argv, const std::string& sim,
                                     const std::string& default_sensor, int default_cycle_ms,
                                     const std::vector<std::string>& extra_names, const ExtraOption& extra,
                                     const std::string& usage);

// Runs the simulation; returns the process exit status.
int run(const Options& o, Protocol& p);

bool parse_double(const std::string& s, double& out);

}  // namespace robot_sim
