#include "seamstream/proto/out/packed.hpp"

#include <limits>
#include <type_traits>

namespace seamstream::proto::packed {

namespace {

constexpr unsigned kProbBits = 12, kAdapt = 4;
constexpr std::uint16_t kHalf = 1u << (kProbBits - 1);
constexpr std::uint32_t kTop = 1u << 24;
constexpr std::int64_t kLimit = 2147483647;  // coordinates stay within int32
constexpr std::int64_t kPredictMax = std::int64_t{1} << 20;  // products below stay far inside int64

void reset_value(Model::Value& v) noexcept {
  for (std::uint16_t& p : v.len) p = kHalf;
  for (std::uint16_t& p : v.m1) p = kHalf;
  for (auto& pp : v.m2) pp[0] = pp[1] = kHalf;
}

inline unsigned bit_length(std::uint64_t v) noexcept {
  return v == 0 ? 0u : 64u - static_cast<unsigned>(__builtin_clzll(v));  // CLZ on every target
}
inline unsigned bit_length(std::uint32_t v) noexcept {
  return v == 0 ? 0u : 32u - static_cast<unsigned>(__builtin_clz(v));
}
// The magnitude of v in its unsigned type (std::int32_t or std::int64_t).
template <class I>
inline std::make_unsigned_t<I> magnitude(I v) noexcept {
  using U = std::make_unsigned_t<I>;
  return v < 0 ? static_cast<U>(static_cast<U>(-(v + 1)) + 1u) : static_cast<U>(v);
}
inline unsigned along_ctx(unsigned len) noexcept { return len <= 5 ? 0u : len <= 8 ? 1u : 2u; }
inline unsigned perp_ctx(unsigned len) noexcept { return len <= 4 ? 0u : len <= 6 ? 1u : len <= 8 ? 2u : 3u; }

// The same-scanline prediction, shared by both sides: the scanline's direction at its last point
// (the step between its last two points, or the last direction seen when the scanline has only
// one point yet), its dominant axis a and that axis' sign. In I = std::int32_t only where the
// values fit (the encoder's small points): the same results as in std::int64_t.
template <class I>
struct DirectionOf {
  I d[2];
  unsigned a, b;
  I sign;
};
using Direction = DirectionOf<std::int64_t>;
template <class I>
inline DirectionOf<I> direction(const I d0, const I d1) noexcept {
  DirectionOf<I> r{{d0, d1}, 0, 1, 1};
  const auto m0 = magnitude(d0), m1 = magnitude(d1);
  if (m1 > m0) {
    r.a = 1;
    r.b = 0;
  }
  r.sign = r.d[r.a] < 0 ? -1 : 1;
  return r;
}
// The across part's prediction from the along part: the straight continuation of the scanline.
template <class I>
inline I across_prediction(const DirectionOf<I>& dir, I step_a) noexcept {
  const I da = dir.d[dir.a], db = dir.d[dir.b];
  if (da == 0 || step_a >= kPredictMax || step_a <= -kPredictMax || db >= kPredictMax || db <= -kPredictMax) return 0;
  // |step_a * db| < 2^40; the quotient's magnitude is at most |step_a| (|db| <= |da|): fits in I.
  return static_cast<I>(quotient(static_cast<std::int64_t>(step_a) * db, da));
}

}  // namespace

std::int64_t quotient(std::int64_t num, std::int64_t den) noexcept {
  // In 32 bits when both fit (num above INT32_MIN, so never INT32_MIN / -1): the same quotient,
  // truncated toward zero either way, and no 64-bit division, which a 32-bit core (the Cortex-M7)
  // does in a library call of some hundred instructions.
  constexpr std::int64_t kMax32 = std::numeric_limits<std::int32_t>::max();
  if (num >= -kMax32 && num <= kMax32 && den >= -kMax32 && den <= kMax32)
    return static_cast<std::int32_t>(num) / static_cast<std::int32_t>(den);
  return num / den;
}

void Model::reset() noexcept {
  for (Value& v : first) reset_value(v);
  reset_value(line_dt);
  for (Value& v : line_u) reset_value(v);
  for (Value& v : along) reset_value(v);
  for (Value& v : perp) reset_value(v);
  new_line[0] = new_line[1] = cls[0] = cls[1] = kHalf;
  sign_dt = kHalf;
  sign_line[0] = sign_line[1] = kHalf;
  for (std::uint16_t& p : sign_along) p = kHalf;
  for (std::uint16_t& p : sign_perp) p = kHalf;
}

// -- Encoder ----------------------------------------------------------------------------------------

void Encoder::start(Model* m, std::uint8_t* out, std::size_t cap, unsigned travel_axis) noexcept {
  m_ = m;
  m_->reset();
  out_ = out;
  cap_ = cap;
  pos_ = n_ = 0;
  ta_ = travel_axis < 3 ? travel_axis : 0;
  a0_ = ta_ == 0 ? 1u : 0u;
  a1_ = ta_ == 2 ? 1u : 2u;
  low_ = 0;
  range_ = 0xFFFFFFFFu;
  cache_ = 0;
  cache_size_ = 1;
  first_byte_ = true;
  overflow_ = false;
  h_ = History{};
  h_.last_dir[0] = 1;
  h_.last_dir[1] = 0;
  prev_cls_ = 0;
  nundo_ = 0;
}

void Encoder::out(std::uint8_t b) noexcept {
  if (first_byte_) {  // the range coder's first byte is always 0: not sent
    first_byte_ = false;
    return;
  }
  if (pos_ < cap_) out_[pos_] = b;
  else overflow_ = true;
  ++pos_;
}

void Encoder::shift_low() noexcept {
  if (static_cast<std::uint32_t>(low_) < 0xFF000000u || (low_ >> 32) != 0) {
    const std::uint8_t carry = static_cast<std::uint8_t>(low_ >> 32);
    std::uint8_t b = cache_;
    do {
      out(static_cast<std::uint8_t>(b + carry));
      b = 0xFF;
    } while (--cache_size_ != 0);
    cache_ = static_cast<std::uint8_t>(low_ >> 24);
  }
  ++cache_size_;
  low_ = (low_ & 0x00FFFFFFu) << 8;
}

void Encoder::renormalize(std::uint64_t& low, std::uint32_t& range) noexcept {
  low_ = low;
  do {
    range <<= 8;
    shift_low();
  } while (range < kTop);
  low = low_;
}

template <bool kLog, bool kCompact>
struct Encoder::Local {
  Encoder& e;
  std::uint64_t low;
  std::uint32_t range;

