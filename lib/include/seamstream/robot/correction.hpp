// The correction stage: seam vertices in, each robot cycle the TCP correction that brings the TCP onto
// the seam (docs/robot_interfaces.md). Pure numbers: the drivers (drivers/robot/: KUKA RSI, ABB EGM) parse
// and format the wire; this stage never sees XML or protobuf.
//
// Per cycle, given the robot's actual TCP position p(n) (RSI's RIst, EGM's feedback):
//  1. The robot's lag K (cycles between a correction sent and its showing in p) is taken from the
//     configuration or estimated: of K = 0..kMaxLag, the one for which p(j) - T(j-1-K), the programmed
//     path, is smoothest (least second difference) over the last cycles; T(j) is the total correction
//     after cycle j, the sum of what was sent. Until the lag is known, one correction step is sent and
//     then held until p shows it.
//  2. The programmed position is q(n) = p(n) - T(n-1-K); the direction of motion d and the step per
//     cycle come from its history (at least min_motion_mm back, up to 10 mm when the history has it).
//  3. The aim point: the seam point of the chosen side whose projection on d equals where the TCP
//     will be when this cycle's correction shows, q(n)·d + (K + 1) x step, interpolated linearly
//     between the two vertices around it; plus torch_offset_mm along their torch direction and
//     cross_offset_mm along tangent x torch direction.
//  4. The total wanted: (aim - q(n)) with its component along d removed; the step is
//     gain x (wanted - T(n-1)), zero inside the deadband, clamped to max_step_mm (norm), the total
//     clamped to max_total_mm. Relative mode answers the step, absolute mode the total.
// No vertex around that travel yet, the seam lost there (a lost vertex, or vertices farther apart
// than max_gap_mm), a vertex older than max_age_ms, the source ended, no motion yet: the total is
// held (or ramped to zero at ramp_mm per cycle), and counted by reason.
//
// Memory: required_bytes(cfg) / create(cfg, arena, bytes, &status), the instance and its vertex ring
// in the caller's arena (kArenaAlignment); nothing allocated afterwards, nothing to destroy.
// Cost: push_vertex O(1); cycle O(log vertex_capacity + kMaxLag x kLagWindow), no allocation.
// Cortex-M7 (Cortex-M7 QEMU instruction count, scripts/check_m7_qemu.sh): see
// firmware_iface/include/seamstream/seamstream_robot.h.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/types.hpp"
#include "seamstream/seam/vertex.hpp"

namespace seamstream::robot {

enum class CorrMode : std::uint8_t { kRelative = 0, kAbsolute = 1 };
enum class OnLoss : std::uint8_t { kHold = 0, kRampToZero = 1 };

/// Largest robot lag estimated or configured, cycles.
inline constexpr int kMaxLag = 5;
/// Cycles of history the lag estimate looks at.
inline constexpr int kLagWindow = 24;

struct CorrectionConfig {
  std::int8_t side = -1;           ///< the seam side tracked, as SeamVertex::side: -1 or 1
  CorrMode mode = CorrMode::kRelative;
  float gain = 1.0f;               ///< share of the remaining error corrected a cycle, (0, 1]
  float deadband_mm = 0.002f;      ///< remaining errors shorter than this are not corrected
  float max_step_mm = 0.5f;        ///< longest change of the total in one cycle (clamped)
  float max_total_mm = 20.0f;      ///< longest total offset from the programmed path (clamped)
  float torch_offset_mm = 0.0f;    ///< aim this far from the root along the torch direction (into the air)
  float cross_offset_mm = 0.0f;    ///< aim this far along tangent x torch direction
  OnLoss on_loss = OnLoss::kHold;
  float ramp_mm = 0.05f;           ///< with kRampToZero: the total's decrease a held cycle
  std::uint32_t max_age_ms = 0;    ///< a vertex measured longer ago than this is lost (0: no limit)
  std::int8_t lag_cycles = -1;     ///< the robot's lag, 0..kMaxLag; -1: estimated
  float min_motion_mm = 0.5f;      ///< travel the direction of motion is taken over
  float max_gap_mm = 5.0f;         ///< vertices farther apart than this along d: the seam is lost between
  double quantum_mm = 0.0;         ///< what the wire carries: every step rounded to it (RSI 0.0001; 0: none)
  std::uint32_t vertex_capacity = 4096;  ///< vertices of the side held; the oldest go first
};

/// Why a cycle held (or ramped) instead of tracking.
enum class CycleState : std::uint8_t {
  kTracking = 0,
  kNoSeamYet,    ///< no vertex at or beyond the TCP's travel yet (or none before it)
  kLost,         ///< lost there: a lost vertex, a hole wider than max_gap_mm, or too old
  kEnded,        ///< the source ended and the TCP is past its last vertex
  kNoMotion,     ///< the direction of motion is not known yet
  kLagUnknown,   ///< a step was sent and the robot has not shown it yet (the lag is being measured)
};
const char* cycle_state_name(CycleState s) noexcept;

struct CycleIn {
  double tcp_mm[3] = {0, 0, 0};  ///< the actual TCP position, base frame
  std::uint64_t now_ns = 0;      ///< now, in the clock of the vertices' timestamps
};

struct CycleOut {
  double corr_mm[3] = {0, 0, 0};   ///< what to send: relative, this cycle's step; absolute, the total
  double total_mm[3] = {0, 0, 0};  ///< the total offset after this cycle, base frame
  double dir[3] = {0, 0, 0};       ///< the direction of motion (unit; 0 when not known)
  std::uint32_t age_ms = 0;        ///< now - the aim's vertex time (the older of the two), ms
  CycleState state = CycleState::kNoMotion;
  bool clamped = false;            ///< the step or the total was clamped
  std::int8_t lag = -1;            ///< the lag in use (-1: not known yet)
};

struct CorrectionStats {
  std::uint64_t cycles = 0, tracking = 0;
  std::uint64_t held_no_seam = 0, held_lost = 0, held_ended = 0, held_no_motion = 0, held_lag = 0;
  std::uint64_t clamped_step = 0, clamped_total = 0, deadband = 0;
  std::uint64_t vertices = 0, vertices_lost = 0, vertices_other_side = 0, vertices_bad = 0;
  std::uint64_t vertices_dropped = 0;  ///< pushed out of the full ring
  std::uint64_t stale = 0;             ///< cycles whose aim was too old (also in held_lost)
  std::uint64_t resyncs = 0;           ///< history restarts (the robot was silent, or restarted)
  std::uint64_t lag_changes = 0;
  double largest_mm = 0;               ///< the longest total offset sent
  /// Every cycle tracked or held for one reason.
  bool balanced() const noexcept {
    return cycles == tracking + held_no_seam + held_lost + held_ended + held_no_motion + held_lag;
  }
};

class CorrectionStage {
 public:
  /// Bytes create() needs for cfg (0 when cfg is invalid).
  static std::size_t required_bytes(const CorrectionConfig& cfg) noexcept;
  /// The stage in arena (at least required_bytes, kArenaAlignment-aligned); null with *status set
  /// (kBadArgument, kBufferTooSmall, kMisaligned) otherwise.
  static CorrectionStage* create(const CorrectionConfig& cfg, void* arena, std::size_t bytes, Status* status) noexcept;

