#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <type_traits>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/proto/out/frame.hpp"

namespace seamstream::proto::frame {

const char* result_name(Result r) noexcept {
  switch (r) {
    case Result::kOk: return "ok";
    case Result::kTooShort: return "too short";
    case Result::kBadMagic: return "bad magic";
    case Result::kBadVersion: return "bad version";
    case Result::kBadCrc: return "bad crc";
    case Result::kBadFormat: return "bad format";
    case Result::kKeyMismatch: return "key mismatch";
    case Result::kForged: return "forged";
    case Result::kReplayed: return "replayed";
    case Result::kUnexpectedAuth: return "not authenticated";
  }
  return "unknown";
}

namespace {

constexpr std::size_t varint_size(std::uint64_t v) {
  std::size_t n = 1;
  while (v >= 0x80) {
    v >>= 7;
    ++n;
  }
  return n;
}
inline std::size_t put_varint(std::uint8_t* p, std::uint64_t v) {
  std::size_t n = 0;
  while (v >= 0x80) {
    p[n++] = static_cast<std::uint8_t>(v | 0x80);
    v >>= 7;
  }
  p[n++] = static_cast<std::uint8_t>(v);
  return n;
}
inline std::uint64_t zigzag(std::int64_t v) { return (static_cast<std::uint64_t>(v) << 1) ^ (v < 0 ? ~std::uint64_t{0} : 0u); }
inline std::int64_t unzigzag(std::uint64_t v) { return static_cast<std::int64_t>(v >> 1) ^ -static_cast<std::int64_t>(v & 1); }

// Reads a varint of at most 10 bytes inside [p, end); false on overrun or overlong encoding.
inline bool get_varint(const std::uint8_t*& p, const std::uint8_t* end, std::uint64_t* v) {
  std::uint64_t r = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (p >= end) return false;
    const std::uint8_t b = *p++;
    r |= static_cast<std::uint64_t>(b & 0x7F) << shift;
    if ((b & 0x80) == 0) {
      *v = r;
      return true;
    }
  }
  return false;
}

constexpr std::int64_t kLimit = 2147483647;  // quantized coordinates stay within int32

bool constant_time_equal(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
  std::uint8_t d = 0;
  for (std::size_t i = 0; i < n; ++i) d = static_cast<std::uint8_t>(d | (a[i] ^ b[i]));
  return d == 0;
}

}  // namespace

bool Encoder::init(const EncoderConfig& cfg, FrameFn fn, void* ctx) noexcept {
  if (cfg.quantum_nm == 0 || cfg.max_frame_bytes < 96 || cfg.max_frame_bytes > kMaxFrame) return false;
  if (cfg.mac != nullptr && cfg.mac->compute == nullptr) return false;
  cfg_ = cfg;
  fn_ = fn;
  ctx_ = ctx;
  st_ = EncoderStats{};
  fv_ = (static_cast<std::uint64_t>(cfg.scan_id) << 32) | 1u;
  inv_q_mm_ = 1e6 / static_cast<double>(cfg.quantum_nm);
  len_ = 0;
  npend_ = 0;
  want_ = packed_room() / 2;  // about 2 bytes a point, until a full frame tells better
  snap_waited_ = false;
  snap_margin_[0] = snap_margin_[1] = 1;
  return true;
}

std::size_t Encoder::packed_room() const noexcept {
  return cfg_.max_frame_bytes - kHeaderBytes - 1 - kCrcBytes - (cfg_.mac ? kMacBytes : 0);
}

// Packed coding: the cell's points wait with the others until a frame's worth is there.
void Encoder::add_packed(const std::int32_t (*q)[3], std::size_t k, PointClass cls, unsigned travel_axis) noexcept {
  const unsigned axis = travel_axis < 3 ? travel_axis : 0;
  if (npend_ != 0 && axis != pend_axis_)
    while (npend_ != 0) emit_packed(true);
  pend_axis_ = axis;
  const std::uint8_t c = static_cast<std::uint8_t>(cls == PointClass::kSteep ? 1 : 0);
  std::size_t j = 0;
  while (j < k) {
    // A frame is tried as soon as a point brings the pending ones to want_ (or kPending): the
    // points up to that one in one go.
    const std::size_t lim = want_ < kPending ? want_ : kPending;
    const std::size_t until = lim > npend_ + 1 ? lim - npend_ : 1, take = until < k - j ? until : k - j;
    packed::QPoint* w = pend_ + npend_;
    for (std::size_t i = 0; i < take; ++i) w[i] = packed::QPoint{{q[j + i][0], q[j + i][1], q[j + i][2]}, c};
    npend_ += take;
    j += take;
    if (npend_ >= lim) emit_packed(false);
  }
}

