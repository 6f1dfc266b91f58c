// The scanner side, composed once: what runs between a scanline coming in and the robot-link
// frames going out, in one piece of the caller's arena (docs/pipeline.md).
//
//   scanline ─┬─> seam stage (raw profile: joint extractor + tracker) ──> vertices ──┐
//             └─> stream filter (optional) ─> simplifier ─> cells ─> transform ─┬─> encoder ─> frames
//                                                                               └─> point queue
//   vertices: to the encoder's seam frames and to on_vertex; frames: to on_frame, or else the
//   frame queue; points: to on_points and (when it has room) the point queue.
//
// The simplifier's shape: required_bytes(cfg, budget), create(..., arena, bytes, Status*),
// push(const Scanline&), poll_points / poll_frame, flush, stats. No allocation, no OS call.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/ring.hpp"
#include "seamstream/core/types.hpp"
#include "seamstream/filter/stream_filter.hpp"
#include "seamstream/pipeline/seam_stage.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/simplifier.hpp"

namespace seamstream::pipeline {

/// A point through a 4 x 4 row-major rigid transform (PipelineConfig::transform's layout).
inline Point transformed(const float* m, Point q) noexcept {
  const float a = q.x_mm, b = q.y_mm, d = q.z_mm;
  q.x_mm = m[0] * a + m[1] * b + m[2] * d + m[3];
  q.y_mm = m[4] * a + m[5] * b + m[6] * d + m[7];
  q.z_mm = m[8] * a + m[9] * b + m[10] * d + m[11];
  return q;
}

struct PipelineConfig {
  Config core{};                          ///< the simplifier's
  bool filter = false;                    ///< the stream filter in front of the simplifier
  filter::StreamFilterConfig filter_cfg{};
  bool seam = false;                      ///< the seam stage on the raw profiles
  SeamStageConfig seam_cfg{};
  bool frames = false;                    ///< the robot-link encoder after the simplifier
  proto::frame::EncoderConfig encoder{};
  /// A 4 x 4 row-major rigid transform (the hand-eye result) applied to every point and vertex that
  /// leaves; null: none. Copied at create.
  const float* transform = nullptr;
};

struct PipelineBudget {
  Budget core{};                  ///< the simplifier's
  std::size_t output_points = 0;  ///< the point queue (0: none)
  std::size_t output_frames = 0;  ///< the frame queue's frames of encoder.max_frame_bytes (0: none)
};

/// A reduced point and the class of the cell that kept it (mirrors the C ABI's ss_out_point).
struct OutPoint {
  Point p;
  std::uint8_t steep;
};

/// Where what leaves goes besides the queues; every member may be null. Called inside push/flush.
struct PipelineHooks {
  /// A finished cell's kept points (transformed), before the encoder takes them.
  EmitFn on_points = nullptr;
  /// A finished frame; when set, frames go here and not to the frame queue.
  proto::frame::FrameFn on_frame = nullptr;
  /// A seam vertex, after the encoder took it (the per-vertex consumers' place).
  seam::SeamTracker::EmitFn on_vertex = nullptr;
  void* ctx = nullptr;
  /// A monotonic clock (ns), to time the seam stage (stats().seam_ns); null: not timed.
  std::uint64_t (*now_ns)() = nullptr;
};

struct PipelineStats {
  std::uint64_t frames_dropped = 0;  ///< frames the full frame queue lost (the oldest went)
  std::uint64_t points_dropped = 0;  ///< points the full point queue refused (none when push said kOutputFull in time)
  std::size_t points_queued = 0, frames_queued = 0;
  std::uint64_t seam_ns = 0;  ///< time in the seam stage, by PipelineHooks::now_ns
};

class Pipeline {
 public:
  /// Bytes create() needs; 0 when the configuration or the budget is unusable.
  [[nodiscard]] static std::size_t required_bytes(const PipelineConfig& cfg, const PipelineBudget& budget) noexcept;
  /// The pipeline in `arena` (aligned to kArenaAlignment, at least required_bytes()). Null with
  /// *status saying why (and *seam_part which part of the seam stage, when it is the seam's).
  [[nodiscard]] static Pipeline* create(const PipelineConfig& cfg, const PipelineBudget& budget, void* arena,
                                        std::size_t bytes, const PipelineHooks& hooks, Status* status,
                                        SeamStagePart* seam_part = nullptr) noexcept;