  std::size_t nundo;  // the take-back's log, counted here (kLog)

  explicit Local(Encoder& enc) noexcept : e(enc), low(enc.low_), range(enc.range_), nundo(enc.nundo_) {}
  ~Local() {
    e.low_ = low;
    e.range_ = range;
    if constexpr (kLog) e.nundo_ = nundo;
  }
  Local(const Local&) = delete;
  Local& operator=(const Local&) = delete;

  // kCompact (the 64-bit differences' code, for coordinates past +-2^29 quanta: rare): a decision
  // a call, a fraction of the inlined code's size.
  [[gnu::always_inline]] void bit(std::uint16_t& p, unsigned b) noexcept {
    if constexpr (kCompact) bit_call(p, b);
    else bit_inline(p, b);
  }
  [[gnu::noinline]] void bit_call(std::uint16_t& p, unsigned b) noexcept { bit_inline(p, b); }

  [[gnu::always_inline]] void bit_inline(std::uint16_t& p, unsigned b) noexcept {
    if constexpr (kLog) {
      if (nundo < kUndo) e.undo_[nundo] = Undo{&p, p};
      ++nundo;
    }
    const std::uint32_t pv = p;
    const std::uint32_t bound = (range >> kProbBits) * pv;
    // Selects, not branches (conditional moves; IT blocks on Thumb-2): the bit is data. The
    // probability moves a sixteenth of the way to 4096 for a 0, p - floor(p / 16) for a 1: that is
    // p + floor((15 - p) / 16), one arithmetic shift for both.
    const bool one = (b & 1u) != 0;
    const std::int32_t toward = one ? std::int32_t{(1 << kAdapt) - 1} : std::int32_t{1 << kProbBits};
    p = static_cast<std::uint16_t>(static_cast<std::int32_t>(pv) + ((toward - static_cast<std::int32_t>(pv)) >> kAdapt));
    low += one ? bound : 0u;
    range = one ? range - bound : bound;
    if (range < kTop) [[unlikely]] e.renormalize(low, range);
  }

  // nbits <= 31 bits of v, the highest first.
  [[gnu::always_inline]] void direct(std::uint32_t v, unsigned nbits) noexcept {
    while (nbits-- > 0) {
      range >>= 1;
      low += range & (0u - ((v >> nbits) & 1u));
      if (range < kTop) [[unlikely]] e.renormalize(low, range);
    }
  }