// The pending points' order: by t, then as they came (the order of the unique keys (t, index)).
bool Encoder::order_pending(unsigned ta, std::int32_t* lo_out, std::int32_t* hi_out) noexcept {
  std::int32_t lo = INT32_MAX, hi = INT32_MIN;
  for (std::size_t i = 0; i < npend_; ++i) {
    lo = pend_[i].q[ta] < lo ? pend_[i].q[ta] : lo;
    hi = pend_[i].q[ta] > hi ? pend_[i].q[ta] : hi;
  }
  *lo_out = lo;
  *hi_out = hi;
  if (npend_ == 0) return true;
  const std::int64_t t0 = lo, t1 = hi;
  static_assert(kPending <= 2048, "the index takes 11 bits of a key");
  static_assert(kPending <= 65535, "a bucket's count is 16 bits");
  if (t1 - t0 < static_cast<std::int64_t>(kTravelBuckets)) {
    // The usual case (a few scanlines wait): a counting sort by t - t0, stable, so ties stay as
    // they came: the order the keys below give, at a fraction of a comparison sort's cost.
    const std::size_t nb = static_cast<std::size_t>(t1 - t0) + 1;
    std::uint16_t* c = tcount_;
    for (std::size_t b = 0; b < nb; ++b) c[b] = 0;
    // t - t0 in 32-bit unsigned arithmetic: exact, as it is below the bucket count.
    const auto bucket = [&](std::size_t i) { return static_cast<std::uint32_t>(pend_[i].q[ta]) - static_cast<std::uint32_t>(lo); };
    for (std::size_t i = 0; i < npend_; ++i) ++c[bucket(i)];
    std::uint16_t sum = 0;
    for (std::size_t b = 0; b < nb; ++b) {
      const std::uint16_t k = c[b];
      c[b] = sum;
      sum = static_cast<std::uint16_t>(sum + k);
    }
    for (std::size_t i = 0; i < npend_; ++i) order_[c[bucket(i)]++] = static_cast<std::uint32_t>(i);
    return true;
  }
  return false;
}

// The comparison sorts, for a wide travel span: one 32-bit key a point, (t - t_min) above the index,
// when the waiting points span less than 2^21 quanta of travel (21 m at 0.01 mm); else compared
// through the points. In emit_packed()'s frame (the recursion under it saves no more than that).
[[gnu::always_inline]] inline void Encoder::sort_pending(unsigned ta, std::int32_t lo, std::int32_t hi) noexcept {
  if (std::int64_t{hi} - lo < (std::int64_t{1} << 21)) {
    for (std::size_t i = 0; i < npend_; ++i)
      order_[i] = (static_cast<std::uint32_t>(pend_[i].q[ta]) - static_cast<std::uint32_t>(lo)) << 11 | static_cast<std::uint32_t>(i);
    std::sort(order_, order_ + npend_);
    for (std::size_t i = 0; i < npend_; ++i) order_[i] &= 0x7FFu;
  } else {
    for (std::size_t i = 0; i < npend_; ++i) order_[i] = static_cast<std::uint32_t>(i);
    std::sort(order_, order_ + npend_, [&](std::uint32_t a, std::uint32_t b) {
      return pend_[a].q[ta] != pend_[b].q[ta] ? pend_[a].q[ta] < pend_[b].q[ta] : a < b;
    });
  }
}

// A frame that waited for more points (all fit with room to spare) need not be coded again from its
// first point: its points still lead the pending ones, and those of its order that have a travel at
// most the least of the points that came since are still the first of the new order (ordered by
// travel, then index, and every later point has a larger index). The coder's state, saved before
// the first of its points past a learnt margin below its greatest travel, goes on from there: the
// same bytes as coding them again. Two states (the margin the last frame needed and a quarter more,
// for a scanline more), in buf_ past the largest frame (nothing else writes there); fewer when the
// frame leaves no room for them.
static_assert(std::is_trivially_copyable_v<packed::Model> && std::is_trivially_copyable_v<packed::Encoder>,
              "the coder's state is saved as bytes");
constexpr std::size_t kSnapBytes = sizeof(packed::Model) + sizeof(packed::Encoder);
std::size_t Encoder::snapshot_slots() const noexcept {
  const std::size_t k = (kMaxFrame - cfg_.max_frame_bytes) / kSnapBytes;
  return k < kSnapSlots ? k : kSnapSlots;
}

void Encoder::save_snapshot(std::size_t s, std::size_t n, std::size_t runs, std::uint8_t prev, unsigned ta) noexcept {
  std::uint8_t* w = buf_ + cfg_.max_frame_bytes + s * kSnapBytes;
  std::memcpy(w, &model_, sizeof(packed::Model));
  std::memcpy(w + sizeof(packed::Model), &coder_, sizeof(packed::Encoder));
  snap_[s] = Snapshot{true, prev, n, runs, pend_[order_[n - 1]].q[ta]};
}

// After order_pending(): true when the last frame's coding resumes at *n (its runs and last class too).
bool Encoder::resume(unsigned ta, std::size_t* n, std::size_t* runs, std::uint8_t* prev) noexcept {
  const bool waited = snap_waited_;
  snap_waited_ = false;
  if (!waited || snap_axis_ != ta) return false;
  std::int64_t newest = INT64_MAX;  // the least travel of the points that came since
  for (std::size_t i = snap_old_; i < npend_; ++i) newest = pend_[i].q[ta] < newest ? pend_[i].q[ta] : newest;
  // The margin that would have done this time, and a quarter more, for the next frame.
  const std::int64_t gap = snap_tmax_ - newest > 0 ? snap_tmax_ - newest : 0;
  snap_margin_[0] = gap + 1;
  snap_margin_[1] = gap + gap / 4 + 1;
  for (std::size_t s = 0; s < kSnapSlots; ++s) {  // slot 0 the later state
    const Snapshot& x = snap_[s];
    if (!x.saved || x.t > newest) continue;
    const std::uint8_t* r = buf_ + cfg_.max_frame_bytes + s * kSnapBytes;
    std::memcpy(&model_, r, sizeof(packed::Model));
    std::memcpy(&coder_, r + sizeof(packed::Model), sizeof(packed::Encoder));
    for (std::size_t i = 0; i < x.n; ++i) pend_[order_[i]].cls = static_cast<std::uint8_t>(pend_[order_[i]].cls | 0x80u);
    *n = x.n;
    *runs = x.runs;
    *prev = x.prev;
    return true;
  }
  return false;
}