  /// A seam vertex (base frame). Other sides are counted and skipped; a lost vertex breaks the seam
  /// there; non-finite geometry is counted (vertices_bad) and breaks it too. O(1).
  void push_vertex(const seam::SeamVertex& v) noexcept;
  /// The source ended: past its last vertex the stage holds (kEnded), not waits.
  void end_of_source() noexcept { ended_ = true; }
  /// One robot cycle. O(log capacity + kMaxLag x kLagWindow).
  void cycle(const CycleIn& in, CycleOut* out) noexcept;
  /// Cycles were missed (the robot was silent, or restarted): the position history starts again,
  /// the total, the lag and the direction of motion are kept.
  void resync() noexcept;

  const CorrectionStats& stats() const noexcept { return st_; }
  const CorrectionConfig& config() const noexcept { return cfg_; }
  int lag() const noexcept { return lag_; }

 private:
  struct Vtx {
    double root[3];
    float dir[3], tangent[3];
    std::uint64_t ts;
    bool break_before;  // the seam was lost between this vertex and the one before it
  };
  static constexpr int kHist = 64;  // power of two, > kLagWindow + kMaxLag + 3
  static constexpr double kBaselineMm = 10.0;  // longest history the direction of motion is taken over
  CorrectionStage() = default;
  bool lookup(double s, const double d[3], std::uint64_t now, double aim[3], std::uint32_t* age, CycleState* why) const noexcept;
  std::uint32_t find(double s, const double d[3], double sign) const noexcept;
  void estimate_lag() noexcept;
  bool motion(double d[3], double* step) const noexcept;
  const double* total_at(std::int64_t j) const noexcept;
  void hold(CycleOut* out, CycleState why) noexcept;
  void finish(const double total[3], CycleOut* out) noexcept;
  void track(const double q[3], const double aim[3], CycleOut* out) noexcept;
  void quantise(double t[3]) const noexcept;
  static double round_to(double v, double q) noexcept;

  CorrectionConfig cfg_{};
  Vtx* ring_ = nullptr;
  std::uint32_t head_ = 0, count_ = 0;  // oldest at head
  bool pending_break_ = false, ended_ = false;
  // History: positions p(j), programmed q(j) and totals T(j) of the last kHist cycles.
  double p_[kHist][3] = {}, t_[kHist][3] = {};
  std::int64_t n_ = 0;       // cycles seen
  std::int64_t first_ = 0;   // first cycle of the current history (after a resync)
  double t_before_[3] = {0, 0, 0};  // the total before the history's first cycle
  double total_[3] = {0, 0, 0};
  double dir_[3] = {0, 0, 0}, step_ = 0;
  bool have_dir_ = false;
  int lag_ = -1;
  std::int64_t probe_at_ = -1;  // the cycle a step was sent while the lag was unknown
  CorrectionStats st_{};
};

}  // namespace seamstream::robot
