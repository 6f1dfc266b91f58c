// The simplifier over more than one core: one Simplifier a lane, scanlines split by sensor
// (sensor_id % lanes), the lanes' finished cells merged back in input order (docs/algorithm.md,
// "More than one core").
//
// The library creates no threads. The caller owns them and calls, from each:
//   producer thread  push() scanlines (copied into the lane's input channel), finish() at the end
//   lane thread(s)   step(lane): one scanline (or the end of scan) through that lane's Simplifier;
//                    its finished cells go into the lane's output channel
//   merger thread    poll(): the lanes' cells, in the order of the scanlines that finished them,
//                    to the emit callback
// One thread may play several parts (the producer and merger must then be the same thread, and a
// lane thread may also be one of them); each part is one thread at a time. Hand-over between them
// through fixed SPSC channels (core/point_channel.hpp) in the caller's arena: no allocation, no
// lock, no OS call.
//
// Deterministic: every lane sees its sensors' scanlines in input order, so its output is the same
// whatever the timing, and the merge takes, for each scanline pushed (then for each lane's end of
// scan, in lane order), exactly the cells that scanline's push finished. With one lane the output
// is the Simplifier's, call for call.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/types.hpp"
#include "seamstream/simplifier.hpp"

namespace seamstream {

/// Capacities of the split, beside the Budget each lane's Simplifier gets.
struct SplitBudget {
  std::uint32_t lanes = 2;            ///< Simplifier instances (1..16); sensor s goes to lane s % lanes
  std::uint32_t in_lines = 32;        ///< scanlines in flight a lane (input channel records)
  std::uint32_t in_points = 65536;    ///< points in flight a lane; at least Budget::max_scanline
  std::uint32_t out_cells = 4096;     ///< finished cells (and end-of-line marks) in flight a lane
  std::uint32_t out_points = 65536;   ///< kept points in flight a lane; at least Budget::points_per_cell
};

/// Which hand-over a hook is called at (tests delay them at random to shake the timing).
enum class SplitPoint : std::uint8_t {
  kPushed = 0,   ///< producer: a scanline committed to a lane's input
  kStepIn,       ///< lane: before taking its next input
  kCellOut,      ///< lane: a finished cell committed to its output
  kPolled,       ///< merger: a cell handed to emit
};

/// Optional calls at the hand-overs. `wait` is called by a lane thread while its output channel
/// is full (the merger is behind); null: spin. A thread that is both a lane and the merger must
/// merge here (call poll()), or its step would wait for itself. `hook` is a test seam, called at every SplitPoint;
/// null: none. Both are called from the thread of the part that reaches the point.
struct SplitHooks {
  void (*wait)(void* ctx, std::uint32_t lane) = nullptr;
  void (*hook)(void* ctx, SplitPoint where, std::uint32_t lane) = nullptr;
  void* ctx = nullptr;
};

class SplitSimplifier {
 public:
  /// Bytes the arena must have: the lanes' Simplifiers and channels. 0 when a budget is invalid
  /// (Simplifier::required_bytes is 0, lanes outside 1..16, in_points < max_scanline, out_points <
  /// points_per_cell, a point capacity over 2^30, a zero record capacity).
  [[nodiscard]] static std::size_t required_bytes(const Config& cfg, const Budget& budget,
                                                  const SplitBudget& split) noexcept;

  /// Places the split and its lanes in [arena, arena + bytes) (kArenaAlignment). Every lane gets
  /// the same cfg and budget. Null and *status set on a bad config, a small or misaligned arena.
  /// O(capacity) once.
  [[nodiscard]] static SplitSimplifier* create(const Config& cfg, const Budget& budget, const SplitBudget& split,
                                               void* arena, std::size_t bytes, EmitFn emit, void* emit_ctx,
                                               const SplitHooks& hooks, Status* status) noexcept;

  // ---- producer ----
  /// Copies the scanline into its lane's input. O(line.count). kOutputFull (nothing taken): the
  /// lane's input or the merge order is full: poll() (and let the lanes step), then push again.
  /// kBadArgument: points null with a count, or more points than SplitBudget::in_points (counted
  /// in lines_refused, its points in points_refused). kBadState: after finish() until the merge is done.
  [[nodiscard]] Status push(const Scanline& line) noexcept;
  /// push() without the copy: the lane reads line.points where they are, so they must stay
  /// unchanged until merged_inputs() has passed this scanline (the caller's own buffers, e.g. a
  /// scan in memory or DMA buffers released in merge order). O(1). Statuses as push().
  [[nodiscard]] Status push_borrowed(const Scanline& line) noexcept;
  /// Ends the scan: every lane flushes after its last scanline. kOutputFull: retry after poll().
  [[nodiscard]] Status finish() noexcept;

  // ---- lane thread ----
  /// One input of `lane` through its Simplifier: kOk when it did one, kEmpty when there was none.
  /// Cost: the Simplifier's push (or flush); while the output channel is full it waits (hooks.wait)
  /// for the merger. kBadArgument: lane out of range.
  [[nodiscard]] Status step(std::uint32_t lane) noexcept;

  // ---- merger ----
  /// Hands every cell that is ready, in merge order, to emit. kOk when it handed at least one or
  /// finished a scanline, kEmpty when nothing was ready. O(cells handed).
  [[nodiscard]] Status poll() noexcept;
  /// True after finish() once the merge has passed every lane's end of scan (then the counters of
  /// every lane are final and readable, and a new scan may be pushed).
  bool done() const noexcept;
  /// Inputs (scanlines, then each lane's end of scan) whose cells the merge has handed on, since
  /// create(); the scanlines are merged in push order, so this tells how far behind the merge is.
  std::uint64_t merged_inputs() const noexcept;
  /// The lane of the cell being handed to emit (read it inside the emit callback).
  std::uint32_t emitting_lane() const noexcept;

  std::uint32_t lanes() const noexcept;
  /// A lane's counters and derived parameters: read them from that lane's thread, or after done().
  const Stats& stats(std::uint32_t lane) const noexcept;
  const Derived& derived(std::uint32_t lane) const noexcept;
  /// Every lane's counters added (peaks too: a bound of the simultaneous peak); after done().
  Stats total_stats() const noexcept;
  std::uint64_t lines_refused() const noexcept;
  std::uint64_t points_refused() const noexcept;
  std::size_t state_bytes() const noexcept;

  SplitSimplifier(const SplitSimplifier&) = delete;
  SplitSimplifier& operator=(const SplitSimplifier&) = delete;

 private:
  SplitSimplifier() = default;
  struct Impl;
  Impl* impl_ = nullptr;
};

}  // namespace seamstream