// Where this frame's coder state s is saved: the first point of travel above its greatest less the
// margin, past `from` (and before slot s - 1's); npend_ (never) when it cannot wait or has no room.
std::size_t Encoder::snapshot_index(std::size_t s, bool force, unsigned ta, std::size_t from) const noexcept {
  if (force || npend_ >= kPending || s >= snapshot_slots()) return npend_;
  const std::int64_t below = pend_[order_[npend_ - 1]].q[ta] - snap_margin_[s];
  std::size_t j = npend_;
  while (j > from && pend_[order_[j - 1]].q[ta] > below) --j;
  return j > from ? j : npend_;
}

// One packed frame from the pending points, ordered by scanline (then as they came): as many as
// fit; the rest wait for the next frame.
void Encoder::emit_packed(bool force) noexcept {
  if (npend_ == 0) return;
  const unsigned ta = pend_axis_;
  std::int32_t lo, hi;
  if (!order_pending(ta, &lo, &hi)) sort_pending(ta, lo, hi);
  const std::size_t room = packed_room();
  packed::Encoder& e = coder_;
  std::size_t n = 0, runs = 0;
  std::uint8_t prev = 0xFF;  // no class: the first point starts a run
  if (!resume(ta, &n, &runs, &prev)) e.start(&model_, buf_ + kHeaderBytes + 1, room, ta);
  std::size_t snap_at[kSnapSlots];
  for (std::size_t s = 0; s < kSnapSlots; ++s) {
    snap_at[s] = snapshot_index(s, force, ta, n);
    if (s > 0 && snap_at[s] >= snap_at[s - 1]) snap_at[s] = npend_;  // no earlier than the later state
    snap_[s].saved = false;
  }
  static_assert(kSnapSlots == 2, "the loop below saves two states");
  static_assert(kPending <= 65535, "a frame's point count is 16 bits");
  while (n < npend_) {
    if (n == snap_at[0]) save_snapshot(0, n, runs, prev, ta);
    if (n == snap_at[1]) save_snapshot(1, n, runs, prev, ta);
    packed::QPoint& p = pend_[order_[n]];
    if (!e.put(p)) break;
    runs += p.cls != prev ? 1u : 0u;
    prev = p.cls;
    p.cls = static_cast<std::uint8_t>(p.cls | 0x80u);  // sent
    ++n;
  }
  if (n == 0) {  // cannot happen (init keeps room for a point at its longest); never loop on it
    st_.points_unrepresentable += npend_;
    npend_ = 0;
    return;
  }
  // Coded in travel order: the first point's travel is the frame's least, the last one's its most.
  const std::int64_t tmin = pend_[order_[0]].q[ta], tmax = pend_[order_[n - 1]].q[ta];
  const std::size_t coded = e.finish();
  {  // how many points the next frame should wait for: as many as this one's bytes a point fill it
    const std::size_t w = n * room / (coded > 0 ? coded : 1) + n / 32 + 2;
    want_ = w < kPending ? w : kPending;
  }
  if (!force && n == npend_ && npend_ < kPending && coded + room / 32 < room) {
    // Everything fit with room to spare (the first frame's guess was low): wait for more points.
    for (std::size_t i = 0; i < npend_; ++i) pend_[i].cls = static_cast<std::uint8_t>(pend_[i].cls & 1u);
    snap_waited_ = true;
    snap_axis_ = ta;
    snap_old_ = npend_;
    snap_tmax_ = tmax;
    return;
  }
  std::size_t len = kHeaderBytes + 1 + coded;
  buf_[kHeaderBytes] = static_cast<std::uint8_t>(ta);
  seal(buf_, len, Kind::kExtended, static_cast<std::uint16_t>(runs), static_cast<std::uint16_t>(n), ts_, tmin, tmax);
  st_.points += n;
  std::size_t k = 0;
  for (std::size_t i = 0; i < npend_; ++i)
    if ((pend_[i].cls & 0x80u) == 0) pend_[k++] = pend_[i];
  npend_ = k;
}

void Encoder::start() noexcept {
  len_ = kHeaderBytes;
  cells_ = points_ = 0;
  prev_origin_[0] = prev_origin_[1] = prev_origin_[2] = 0;
  travel_min_q_ = INT64_MAX;
  travel_max_q_ = INT64_MIN;
  ts_ = 0;
}

// Header, MAC and CRC around the payload b[kHeaderBytes, len); hands the frame on.
void Encoder::seal(std::uint8_t* b, std::size_t& len, Kind kind, std::uint16_t records, std::uint16_t points,
                   std::uint64_t ts, std::int64_t tmin_q, std::int64_t tmax_q) noexcept {
  std::memcpy(b, kMagic, 4);
  b[off::kVersion] = kVersion;
  b[off::kFlags] = static_cast<std::uint8_t>((cfg_.mac ? kFlagAuthenticated : 0) | (static_cast<std::uint8_t>(kind) << kKindShift));
  le::put16(b + off::kKeyCheck, cfg_.mac ? cfg_.mac->key_check : 0);
  le::put32(b + off::kScanId, static_cast<std::uint32_t>(fv_ >> 32));
  le::put32(b + off::kSequence, static_cast<std::uint32_t>(fv_));
  le::put64(b + off::kTimestamp, ts);
  const double q_um = static_cast<double>(cfg_.quantum_nm) * 1e-3;
  auto um = [&](std::int64_t q) {
    const double v = std::nearbyint(static_cast<double>(q) * q_um);
    return static_cast<std::uint32_t>(static_cast<std::int32_t>(v > 2147483647.0 ? 2147483647.0 : v < -2147483647.0 ? -2147483647.0 : v));
  };
  le::put32(b + off::kTravelMin, um(tmin_q));
  le::put32(b + off::kTravelMax, um(tmax_q));
  le::put32(b + off::kQuantum, cfg_.quantum_nm);
  le::put16(b + off::kCells, records);
  le::put16(b + off::kPoints, points);
  if (cfg_.mac) {
    cfg_.mac->compute(cfg_.mac->ctx, b, len, fv_, b + len);
    len += kMacBytes;
  }
  le::put32(b + len, crc32c(b, len));
  len += kCrcBytes;
  ++st_.frames;
  st_.bytes += len;
  ++fv_;
  if (fn_) fn_(ctx_, b, len);
  len = 0;
}

