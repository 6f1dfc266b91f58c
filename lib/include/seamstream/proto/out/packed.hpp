// The packed point coding of SSRF cloud frames (kind 3, docs/robot_link.md "Packed cloud frames").
//
// The points of one frame, ordered by their scanline (the travel coordinate), are coded one after
// the other, each predicted from the ones before it on the same scanline: a point's step from its
// predecessor is split into a part along the scanline's local direction (the spacing of kept
// points) and a part across it (the surface's deviation from a straight line: mostly range
// noise). A binary adaptive range coder (LZMA's kind: 12-bit probabilities, integer arithmetic
// only) codes each value as its bit length, its two leading mantissa bits and its remaining bits.
// The models start afresh in every frame, so a frame decodes on its own and a lost frame costs
// nothing but itself. Integer arithmetic throughout: every platform codes the same bytes.
//
// No heap, no OS calls: the models live in the caller's object (about 5 KB), not on the stack.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream::proto::packed {

/// The across prediction's quotient, num / den truncated toward zero (den != 0, |num| < 2^41):
/// in 32 bits where both operands fit (no 64-bit library division on a 32-bit core), else in 64; the
/// same value either way, as both sides of the link must compute it.
std::int64_t quotient(std::int64_t num, std::int64_t den) noexcept;

/// A point at the link's quantum (|q| <= 2^31 - 1), with its class (0 flat, 1 steep).
struct QPoint {
  std::int32_t q[3];
  std::uint8_t cls;
};

/// The adaptive probabilities of one frame.
struct Model {
  struct Value {  // a magnitude: 6-bit length tree, two adaptive mantissa bits per length
    std::uint16_t len[64];
    std::uint16_t m1[34];
    std::uint16_t m2[34][2];
  };
  static constexpr int kAlongCtx = 3, kPerpCtx = 4;
  Value first[3], line_dt, line_u[2], along[kAlongCtx], perp[kPerpCtx];
  std::uint16_t new_line[2], cls[2], sign_dt, sign_line[2], sign_along[kAlongCtx], sign_perp[kPerpCtx];
  void reset() noexcept;
};

/// What the coder remembers of the points before: the scanline's last two points and the
/// previous scanline's first point.
struct History {
  std::int32_t p1[3], p2[3], line0[3];  ///< points as coded: int32 (a decoded one once checked)
  std::int64_t last_dir[2];  ///< the last step along a scanline, for a scanline's second point
  unsigned along_ctx = 0;
  bool any = false, p2_on_line = false;
  // The encoder's: p1, p2 and line0 within +-2^29 and last_dir within +-2^30, so that every
  // difference and value of the next point (its own within +-2^29 too) is exact in 32 bits.
  bool small_p1 = true, small_p2 = true, small_line0 = true, small_dir = true;
};

/// Codes points into out[0, cap). A point that would not fit is taken back whole (the models and
/// the coder return to their state before it), so a frame is filled to the byte.
class Encoder {
 public:
  void start(Model* m, std::uint8_t* out, std::size_t cap, unsigned travel_axis) noexcept;
  /// false (nothing changed) when the point does not fit in cap after finish().
  bool put(const QPoint& p) noexcept;
  /// Ends the code; returns its length in bytes.
  std::size_t finish() noexcept;
  std::size_t points() const noexcept { return n_; }

 private:
  struct Undo {
    std::uint16_t* p;
    std::uint16_t v;
  };
  // The coder's range and low live in a local object for a point's code (in registers), its
  // decisions inlined (kCompact: called, for the rare 64-bit code); kLog records what each
  // adaptive bit changes, for put()'s take-back.
  template <bool kLog, bool kCompact>
  struct Local;
  // I: the integer type of the point's differences, std::int32_t when History::small_* and the
  // point allow (the same values as in std::int64_t: a 32-bit core's cost), else std::int64_t.
  template <bool kLog, class I>
  void code(const QPoint& p, bool small) noexcept;
  [[gnu::noinline]] bool put_near_end(const QPoint& p, bool small, bool narrow) noexcept;
  void renormalize(std::uint64_t& low, std::uint32_t& range) noexcept;  // range < 2^24: out of line
  void shift_low() noexcept;
  void out(std::uint8_t b) noexcept;
  // The code's length if it ended now: every pending byte, the 5 flushed ones, less the first.
  std::size_t size_after_finish() const noexcept { return pos_ + (first_byte_ ? 0u : 1u) + cache_size_ + 3; }
  Model* m_ = nullptr;
  std::uint8_t* out_ = nullptr;
  std::size_t cap_ = 0, pos_ = 0, n_ = 0;
  unsigned ta_ = 0, a0_ = 1, a1_ = 2;
  std::uint64_t low_ = 0;
  std::size_t cache_size_ = 1;  // bytes held back for a carry: at most the frame
  std::uint32_t range_ = 0;
  std::uint8_t cache_ = 0;
  bool first_byte_ = true, overflow_ = false;
  History h_{};
  static constexpr std::size_t kUndo = 48;  // adaptive bits a point touches: at most 29
  // A point's longest code: 29 adaptive bits of at most 8.1 bits each (probabilities stay within
  // [15, 4081] / 4096) and 90 direct bits, 41 bytes, with room for the coder's last bytes.
  static constexpr std::size_t kWorstPoint = 64;
  Undo undo_[kUndo];
  std::size_t nundo_ = 0;
  std::uint8_t prev_cls_ = 0;
};

/// Decodes what Encoder wrote. Every value is checked: a malformed code ends in false, never in
/// an out-of-range coordinate or a read past the end.
class Decoder {
 public:
  void start(Model* m, const std::uint8_t* in, std::size_t len, unsigned travel_axis) noexcept;
  bool next(QPoint* p) noexcept;
  /// After the last point: true when the code ended exactly at the end of its bytes.
  bool done() const noexcept { return !bad_ && pos_ == len_; }

 private:
  unsigned bit(std::uint16_t& p) noexcept;
  std::uint64_t direct(unsigned nbits) noexcept;
  bool value(Model::Value& m, std::uint64_t* v) noexcept;
  void normalize() noexcept;
  bool in_range(const std::int64_t q[3]) noexcept;  ///< false (and bad_) past +-(2^31 - 1)
  Model* m_ = nullptr;
  const std::uint8_t* in_ = nullptr;
  std::size_t len_ = 0, pos_ = 0;
  unsigned ta_ = 0, a0_ = 1, a1_ = 2;
  std::uint32_t range_ = 0, code_ = 0;
  bool bad_ = false;
  History h_{};
  std::uint8_t prev_cls_ = 0;
};

}  // namespace seamstream::proto::packed
