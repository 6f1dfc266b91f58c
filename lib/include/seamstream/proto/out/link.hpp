// Link-budget rate control: steers the simplifier's target keep rate so the encoded stream fits a
// link's byte budget without the send queue growing. The hard bound (never more than the budget
// in any one-second window) is the sink's limiter; this keeps it from having to drop. The core
// already spends a shrinking budget on steep cells first (their share is capped, flat cells take
// the cut), so the weld zone is the last to thin out. Pure code, the clock injected.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream::proto {

class LinkController {
 public:
  /// budget: payload bytes per second the link carries (after its own framing overhead).
  explicit LinkController(double budget_bytes_per_s, double headroom = 0.85) noexcept
      : budget_(budget_bytes_per_s), headroom_(headroom) {}

  /// Points entering the pipeline at time t (ns, scan clock).
  void input(std::size_t points, std::uint64_t t_ns) noexcept;
  /// Encoded bytes that left for the link and the points they carried.
  void output(std::size_t bytes, std::size_t points) noexcept;
  /// Bytes waiting in the send queue now.
  void backlog(std::size_t bytes) noexcept { backlog_ = bytes; }
  /// The keep rate to use now.
  float target() const noexcept;

  double input_points_per_s() const noexcept { return in_rate_; }
  double bytes_per_point() const noexcept { return bpp_; }

 private:
  double budget_, headroom_;
  double in_rate_ = 0, bpp_ = 4.0;  // until measured: a typical SSRF figure
  std::uint64_t t0_ = 0, t_last_ = 0;
  double pts_window_ = 0;
  std::size_t backlog_ = 0;
  bool started_ = false;
};

/// Bytes one ISO-TP message of `len` bytes occupies on a CAN bus: every frame's bits (worst-case
/// stuffing), the flow control frame(s) included, divided by 8. tx_dl 8 (classic) or 64 (FD).
double isotp_wire_bytes(std::size_t len, unsigned tx_dl, unsigned block_size = 0) noexcept;

}  // namespace seamstream::proto