void Encoder::finish() noexcept {
  if (len_ == 0 || cells_ == 0) {
    len_ = 0;
    return;
  }
  seal(buf_, len_, Kind::kCloud, cells_, points_, ts_, travel_min_q_, travel_max_q_);
}

void Encoder::add_cell(const Point* pts, std::size_t n, PointClass cls, std::uint64_t timestamp_ns,
                       unsigned travel_axis) noexcept {
  // Quantize into a small window at a time (offsets need the window's origin first): 64 points of
  // int32 quanta, 768 bytes of stack. A cell of more kept points goes out as several pieces.
  constexpr std::size_t kChunk = 64;
  std::int32_t q[kChunk][3];
  const std::size_t trailer = kCrcBytes + (cfg_.mac ? kMacBytes : 0);
  std::size_t i = 0;
  ++st_.cells;
  bool first_piece = true;
  while (i < n) {
    // Quantize up to kChunk representable points.
    std::size_t k = 0, consumed = 0;
    while (i + consumed < n && k < kChunk) {
      const Point& p = pts[i + consumed];
      ++consumed;
      const double v[3] = {static_cast<double>(p.x_mm), static_cast<double>(p.y_mm), static_cast<double>(p.z_mm)};
      bool ok = true;
      for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(v[a])) { ok = false; break; }
        const double r = std::nearbyint(v[a] * inv_q_mm_);
        if (!(r >= -static_cast<double>(kLimit) && r <= static_cast<double>(kLimit))) { ok = false; break; }
        q[k][a] = static_cast<std::int32_t>(r);  // |r| <= kLimit = 2^31 - 1
      }
      if (ok) ++k;
      else ++st_.points_unrepresentable;
    }
    i += consumed;
    if (cfg_.coding == Coding::kPacked) {
      ts_ = timestamp_ns > ts_ ? timestamp_ns : ts_;
      add_packed(q, k, cls, travel_axis);
      continue;
    }
    std::size_t done = 0;
    while (done < k) {
      if (len_ == 0) start();
      std::int64_t origin[3] = {q[done][0], q[done][1], q[done][2]};  // int64: differences below may reach 2^32
      for (std::size_t j = done; j < k; ++j)
        for (int a = 0; a < 3; ++a) origin[a] = q[j][a] < origin[a] ? q[j][a] : origin[a];
      std::size_t head = 0;
      for (int a = 0; a < 3; ++a) head += varint_size(zigzag(origin[a] - prev_origin_[a]));
      const std::size_t avail = cfg_.max_frame_bytes - trailer - len_;
      // As many points as fit, the count varint included.
      std::size_t take = 0, body = 0;
      while (done + take < k && points_ + take < 65535) {
        std::size_t s = 0;
        for (int a = 0; a < 3; ++a) s += varint_size(static_cast<std::uint64_t>(q[done + take][a] - origin[a]));
        if (head + varint_size((take + 1) * 2 + 1) + body + s > avail) break;
        body += s;
        ++take;
      }
      if (take == 0 || cells_ == 65535) {
        finish();  // nothing more fits here: the next frame
        continue;
      }
      if (!first_piece || take < k - done) ++st_.cells_split;
      first_piece = false;
      std::uint8_t* w = buf_ + len_;
      for (int a = 0; a < 3; ++a) {
        w += put_varint(w, zigzag(origin[a] - prev_origin_[a]));
        prev_origin_[a] = origin[a];
      }
      w += put_varint(w, static_cast<std::uint64_t>(take) * 2 + (cls == PointClass::kSteep ? 1u : 0u));
      for (std::size_t j = done; j < done + take; ++j) {
        for (int a = 0; a < 3; ++a) w += put_varint(w, static_cast<std::uint64_t>(q[j][a] - origin[a]));
        const std::int64_t t = q[j][travel_axis < 3 ? travel_axis : 0];  // widened
        travel_min_q_ = t < travel_min_q_ ? t : travel_min_q_;
        travel_max_q_ = t > travel_max_q_ ? t : travel_max_q_;
      }
      len_ = static_cast<std::size_t>(w - buf_);
      ++cells_;
      points_ = static_cast<std::uint16_t>(points_ + take);
      st_.points += take;
      ts_ = timestamp_ns > ts_ ? timestamp_ns : ts_;
      done += take;
    }
  }
}

void Encoder::flush() noexcept {
  while (npend_ != 0) emit_packed(true);
  finish();
}

// -- Seam records ---------------------------------------------------------------------------------

