// The robot's own real-time interfaces (docs/robot_interfaces.md): seamstream listens, the robot
// controller sends every cycle, seamstream answers each datagram to its source with the correction
// stage's output (lib/: seamstream/robot/correction.hpp).
//   rsi://ADDR:PORT[?config=FILE&...]  KUKA RSI, XML over UDP, <Rob> in, <Sen> out, IPOC echoed
//   egm://ADDR:PORT[?...]              ABB EGM path correction, EgmRobot in, EgmSensorPathCorr out
// A thread of its own receives, corrects and answers; the pipeline hands it seam vertices through a
// fixed queue. Nothing is allocated per datagram.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "seamstream/drivers/robot_codec.hpp"
#include "seamstream/robot/correction.hpp"
#include "seamstream/seam/vertex.hpp"

namespace seamstream::drivers {

struct RobotSpec {
  enum class Kind : std::uint8_t { kRsi, kEgm } kind = Kind::kRsi;
  std::uint32_t ip = 0;    ///< host order
  std::uint16_t port = 0;
  std::string config;      ///< rsi: the ETHERNET object's XML (empty: the defaults)
  robot::CorrectionConfig cc;
  std::string text;        ///< as given
};
/// rsi://ADDR:PORT or egm://ADDR:PORT with query keys: config=FILE (rsi), side=-1|1,
/// mode=relative|absolute (rsi; egm is absolute), gain, deadband_mm, max_step_mm, max_total_mm,
/// torch_offset_mm, cross_offset_mm, on_loss=hold|ramp, ramp_mm, max_age_ms, lag=auto|0..5,
/// max_gap_mm. False with *err naming what is wrong.
bool parse_robot_spec(const std::string& s, RobotSpec* out, std::string* err);

/// Answer time inside seamstream (receive timestamp to sendto), 1 us bins to 20 ms.
struct AnswerTimes {
  static constexpr std::uint32_t kBins = 20000;
  std::uint64_t bins[kBins + 1] = {};
  std::uint64_t n = 0;
  double max_us = 0;
  void add(double us) noexcept;
  double quantile(double q) const noexcept;
};

struct RobotStats {
  std::uint64_t datagrams = 0;   ///< every datagram received
  std::uint64_t cycles = 0;      ///< well-formed datagrams from the robot (each answered)
  std::uint64_t answers = 0;     ///< answers sent
  std::uint64_t send_errors = 0;
  std::uint64_t late = 0;        ///< answers later than the cycle
  std::uint64_t bad[static_cast<int>(RobotBad::kCount)] = {};  ///< malformed datagrams by reason
  std::uint64_t foreign = 0;     ///< from a second robot address (never answered)
  std::uint64_t restarts = 0;    ///< the robot came back from another port
  std::uint64_t counter_jumps = 0;  ///< RSI IPOC or EGM seqno not one cycle on
  std::uint64_t silences = 0;    ///< the robot silent mid-run
  std::uint64_t queue_dropped = 0;  ///< vertices the robot thread could not take in time
  std::uint64_t malformed() const noexcept {
    std::uint64_t s = 0;
    for (int i = 1; i < static_cast<int>(RobotBad::kCount); ++i) s += bad[i];
    return s;
  }
  /// Every datagram answered, refused as malformed, or foreign.
  bool balanced() const noexcept { return datagrams == cycles + malformed() + foreign && cycles == answers + send_errors; }
  AnswerTimes times;
};

/// Whether the robot has been silent for idle_ns at now_ns, its last datagram at last_ns (both
/// CLOCK_MONOTONIC). The answering thread may store a last_ns later than a now_ns read just before.
inline bool silent_for(std::uint64_t now_ns, std::uint64_t last_ns, std::uint64_t idle_ns) {
  return now_ns > last_ns && now_ns - last_ns >= idle_ns;
}

class RobotServer {
 public:
  /// Binds the socket, reads the RSI configuration, lays out the stage; null with *err.
  static std::unique_ptr<RobotServer> open(const RobotSpec& spec, std::string* err);
  ~RobotServer();
  RobotServer(const RobotServer&) = delete;
  RobotServer& operator=(const RobotServer&) = delete;

  /// Starts the answering thread: from now on every datagram is answered (a zero correction until
  /// the seam reaches the TCP).
  void start();
  /// A seam vertex (base frame) from the pipeline's thread; O(1), never blocks for long.
  void push_vertex(const seam::SeamVertex& v) noexcept;
  /// The source ended: past its last vertex the correction is held.
  void end_of_source() noexcept;
  /// Returns once the robot has been silent for idle_ms after its first datagram, or *stop is set.
  void wait_idle(std::uint32_t idle_ms, const std::atomic<bool>* stop);
  /// Stops the thread. The stats are final afterwards.
  void stop();

  std::uint16_t port() const noexcept { return port_; }
  const RobotStats& stats() const noexcept { return st_; }
  const robot::CorrectionStats& stage_stats() const noexcept;
  const RobotSpec& spec() const noexcept { return spec_; }
  int lag() const noexcept;

 private:
  struct Impl;
  RobotServer() = default;
  void loop();
  void datagram(std::size_t n, std::uint32_t ip, std::uint16_t port, std::uint64_t rx_real_ns);
  bool from_robot(std::uint32_t ip, std::uint16_t port, std::uint64_t now);
  void counter(std::uint64_t value, std::uint64_t one_cycle);
  void correct(const double tcp[3], robot::CycleOut* out);
  void sent(std::size_t n, std::uint32_t ip, std::uint16_t port, std::uint64_t rx_real_ns);
  void watch_silence(std::uint64_t now);
  RobotSpec spec_;
  std::uint16_t port_ = 0;
  RobotStats st_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace seamstream::drivers