  /// One scanline through every stage. kOutputFull (nothing done) when the point queue lacks the
  /// room this push may fill: poll_points first.
  [[nodiscard]] Status push(const Scanline& line) noexcept;
  /// The end of the scan: the filter's held line, every live cell, the seam's last vertices, the
  /// last frame. kOutputFull as push.
  [[nodiscard]] Status flush() noexcept;
  /// push() and flush() of a pipeline made without the stream filter (the C ABI's): the same work
  /// with none of the filter's frames on the stack. kBadState when the pipeline has the filter.
  [[nodiscard]] Status push_unfiltered(const Scanline& line) noexcept;
  [[nodiscard]] Status flush_unfiltered() noexcept;

  /// Up to `max` reduced points, oldest first; returns how many.
  std::size_t poll_points(OutPoint* out, std::size_t max) noexcept;
  /// The oldest queued frame copied into buf[0, cap): kOk (*len set), kEmpty when none,
  /// kBufferTooSmall when cap is short (the frame stays queued).
  [[nodiscard]] Status poll_frame(std::uint8_t* buf, std::size_t cap, std::size_t* len) noexcept;

  /// A seam vertex from outside (the C ABI's ss_send_seam): into the next seam frame, sent now.
  void send_seam(const seam::SeamVertex& v) noexcept;

  const PipelineStats& stats() const noexcept;
  Simplifier& simplifier() noexcept { return *core_; }
  const Simplifier& simplifier() const noexcept { return *core_; }
  /// Null when the configuration has none.
  proto::frame::Encoder* encoder() noexcept { return enc_; }
  const proto::frame::Encoder* encoder() const noexcept { return enc_; }
  SeamStage* seam() noexcept { return seam_; }
  const SeamStage* seam() const noexcept { return seam_; }
  const filter::StreamFilter* stream_filter() const noexcept { return filter_; }
  const proto::frame::EncoderConfig& encoder_config() const noexcept { return enc_cfg_; }
  /// Re-initialises the encoder with another configuration (before the first frame).
  [[nodiscard]] bool reconfigure_encoder(const proto::frame::EncoderConfig& ec) noexcept;

 private:
  struct Frame {
    std::uint8_t* bytes;  // this slot's max_frame_bytes, fixed at create
    std::size_t len;
  };
  struct Parts;
  Pipeline() = default;
  static bool lay(const PipelineConfig& cfg, const PipelineBudget& budget, void* base, Parts* out) noexcept;
  bool room_for(std::size_t incoming) const noexcept;
  template <bool kFiltered>
  Status push_as(const Scanline& line) noexcept;
  template <bool kFiltered>
  Status flush_as() noexcept;
  void core_push(const Scanline& line) noexcept;
  static void on_cell(void* ctx, const Point* pts, std::size_t n, const CellInfo& cell) noexcept;
  static void on_filtered(void* ctx, const Scanline& line) noexcept;
  static void on_vertex(void* ctx, const seam::SeamVertex& v) noexcept;
  static void on_frame(void* ctx, const std::uint8_t* frame, std::size_t len) noexcept;

  Simplifier* core_ = nullptr;
  filter::StreamFilter* filter_ = nullptr;
  SeamStage* seam_ = nullptr;
  proto::frame::Encoder* enc_ = nullptr;
  proto::frame::EncoderConfig enc_cfg_{};
  PipelineHooks hooks_{};
  Ring<OutPoint> points_;
  Ring<Frame> frames_;
  Point* moved_ = nullptr;  // a cell's points transformed (points_per_cell of them)
  std::size_t moved_cap_ = 0;
  float xf_[12] = {};
  bool have_xf_ = false;
  std::size_t max_scanline_ = 0;
  std::uint64_t line_ts_ = 0;
  unsigned travel_axis_ = 0;
  Status core_status_ = Status::kOk;
  mutable PipelineStats st_{};
};

}  // namespace seamstream::pipeline