void encode_unit(const float v[3], std::int16_t out[2]) noexcept {
  const float n = std::fabs(v[0]) + std::fabs(v[1]) + std::fabs(v[2]);
  float x = n > 0.0f ? v[0] / n : 0.0f, y = n > 0.0f ? v[1] / n : 0.0f;
  if (n > 0.0f && v[2] < 0.0f) {  // the lower half folds over the diagonals
    const float fx = (1.0f - std::fabs(y)) * (x >= 0.0f ? 1.0f : -1.0f);
    const float fy = (1.0f - std::fabs(x)) * (y >= 0.0f ? 1.0f : -1.0f);
    x = fx;
    y = fy;
  }
  out[0] = static_cast<std::int16_t>(std::lround(std::fmax(-1.0f, std::fmin(1.0f, x)) * 32767.0f));
  out[1] = static_cast<std::int16_t>(std::lround(std::fmax(-1.0f, std::fmin(1.0f, y)) * 32767.0f));
}

void decode_unit(const std::int16_t in[2], float v[3]) noexcept {
  float x = static_cast<float>(in[0]) / 32767.0f, y = static_cast<float>(in[1]) / 32767.0f;
  const float z = 1.0f - std::fabs(x) - std::fabs(y);
  if (z < 0.0f) {
    const float fx = (1.0f - std::fabs(y)) * (x >= 0.0f ? 1.0f : -1.0f);
    const float fy = (1.0f - std::fabs(x)) * (y >= 0.0f ? 1.0f : -1.0f);
    x = fx;
    y = fy;
  }
  const float l = std::sqrt(x * x + y * y + z * z);
  v[0] = x / l;
  v[1] = y / l;
  v[2] = z / l;
}

namespace {
constexpr std::size_t kSeamFixed = 17;  // direction, legs, convexity, gap, quality, tangent
constexpr std::size_t kSeamRecordMax = 1 + 10 + 10 + 9 * 10 + kSeamFixed + 10;  // head .. joints, every varint at its longest
constexpr std::uint8_t kSeamGeometry = 1u << 6;
inline std::uint16_t hundredths(float mm, std::uint16_t cap) {
  const float v = std::nearbyint(mm * 100.0f);
  return !(v >= 0.0f) ? 0 : v >= static_cast<float>(cap) ? cap : static_cast<std::uint16_t>(v);
}
}  // namespace

void Encoder::add_seam(const seam::SeamVertex& v) noexcept {
  const std::size_t room = (cfg_.max_frame_bytes < kMaxSeamFrame ? cfg_.max_frame_bytes : kMaxSeamFrame) - kCrcBytes -
                           (cfg_.mac ? kMacBytes : 0);
  if (kHeaderBytes + kSeamRecordMax > room) {  // a frame this small cannot hold a seam record at its longest
    ++st_.seam_dropped;
    return;
  }
  if (slen_ != 0 && (slen_ + kSeamRecordMax > room || svert_ == 65535)) flush_seam();
  if (slen_ == 0) {
    slen_ = kHeaderBytes;
    svert_ = 0;
    sprev_root_[0] = sprev_root_[1] = sprev_root_[2] = 0;
    sprev_travel_ = 0;
    sprev_ts_ = 0;
    sts_ = 0;
    stmin_ = INT64_MAX;
    stmax_ = INT64_MIN;
  }
  auto q = [&](double mm) {
    const double r = std::nearbyint(mm * inv_q_mm_);
    return static_cast<std::int64_t>(r > static_cast<double>(kLimit) ? static_cast<double>(kLimit)
                                     : r < -static_cast<double>(kLimit) ? -static_cast<double>(kLimit)
                                     : std::isnan(r) ? 0.0 : r);
  };
  const bool geom = v.joints != 0;
  std::uint8_t* w = sbuf_ + slen_;
  *w++ = static_cast<std::uint8_t>((v.side > 0 ? 1u : 0u) | ((v.events & 0x1Fu) << 1) | (geom ? kSeamGeometry : 0u));
  const std::int64_t t = q(v.travel_mm);
  w += put_varint(w, zigzag(t - sprev_travel_));
  sprev_travel_ = t;
  w += put_varint(w, zigzag(static_cast<std::int64_t>(v.timestamp_ns - sprev_ts_)));
  sprev_ts_ = v.timestamp_ns;
  if (geom) {
    std::int64_t root[3];
    for (int a = 0; a < 3; ++a) {
      root[a] = q(static_cast<double>(v.root[a]));
      w += put_varint(w, zigzag(root[a] - sprev_root_[a]));
      sprev_root_[a] = root[a];
    }
    for (int a = 0; a < 3; ++a) w += put_varint(w, zigzag(q(static_cast<double>(v.toe_flange[a])) - root[a]));
    for (int a = 0; a < 3; ++a) w += put_varint(w, zigzag(q(static_cast<double>(v.toe_web[a])) - root[a]));
    std::int16_t d[2];
    encode_unit(v.dir, d);
    le::put16(w, static_cast<std::uint16_t>(d[0]));
    le::put16(w + 2, static_cast<std::uint16_t>(d[1]));
    encode_unit(v.tangent, d);
    le::put16(w + 13, static_cast<std::uint16_t>(d[0]));
    le::put16(w + 15, static_cast<std::uint16_t>(d[1]));
    le::put16(w + 4, hundredths(v.leg_flange_mm, 65534));
    le::put16(w + 6, hundredths(v.leg_web_mm, 65534));
    const float c = std::nearbyint(v.convexity_mm * 100.0f);
    le::put16(w + 8, static_cast<std::uint16_t>(static_cast<std::int16_t>(c > 32767.0f ? 32767.0f : c < -32767.0f ? -32767.0f : c)));
    le::put16(w + 10, std::isnan(v.root_gap_mm) ? std::uint16_t{0xFFFF} : hundredths(v.root_gap_mm, 65534));
    w[12] = static_cast<std::uint8_t>(std::lround(std::fmax(0.0f, std::fmin(1.0f, v.quality)) * 255.0f));
    w += kSeamFixed;
    w += put_varint(w, v.joints);
  }
  slen_ = static_cast<std::size_t>(w - sbuf_);
  ++svert_;
  ++st_.seam_vertices;
  sts_ = v.timestamp_ns > sts_ ? v.timestamp_ns : sts_;
  stmin_ = t < stmin_ ? t : stmin_;
  stmax_ = t > stmax_ ? t : stmax_;
}