  // Its bit length on the 6-level tree (the node at level k: the length's top k bits under a 1),
  // then its two bits below the top one, adaptive, then the rest direct.
  template <class V>  // std::uint32_t or std::uint64_t
  [[gnu::always_inline]] void value(Model::Value& m, V v) noexcept {
    const unsigned n = bit_length(v);  // 0 .. 33 for the values coded here
    bit(m.len[1], n >> 5);
    bit(m.len[2u | (n >> 5)], (n >> 4) & 1u);
    bit(m.len[4u | (n >> 4)], (n >> 3) & 1u);
    bit(m.len[8u | (n >> 3)], (n >> 2) & 1u);
    bit(m.len[16u | (n >> 2)], (n >> 1) & 1u);
    bit(m.len[32u | (n >> 1)], n & 1u);
    if (n < 2) return;
    const unsigned t1 = static_cast<unsigned>(v >> (n - 2)) & 1u;
    bit(m.m1[n], t1);
    if (n < 3) return;
    bit(m.m2[n][t1], static_cast<unsigned>(v >> (n - 3)) & 1u);
    direct(static_cast<std::uint32_t>(v), n - 3);  // n - 3 <= 30 bits: the low word holds them
  }
};

bool Encoder::put(const QPoint& p) noexcept {
  constexpr std::int32_t kSmall = std::int32_t{1} << 29;
  const bool small = p.q[0] > -kSmall && p.q[0] < kSmall && p.q[1] > -kSmall && p.q[1] < kSmall && p.q[2] > -kSmall &&
                     p.q[2] < kSmall;
  const bool narrow = small && h_.small_p1 && h_.small_p2 && h_.small_line0 && h_.small_dir;
  if (size_after_finish() + kWorstPoint <= cap_) [[likely]] {  // it fits whatever it costs: nothing to take back
    if (narrow) code<false, std::int32_t>(p, small);
    else code<false, std::int64_t>(p, small);
    ++n_;
    return true;
  }
  return put_near_end(p, small, narrow);
}

// Near the end: taken back whole if it does not fit (the coder's state, the history and the
// models it touched). Out of line: put()'s common case needs no frame for these copies.
bool Encoder::put_near_end(const QPoint& p, bool small, bool narrow) noexcept {
  const std::uint64_t low = low_;
  const std::size_t cache_size = cache_size_;
  const std::uint32_t range = range_;
  const std::uint8_t cache = cache_, prev_cls = prev_cls_;
  const std::size_t pos = pos_;
  const bool first_byte = first_byte_;
  const History h = h_;
  nundo_ = 0;
  if (narrow) code<true, std::int32_t>(p, small);
  else code<true, std::int64_t>(p, small);
  if (!overflow_ && nundo_ <= kUndo && size_after_finish() <= cap_) {
    ++n_;
    return true;
  }
  for (std::size_t i = (nundo_ < kUndo ? nundo_ : kUndo); i-- > 0;) *undo_[i].p = undo_[i].v;
  low_ = low;
  cache_size_ = cache_size;
  range_ = range;
  cache_ = cache;
  prev_cls_ = prev_cls;
  pos_ = pos;
  first_byte_ = first_byte;
  overflow_ = false;
  h_ = h;
  return false;
}

template <bool kLog, class I>
void Encoder::code(const QPoint& p, bool small) noexcept {
  Local<kLog, !std::is_same_v<I, std::int32_t>> c(*this);
  const I q[3] = {p.q[ta_], p.q[a0_], p.q[a1_]};  // travel, then the two across axes
  const auto hist = [](std::int64_t v) { return static_cast<I>(v); };  // exact: see History::small_*
  const std::int32_t* const pq = p.q;
  if (!h_.any) {
    for (int k = 0; k < 3; ++k) {
      c.value(m_->first[k], magnitude(q[k]) * 2u + (q[k] < 0 ? 1u : 0u));
    }
    h_.line0[0] = pq[ta_];
    h_.line0[1] = pq[a0_];
    h_.line0[2] = pq[a1_];
    h_.small_line0 = small;
    h_.any = true;
    h_.p2_on_line = false;
  } else {
    const I dt = q[0] - hist(h_.p1[0]);
    const unsigned nl = dt != 0 ? 1u : 0u;
    c.bit(m_->new_line[h_.p2_on_line ? 1 : 0], nl);
    if (nl) {
      c.value(m_->line_dt, magnitude(dt) - 1u);
      c.bit(m_->sign_dt, dt < 0 ? 1u : 0u);
      for (int k = 0; k < 2; ++k) {
        const I du = q[1 + k] - hist(h_.line0[1 + k]);
        c.value(m_->line_u[k], magnitude(du));
        if (du != 0) c.bit(m_->sign_line[k], du < 0 ? 1u : 0u);
      }
      h_.line0[0] = pq[ta_];
      h_.line0[1] = pq[a0_];
      h_.line0[2] = pq[a1_];
      h_.small_line0 = small;
      h_.p2_on_line = false;
    } else {
      const DirectionOf<I> dir = h_.p2_on_line ? direction<I>(hist(h_.p1[1]) - hist(h_.p2[1]), hist(h_.p1[2]) - hist(h_.p2[2]))
                                               : direction<I>(hist(h_.last_dir[0]), hist(h_.last_dir[1]));
      const I s[2] = {q[1] - hist(h_.p1[1]), q[2] - hist(h_.p1[2])};
      const I along = s[dir.a] * dir.sign;
      const unsigned ac = h_.along_ctx;
      const auto amag = magnitude(along);
      c.value(m_->along[ac], amag);
      if (along != 0) c.bit(m_->sign_along[ac], along < 0 ? 1u : 0u);
      const I perp = s[dir.b] - across_prediction(dir, s[dir.a]);
      const unsigned alen = bit_length(amag), pc = perp_ctx(alen);
      c.value(m_->perp[pc], magnitude(perp));
      if (perp != 0) c.bit(m_->sign_perp[pc], perp < 0 ? 1u : 0u);
      h_.along_ctx = along_ctx(alen);
      h_.last_dir[0] = s[0];
      h_.last_dir[1] = s[1];
      h_.small_dir = small && h_.small_p1;  // |q - p1| < 2^30
      h_.p2_on_line = true;
    }
  }
  c.bit(m_->cls[prev_cls_], p.cls & 1u);
  prev_cls_ = static_cast<std::uint8_t>(p.cls & 1u);
  for (int k = 0; k < 3; ++k) h_.p2[k] = h_.p1[k];
  h_.p1[0] = pq[ta_];
  h_.p1[1] = pq[a0_];
  h_.p1[2] = pq[a1_];
  h_.small_p2 = h_.small_p1;
  h_.small_p1 = small;
}

std::size_t Encoder::finish() noexcept {
  for (int i = 0; i < 5; ++i) shift_low();
  return pos_;  // put() kept it within cap
}

// -- Decoder ----------------------------------------------------------------------------------------

void Decoder::start(Model* m, const std::uint8_t* in, std::size_t len, unsigned travel_axis) noexcept {
  m_ = m;
  m_->reset();
  in_ = in;
  len_ = len;
  pos_ = 0;
  bad_ = false;
  ta_ = travel_axis < 3 ? travel_axis : 0;
  a0_ = ta_ == 0 ? 1u : 0u;
  a1_ = ta_ == 2 ? 1u : 2u;
  range_ = 0xFFFFFFFFu;
  code_ = 0;
  for (int i = 0; i < 4; ++i) {
    code_ <<= 8;
    if (pos_ < len_) code_ |= in_[pos_];
    else bad_ = true;
    ++pos_;
  }
  h_ = History{};
  h_.last_dir[0] = 1;
  h_.last_dir[1] = 0;
  prev_cls_ = 0;
}

void Decoder::normalize() noexcept {
  while (range_ < kTop) {
    range_ <<= 8;
    code_ <<= 8;
    if (pos_ < len_) code_ |= in_[pos_];
    else bad_ = true;  // a code never reads past its end
    ++pos_;
  }
}

unsigned Decoder::bit(std::uint16_t& p) noexcept {
  const std::uint32_t bound = (range_ >> kProbBits) * p;
  const unsigned b = code_ >= bound ? 1u : 0u;
  const std::uint32_t one = 0u - b;
  code_ -= bound & one;
  range_ = (bound & ~one) | ((range_ - bound) & one);
  const unsigned up = p + (((1u << kProbBits) - p) >> kAdapt), down = p - (p >> kAdapt);
  p = static_cast<std::uint16_t>((up & ~one) | (down & one));
  normalize();
  return b;
}

std::uint64_t Decoder::direct(unsigned nbits) noexcept {
  std::uint64_t v = 0;
  while (nbits-- > 0) {
    range_ >>= 1;
    unsigned b = 0;
    if (code_ >= range_) {
      code_ -= range_;
      b = 1;
    }
    v = (v << 1) | b;
    normalize();
  }
  return v;
}

bool Decoder::value(Model::Value& m, std::uint64_t* v) noexcept {
  unsigned node = 1;
  for (int i = 0; i < 6; ++i) node = node * 2 + bit(m.len[node]);
  const unsigned n = node - 64;
  if (n > 33) {  // no coded value is that long
    bad_ = true;
    return false;
  }
  if (n < 2) {
    *v = n;
    return true;
  }
  const unsigned t1 = bit(m.m1[n]);
  std::uint64_t r = 2u | t1;
  if (n >= 3) {
    r = (r << 1) | bit(m.m2[n][t1]);
    r = (r << (n - 3)) | direct(n - 3);
  }
  *v = r;
  return true;
}

bool Decoder::in_range(const std::int64_t q[3]) noexcept {
  for (int k = 0; k < 3; ++k)
    if (q[k] > kLimit || q[k] < -kLimit) {
      bad_ = true;
      return false;
    }
  return true;
}

bool Decoder::next(QPoint* out) noexcept {
  if (bad_) return false;
  std::int64_t q[3];
  std::uint64_t v;
  auto signed_of = [](std::uint64_t mag, unsigned neg) {
    return neg ? -static_cast<std::int64_t>(mag) : static_cast<std::int64_t>(mag);  // mag < 2^34
  };
  if (!h_.any) {
    for (int k = 0; k < 3; ++k) {
      if (!value(m_->first[k], &v)) return false;
      q[k] = signed_of(v >> 1, static_cast<unsigned>(v & 1u));
    }
    if (!in_range(q)) return false;
    for (int k = 0; k < 3; ++k) h_.line0[k] = static_cast<std::int32_t>(q[k]);
    h_.any = true;
    h_.p2_on_line = false;
  } else {
    const unsigned nl = bit(m_->new_line[h_.p2_on_line ? 1 : 0]);
    if (nl) {
      if (!value(m_->line_dt, &v)) return false;
      q[0] = h_.p1[0] + signed_of(v + 1u, bit(m_->sign_dt));
      for (int k = 0; k < 2; ++k) {
        if (!value(m_->line_u[k], &v)) return false;
        q[1 + k] = h_.line0[1 + k] + (v != 0 ? signed_of(v, bit(m_->sign_line[k])) : 0);
      }
      if (!in_range(q)) return false;
      for (int k = 0; k < 3; ++k) h_.line0[k] = static_cast<std::int32_t>(q[k]);
      h_.p2_on_line = false;
    } else {
      const Direction dir = h_.p2_on_line ? direction(std::int64_t{h_.p1[1]} - h_.p2[1], std::int64_t{h_.p1[2]} - h_.p2[2])
                                          : direction(h_.last_dir[0], h_.last_dir[1]);
      const unsigned ac = h_.along_ctx;
      if (!value(m_->along[ac], &v)) return false;
      const std::int64_t along = v != 0 ? signed_of(v, bit(m_->sign_along[ac])) : 0;
      const unsigned alen = bit_length(v), pc = perp_ctx(alen);
      std::int64_t s[2];
      s[dir.a] = along * dir.sign;
      if (!value(m_->perp[pc], &v)) return false;
      const std::int64_t perp = v != 0 ? signed_of(v, bit(m_->sign_perp[pc])) : 0;
      s[dir.b] = perp + across_prediction(dir, s[dir.a]);
      q[0] = h_.p1[0];
      q[1] = h_.p1[1] + s[0];
      q[2] = h_.p1[2] + s[1];
      h_.along_ctx = along_ctx(alen);
      h_.last_dir[0] = s[0];
      h_.last_dir[1] = s[1];
      h_.p2_on_line = true;
    }
  }
  const unsigned c = bit(m_->cls[prev_cls_]);
  prev_cls_ = static_cast<std::uint8_t>(c);
  if (!in_range(q)) return false;
  for (int k = 0; k < 3; ++k) {
    h_.p2[k] = h_.p1[k];
    h_.p1[k] = static_cast<std::int32_t>(q[k]);
  }
  if (bad_) return false;
  out->q[ta_] = static_cast<std::int32_t>(q[0]);
  out->q[a0_] = static_cast<std::int32_t>(q[1]);
  out->q[a1_] = static_cast<std::int32_t>(q[2]);
  out->cls = static_cast<std::uint8_t>(c);
  return true;
}

}  // namespace seamstream::proto::packed
