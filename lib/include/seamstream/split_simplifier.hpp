// The simplifier over more than one core: one Simplifier a lane, scanlines split by sensor
// (sensor_id % lanes), the lanes' finished cells merged back in input order (docs/algorithm.md,
// "More than one core").
//
// The library creates no threads. The caller owns them and calls, from each:
//   producer thread  push() scanlines (copied into the lane's input channel), finish() at the end
//   lane thread(s)   step(lane) or step_any(): one scanline (or the end of scan) through a lane's
//                    Simplifier; its finished cells go into the lane's output channel
//   merger thread    poll(): the lanes' cells, in the order of the scanlines that finished them,
//                    to the emit callback
// The producer and the merger are one thread at a time each (if both are played, by the same
// thread). Any thread may step: a lane is claimed for the step (below), so two threads never step
// the same lane at once, and the balanced drive of two cores is: thread A pushes and polls and,
// when push() says full, calls step_any(StepAs::kMerger); thread B calls step_any() in a loop.
// Hand-over between them through fixed SPSC channels (core/point_channel.hpp) in the caller's
// arena: no allocation, no lock that blocks, no OS call.
//
// Memory ordering of the claim. Each lane has a 32-bit atomic claim word (0 free, 1 held). A step
// takes it with exchange(1, acquire) (after a relaxed load saw 0, so a busy lane costs no write)
// and gives it back with store(0, release) after the step's last write. So the lane's Simplifier,
// its input channel's consumer end and its output channel's producer end are touched by one thread
// at a time, and all a step did happens before the next step of that lane, whichever thread takes
// it (release/acquire on the claim word); the channels' own release/acquire pairs order the lane
// against the producer and the merger, as with one thread a lane. A step that finds its lane held
// does not wait: step() returns kEmpty, step_any() tries the next lane.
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

/// Optional calls at the hand-overs. `wait` is called by a stepping thread while its lane's output
/// channel is full (the merger is behind); null: spin. A thread that is both a lane and the merger
/// must merge here (call poll()), or its step would wait for itself; a step_any(StepAs::kMerger)
/// merges by itself first and calls `wait` only when nothing was ready to merge. `hook` is a test seam, called at every SplitPoint;
/// null: none. Both are called from the thread of the part that reaches the point.
struct SplitHooks {
  void (*wait)(void* ctx, std::uint32_t lane) = nullptr;
  void (*hook)(void* ctx, SplitPoint where, std::uint32_t lane) = nullptr;
  void* ctx = nullptr;
};

/// Who calls step_any(): a thread that only steps, or the merger (which also pushes).
enum class StepAs : std::uint8_t {
  kLane = 0,  ///< lanes round robin (each call starts one lane on); waits (hooks.wait) while the output is full
  kMerger,    ///< polls first, then the lane of the merge's next input first; merges while the output is full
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
  /// One input of `lane` through its Simplifier: kOk when it did one, kEmpty when there was none
  /// or another thread holds the lane. Cost: the Simplifier's push (or flush) and two atomic
  /// operations on the claim; while the output channel is full it waits (hooks.wait) for the
  /// merger. kBadArgument: lane out of range. Safe from any thread, beside step_any().
  [[nodiscard]] Status step(std::uint32_t lane) noexcept;
  /// One input of whichever lane is free and has one: kOk (and *stepped = the lane, if not null),
  /// kEmpty when no free lane had input. kLane tries every lane, each call from the next one
  /// (a relaxed counter: a thread held in one lane's step leaves the others to the rest); kMerger (the producer and
  /// merger thread only) first polls, then tries the lane whose input the merge waits for, so a
  /// merger stepping alone never waits on a lane nobody steps, and merges (poll()) instead of
  /// waiting while its lane's output is full. Which thread steps a lane changes nothing in the
  /// output. Cost: step()'s, plus a claim attempt a lane tried (a relaxed load when held).
  [[nodiscard]] Status step_any(StepAs as = StepAs::kLane, std::uint32_t* stepped = nullptr) noexcept;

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
  /// A lane's counters and derived parameters: read them after done() (or from the lane's only
  /// stepping thread, when one thread steps it).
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