void Encoder::flush_seam() noexcept {
  if (slen_ == 0 || svert_ == 0) {
    slen_ = 0;
    return;
  }
  ++st_.seam_frames;
  seal(sbuf_, slen_, Kind::kSeam, svert_, 0, sts_, stmin_, stmax_);
}

void Encoder::heartbeat(std::uint64_t timestamp_ns, double travel_mm) noexcept {
  std::uint8_t b[kHeaderBytes + kMacBytes + kCrcBytes];
  std::size_t len = kHeaderBytes;
  const double r = std::nearbyint(travel_mm * inv_q_mm_);
  const std::int64_t t = std::isfinite(r) && std::fabs(r) <= static_cast<double>(kLimit) ? static_cast<std::int64_t>(r) : 0;
  ++st_.heartbeats;
  seal(b, len, Kind::kHeartbeat, 0, 0, timestamp_ns, t, t);
}

bool is_cloud_frame(const std::uint8_t* f, std::size_t len) noexcept {
  if (len <= kHeaderBytes) return false;
  const auto kind = static_cast<Kind>((f[off::kFlags] & kKindMask) >> kKindShift);
  return kind == Kind::kCloud || (kind == Kind::kExtended && f[kHeaderBytes] <= kExtPackedCloudLast);
}

Result peek(const std::uint8_t* d, std::size_t len, FrameHeader* h) noexcept {
  if (d == nullptr || len < kHeaderBytes + kCrcBytes) return Result::kTooShort;
  if (std::memcmp(d, kMagic, 4) != 0) return Result::kBadMagic;
  if (d[off::kVersion] != kVersion) return Result::kBadVersion;
  if (crc32c(d, len - kCrcBytes) != le::u32(d + len - kCrcBytes)) return Result::kBadCrc;
  h->flags = d[off::kFlags];
  h->kind = static_cast<Kind>((h->flags & kKindMask) >> kKindShift);
  h->key_check = le::u16(d + off::kKeyCheck);
  h->scan_id = le::u32(d + off::kScanId);
  h->sequence = le::u32(d + off::kSequence);
  h->timestamp_ns = le::u64(d + off::kTimestamp);
  h->travel_min_mm = static_cast<double>(le::i32(d + off::kTravelMin)) * 1e-3;
  h->travel_max_mm = static_cast<double>(le::i32(d + off::kTravelMax)) * 1e-3;
  h->quantum_nm = le::u32(d + off::kQuantum);
  h->cells = le::u16(d + off::kCells);
  h->points = le::u16(d + off::kPoints);
  if (h->quantum_nm == 0) return Result::kBadFormat;
  if ((h->flags & kFlagAuthenticated) && len < kHeaderBytes + kMacBytes + kCrcBytes) return Result::kTooShort;
  return Result::kOk;
}

void Receiver::init(const Mac* mac, CellFn fn, void* ctx) noexcept {
  mac_ = mac;
  fn_ = fn;
  ctx_ = ctx;
  st_ = ReceiverStats{};
  last_fv_ = 0;
  for (std::uint64_t& w : window_) w = 0;
  last_plain_ = 0;
}

void Receiver::set_freshness_floor(std::uint64_t fv) noexcept {
  last_fv_ = fv;
  for (std::uint64_t& w : window_) w = ~std::uint64_t{0};  // everything up to the floor is old
}

bool Receiver::seen(std::uint64_t back) const noexcept { return (window_[back >> 6] >> (back & 63)) & 1u; }
void Receiver::mark(std::uint64_t back) noexcept { window_[back >> 6] |= std::uint64_t{1} << (back & 63); }
void Receiver::slide(std::uint64_t by) noexcept {
  if (by >= kWindow) {
    for (std::uint64_t& w : window_) w = 0;
    return;
  }
  // Shift the 256-bit window toward older values by `by` bits.
  const std::size_t words = static_cast<std::size_t>(by >> 6), bits = static_cast<std::size_t>(by & 63);
  constexpr std::size_t n = kWindow / 64;
  for (std::size_t i = n; i-- > 0;) {
    std::uint64_t v = i >= words ? window_[i - words] << bits : 0;
    if (bits != 0 && i >= words + 1) v |= window_[i - words - 1] >> (64 - bits);
    window_[i] = v;
  }
}

Result Receiver::count(Result x) noexcept {
  switch (x) {
    case Result::kTooShort: ++st_.too_short; break;
    case Result::kBadMagic: ++st_.bad_magic; break;
    case Result::kBadVersion: ++st_.bad_version; break;
    case Result::kBadCrc: ++st_.bad_crc; break;
    case Result::kBadFormat: ++st_.bad_format; break;
    case Result::kKeyMismatch: ++st_.key_mismatch; break;
    case Result::kForged: ++st_.forged; break;
    case Result::kReplayed: ++st_.replayed; break;
    case Result::kUnexpectedAuth: ++st_.unexpected_auth; break;
    case Result::kOk: break;
  }
  return x;
}

Result Receiver::authenticate(const FrameHeader& h, const std::uint8_t* d, std::size_t payload_end, std::uint64_t fv) noexcept {
  const bool authed = (h.flags & kFlagAuthenticated) != 0;
  if (mac_ == nullptr) return authed ? Result::kKeyMismatch : Result::kOk;  // an authenticated link, and no key here
  if (!authed) return Result::kUnexpectedAuth;
  if (h.key_check != mac_->key_check) return Result::kKeyMismatch;
  std::uint8_t m[kMacBytes];
  mac_->compute(mac_->ctx, d, payload_end, fv, m);
  if (!constant_time_equal(m, d + payload_end, kMacBytes)) return Result::kForged;
  // Authentic, but accepted before (the window remembers the last kWindow values below the
  // newest), or older than the window, or not above what was accepted before a restart: a
  // replay, also of an earlier run's frames, whose scan id is lower.
  if (fv == 0 || (fv <= last_fv_ && (last_fv_ - fv >= kWindow || seen(last_fv_ - fv)))) return Result::kReplayed;
  return Result::kOk;
}

// Twice: everything validated first, so a malformed frame delivers nothing.
bool Receiver::decode_body(const FrameHeader& h, const std::uint8_t* body, const std::uint8_t* end) noexcept {
  switch (h.kind) {
    case Kind::kCloud:
      if (!decode_cells(h, body, end, false)) return false;
      (void)decode_cells(h, body, end, true);
      st_.points += h.points;
      break;
    case Kind::kExtended:
      if (body == end || *body > kExtPackedCloudLast) {
        ++st_.unknown_kind;  // an extended kind to come
        break;
      }
      if (!decode_packed(h, body, end, false)) return false;
      (void)decode_packed(h, body, end, true);
      st_.points += h.points;
      break;
    case Kind::kSeam:
      if (!decode_seam(h, body, end, false)) return false;
      (void)decode_seam(h, body, end, true);
      ++st_.seam_frames;
      st_.seam_vertices += h.cells;
      break;
    case Kind::kHeartbeat:
      if (body != end || h.cells != 0 || h.points != 0) return false;
      ++st_.heartbeats;
      break;
    default:
      ++st_.unknown_kind;  // authentic and fresh, but not for this decoder: skipped
      break;
  }
  return true;
}

void Receiver::accept(std::uint64_t fv) noexcept {
  if (mac_ != nullptr) {
    // Frames skipped within one run (a late one, overtaken by a seam frame, is found again); a new
    // run (scan id) starts its count afresh.
    if (fv > last_fv_) {
      if (last_fv_ != 0 && (last_fv_ >> 32) == (fv >> 32)) st_.lost += fv - last_fv_ - 1;
      slide(fv - last_fv_);
      last_fv_ = fv;
      mark(0);
    } else {
      mark(last_fv_ - fv);
      if (st_.lost != 0 && (last_fv_ >> 32) == (fv >> 32)) --st_.lost;
      ++st_.reordered;
    }
  } else {
    if (last_plain_ != 0 && fv > last_plain_ && (last_plain_ >> 32) == (fv >> 32)) st_.lost += fv - last_plain_ - 1;
    if (fv > last_plain_) last_plain_ = fv;
  }
  ++st_.accepted;
}

Result Receiver::receive(const std::uint8_t* d, std::size_t len) noexcept {
  ++st_.frames;
  FrameHeader h;
  const Result r = peek(d, len, &h);
  if (r != Result::kOk) return count(r);
  const bool authed = (h.flags & kFlagAuthenticated) != 0;
  const std::size_t payload_end = len - kCrcBytes - (authed ? kMacBytes : 0);
  // Freshness: the scan id (the sender's start counter) above the frame sequence.
  const std::uint64_t fv = (static_cast<std::uint64_t>(h.scan_id) << 32) | h.sequence;
  const Result a = authenticate(h, d, payload_end, fv);
  if (a != Result::kOk) return count(a);
  // Decoded after authentication: nothing unauthenticated is parsed further.
  if (!decode_body(h, d + kHeaderBytes, d + payload_end)) return count(Result::kBadFormat);
  accept(fv);
  return Result::kOk;
}

bool Receiver::decode_cells(const FrameHeader& h, const std::uint8_t* p, const std::uint8_t* end, bool deliver) noexcept {
  const double q_mm = static_cast<double>(h.quantum_nm) * 1e-6;
  std::int64_t origin[3] = {0, 0, 0};
  std::uint32_t cells = 0, points = 0;
  constexpr std::size_t kBatch = 32;  // points per callback: 640 bytes of stack
  Point out[kBatch];
  while (p < end) {
    std::uint64_t v;
    for (int a = 0; a < 3; ++a) {
      if (!get_varint(p, end, &v)) return false;
      const std::int64_t delta = unzigzag(v);  // any int64: bound it before adding
      if (delta > 2 * kLimit || delta < -2 * kLimit) return false;
      origin[a] += delta;
      if (origin[a] > kLimit || origin[a] < -kLimit) return false;
    }
    std::uint64_t cc;
    if (!get_varint(p, end, &cc) || cc < 2 || (cc >> 1) > 65535) return false;
    const std::uint32_t n = static_cast<std::uint32_t>(cc >> 1);
    const PointClass cls = (cc & 1) ? PointClass::kSteep : PointClass::kFlat;
    std::size_t k = 0;
    for (std::uint32_t j = 0; j < n; ++j) {
      std::int64_t c[3];
      for (int a = 0; a < 3; ++a) {
        if (!get_varint(p, end, &v) || v > static_cast<std::uint64_t>(2 * kLimit)) return false;
        c[a] = origin[a] + static_cast<std::int64_t>(v);
        if (c[a] > kLimit) return false;
      }
      if (deliver) {
        out[k] = Point{static_cast<float>(static_cast<double>(c[0]) * q_mm), static_cast<float>(static_cast<double>(c[1]) * q_mm),
                       static_cast<float>(static_cast<double>(c[2]) * q_mm), 0.0f, 0};
        if (++k == kBatch) {
          if (fn_) fn_(ctx_, h, out, k, cls);
          k = 0;
        }
      }
    }
    if (deliver && k && fn_) fn_(ctx_, h, out, k, cls);
    ++cells;
    points += n;
  }
  return cells == h.cells && points == h.points;
}

// A packed cloud: the travel axis, then the range code of h.points points (proto/out/packed.hpp); the
// points go out in runs of one class, h.cells runs.
bool Receiver::decode_packed(const FrameHeader& h, const std::uint8_t* p, const std::uint8_t* end, bool deliver) noexcept {
  if (end - p < 1 || *p > kExtPackedCloudLast || h.points == 0) return false;
  const unsigned axis = *p++;
  const double q_mm = static_cast<double>(h.quantum_nm) * 1e-6;
  packed::Decoder dec;
  dec.start(&model_, p, static_cast<std::size_t>(end - p), axis);
  constexpr std::size_t kBatch = 32;  // points per callback: 640 bytes of stack
  Point out[kBatch];
  std::size_t k = 0;
  std::uint32_t runs = 0;
  std::uint8_t cls = 0;
  auto hand_on = [&] {
    if (deliver && k != 0 && fn_) fn_(ctx_, h, out, k, cls ? PointClass::kSteep : PointClass::kFlat);
    k = 0;
  };
  for (std::uint32_t j = 0; j < h.points; ++j) {
    packed::QPoint q;
    if (!dec.next(&q)) return false;
    if (j == 0 || q.cls != cls) {
      hand_on();
      cls = q.cls;
      ++runs;
    }
    out[k++] = Point{static_cast<float>(static_cast<double>(q.q[0]) * q_mm), static_cast<float>(static_cast<double>(q.q[1]) * q_mm),
                     static_cast<float>(static_cast<double>(q.q[2]) * q_mm), 0.0f, 0};
    if (k == kBatch) hand_on();
  }
  hand_on();
  return dec.done() && runs == h.cells;
}

bool Receiver::decode_seam(const FrameHeader& h, const std::uint8_t* p, const std::uint8_t* end, bool deliver) noexcept {
  const double q_mm = static_cast<double>(h.quantum_nm) * 1e-6;
  std::int64_t root[3] = {0, 0, 0}, travel = 0;
  std::uint64_t ts = 0;
  std::uint32_t n = 0;
  if (h.points != 0) return false;
  auto delta = [&](std::int64_t& acc) {
    std::uint64_t v;
    if (!get_varint(p, end, &v)) return false;
    const std::int64_t dv = unzigzag(v);
    if (dv > 2 * kLimit || dv < -2 * kLimit) return false;
    acc += dv;
    return acc <= kLimit && acc >= -kLimit;
  };
  while (p < end) {
    const std::uint8_t head = *p++;
    if (head & 0x80) return false;  // reserved bit
    seam::SeamVertex v;
    v.side = static_cast<std::int8_t>((head & 1) ? 1 : -1);
    v.events = static_cast<std::uint8_t>((head >> 1) & 0x1F);
    if (!delta(travel)) return false;
    std::uint64_t dts;
    if (!get_varint(p, end, &dts)) return false;
    ts += static_cast<std::uint64_t>(unzigzag(dts));
    v.travel_mm = static_cast<double>(travel) * q_mm;
    v.timestamp_ns = ts;
    v.root_gap_mm = std::nanf("");
    if (head & kSeamGeometry) {
      for (int a = 0; a < 3; ++a) {
        if (!delta(root[a])) return false;
        v.root[a] = static_cast<float>(static_cast<double>(root[a]) * q_mm);
      }
      for (float* toe : {v.toe_flange, v.toe_web})
        for (int a = 0; a < 3; ++a) {
          std::int64_t c = root[a];
          if (!delta(c)) return false;
          toe[a] = static_cast<float>(static_cast<double>(c) * q_mm);
        }
      if (end - p < static_cast<std::ptrdiff_t>(kSeamFixed)) return false;
      const std::int16_t dir[2] = {le::i16(p), le::i16(p + 2)}, tan[2] = {le::i16(p + 13), le::i16(p + 15)};
      decode_unit(dir, v.dir);
      decode_unit(tan, v.tangent);
      v.leg_flange_mm = static_cast<float>(le::u16(p + 4)) * 0.01f;
      v.leg_web_mm = static_cast<float>(le::u16(p + 6)) * 0.01f;
      v.convexity_mm = static_cast<float>(le::i16(p + 8)) * 0.01f;
      const std::uint16_t gap = le::u16(p + 10);
      v.root_gap_mm = gap == 0xFFFF ? std::nanf("") : static_cast<float>(gap) * 0.01f;
      v.quality = static_cast<float>(p[12]) / 255.0f;
      p += kSeamFixed;
      std::uint64_t joints;
      if (!get_varint(p, end, &joints) || joints == 0 || joints > 65535) return false;
      v.joints = static_cast<std::uint16_t>(joints);
    }
    if (deliver && seam_fn_) seam_fn_(seam_ctx_, h, v);
    ++n;
  }
  return n == h.cells;
}

}  // namespace seamstream::proto::frame
