// Sub-cube reduction. See subcube_reducer.hpp.
#include "seamstream/reduce/subcube_reducer.hpp"

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cmath>
#include <cstring>
#include <limits>

#include "seamstream/core/hash.hpp"
#include "seamstream/core/lanes.hpp"
#include "seamstream/core/rounding.hpp"

#if SEAMSTREAM_AVX2_KERNELS
#include <immintrin.h>
#endif

namespace seamstream::reduce {

namespace {


inline std::uint32_t sub_axis(float local, float scale, std::uint32_t m) {
  const float s = local * scale;
  if (!(s > 0.0f)) return 0;
  const std::uint32_t u = static_cast<std::uint32_t>(s);  // s > 0: truncation is floor
  return u >= m ? m - 1 : u;
}

[[maybe_unused]] inline void local_of(const double o[3], const Point& p, float* l) {  // no vector unit only
  l[0] = static_cast<float>(static_cast<double>(p.x_mm) - o[0]);
  l[1] = static_cast<float>(static_cast<double>(p.y_mm) - o[1]);
  l[2] = static_cast<float>(static_cast<double>(p.z_mm) - o[2]);
}

// Centre of sub-box u along one axis, the last one cut at the cell's side.
inline float box_centre(std::uint32_t u, float side, float cell) {
  const float lo = static_cast<float>(u) * side;
  return 0.5f * (lo + std::min(lo + side, cell));
}

#if SEAMSTREAM_AVX2_KERNELS
// SubCubeReducer::localise built for AVX2 (chosen at run time, core/lanes.hpp): a point's x, y, z
// (and intensity) to four doubles in one conversion, less the corner, back to float, four points
// transposed to an x, a y and a z vector. Each lane the conversions and subtraction of local_of(),
// so the same coordinates bit for bit.
[[gnu::target("avx2"), gnu::always_inline]] inline __m128 local_avx2(const Point& q, __m256d o) noexcept {
  return _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_cvtps_pd(_mm_loadu_ps(&q.x_mm)), o));
}
[[gnu::target("avx2")]] void localise_avx2(const Point* in, std::uint32_t n, const double corner[3], float* lx, float* ly,
                                           float* lz) noexcept {
  const __m256d o = _mm256_setr_pd(corner[0], corner[1], corner[2], 0.0);
  std::uint32_t i = 0;
  for (; i + 4 <= n; i += 4) {
    const __m128 a = local_avx2(in[i], o), b = local_avx2(in[i + 1], o);
    const __m128 c = local_avx2(in[i + 2], o), d = local_avx2(in[i + 3], o);
    const __m128 ab_xy = _mm_unpacklo_ps(a, b), cd_xy = _mm_unpacklo_ps(c, d);  // x0 x1 y0 y1, x2 x3 y2 y3
    const __m128 ab_z = _mm_unpackhi_ps(a, b), cd_z = _mm_unpackhi_ps(c, d);    // z0 z1 i0 i1, z2 z3 i2 i3
    _mm_storeu_ps(lx + i, _mm_movelh_ps(ab_xy, cd_xy));
    _mm_storeu_ps(ly + i, _mm_movehl_ps(cd_xy, ab_xy));
    _mm_storeu_ps(lz + i, _mm_movelh_ps(ab_z, cd_z));
  }
  for (; i < n; ++i) {
    alignas(16) float l[4];
    _mm_store_ps(l, local_avx2(in[i], o));
    lx[i] = l[0];
    ly[i] = l[1];
    lz[i] = l[2];
  }
}
#endif

}  // namespace

void SubCubeReducer::layout(ArenaLayout& a, std::uint32_t max_points) noexcept {
  const std::uint32_t slots = open_slots_for(max_points);
  mask_ = slots - 1;
  subs_ = a.take<SubCube>(slots);
  point_slot_ = a.take<std::uint32_t>(max_points);
  local_ = a.take<float>(3 * std::size_t{max_points});
  cap_ = max_points;
}

// Each point's coordinates relative to the cell's corner, once per cell (in double: the corner of
// a long scan is far from 0), as three float arrays every pass reads.
void SubCubeReducer::localise(const Point* in, std::uint32_t n, const double corner[3]) noexcept {
  float* lx = local_;
  float* ly = local_ + cap_;
  float* lz = local_ + 2 * std::size_t{cap_};
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) {
    localise_avx2(in, n, corner, lx, ly, lz);
  } else
#endif
  if constexpr (kVectorUnit) {
    // The three axes in lanes, in double: the same conversions and subtractions as local_of's, lane
    // by lane (lane 3, the intensity, is carried along and never stored).
    typedef double D4 __attribute__((vector_size(32)));  // NOLINT(modernize-use-using): attribute syntax
    const D4 o{corner[0], corner[1], corner[2], 0.0};
    const auto local = [&o](const Point& q) {
      F4 p;
      std::memcpy(&p, &q, sizeof p);  // x, y, z and intensity: the first 16 bytes of a Point
      return __builtin_convertvector(__builtin_convertvector(p, D4) - o, F4);
    };
    std::uint32_t i = 0;
    for (; i + 4 <= n; i += 4) {  // four points, transposed to an x, a y and a z vector
      const F4 a = local(in[i]), b = local(in[i + 1]), c = local(in[i + 2]), d = local(in[i + 3]);
      const F4 ab_xy = __builtin_shufflevector(a, b, 0, 4, 1, 5), cd_xy = __builtin_shufflevector(c, d, 0, 4, 1, 5);
      const F4 ab_z = __builtin_shufflevector(a, b, 2, 6, 2, 6), cd_z = __builtin_shufflevector(c, d, 2, 6, 2, 6);
      const F4 x = __builtin_shufflevector(ab_xy, cd_xy, 0, 1, 4, 5);
      const F4 y = __builtin_shufflevector(ab_xy, cd_xy, 2, 3, 6, 7);
      const F4 z = __builtin_shufflevector(ab_z, cd_z, 0, 1, 4, 5);
      std::memcpy(lx + i, &x, sizeof x);
      std::memcpy(ly + i, &y, sizeof y);
      std::memcpy(lz + i, &z, sizeof z);
    }
    for (; i < n; ++i) {
      const F4 l = local(in[i]);
      lx[i] = l[0];
      ly[i] = l[1];
      lz[i] = l[2];
    }
  } else {
    for (std::uint32_t i = 0; i < n; ++i) {
      float l[3];
      local_of(corner, in[i], l);
      lx[i] = l[0];
      ly[i] = l[1];
      lz[i] = l[2];
    }
  }
  local_in_ = in;
  local_n_ = n;
}

void SubCubeReducer::init() noexcept {
  for (std::uint32_t i = 0; i <= mask_; ++i) subs_[i] = SubCube{0, 0, 0, 0, 0, 0, 0, 0};
  stamp_ = 0;
}

SubGrid SubCubeReducer::grid_of_side(const double corner[3], float cell_mm, float side_mm) noexcept {
  const float m = std::ceil(cell_mm / side_mm - 1e-4f);  // a side that divides the cell exactly stays exact
  const auto div = static_cast<std::uint32_t>(std::clamp(m, 1.0f, static_cast<float>(kMaxDivisions)));
  SubGrid g{{corner[0], corner[1], corner[2]}, cell_mm, std::max(side_mm, cell_mm / static_cast<float>(div)), div};
  return g;
}

SubGrid SubCubeReducer::grid_of_divisions(const double corner[3], float cell_mm, std::uint32_t m) noexcept {
  m = std::clamp<std::uint32_t>(m, 1u, kMaxDivisions);
  return SubGrid{{corner[0], corner[1], corner[2]}, cell_mm, cell_mm / static_cast<float>(m), m};
}

// Open addressing over (at least) twice the points a cell can hold; an entry belongs to the
// current pass when its stamp matches.
std::uint32_t SubCubeReducer::slot(std::uint32_t key, std::uint32_t stamp, std::uint32_t* used) noexcept {
  for (std::uint32_t h = static_cast<std::uint32_t>(mix64(key)) & mask_;; h = (h + 1) & mask_) {
    SubCube& s = subs_[h];
    if (s.stamp != stamp) {
      s = SubCube{0, 0, 0, 0, std::numeric_limits<float>::max(), 0, stamp, key};
      ++*used;
      return h;
    }
    if (s.key == key) return h;
  }
}

std::uint32_t SubCubeReducer::occupied(const Point* in, std::uint32_t n, const SubGrid& g) noexcept {
  localise(in, n, g.corner);
  return assign(n, g);
}

// point_slot_[i] = (a m + b) m + c for every point, a, b, c as sub_axis() gives them: clamping in
// float before the truncation gives the same integers (m - 1 < 1024 is exact; NaN and values <= 0
// go to 0 in both). Four points a step, the rest one by one.
void SubCubeReducer::direct_slots(std::uint32_t n, float scale, std::uint32_t m) noexcept {
  typedef std::int32_t I4 __attribute__((vector_size(16)));  // NOLINT(modernize-use-using): attribute syntax
  const float* lx = local_;
  const float* ly = local_ + cap_;
  const float* lz = local_ + 2 * std::size_t{cap_};
  const F4 sc = splat(scale), zero = splat(0.0f), top = splat(static_cast<float>(m - 1));
  const auto index = [&](const float* l) {
    F4 v;
    std::memcpy(&v, l, sizeof v);
    v = v * sc;
    v = v > zero ? v : zero;
    v = v < top ? v : top;
    return __builtin_convertvector(v, I4);
  };
  const auto mi = static_cast<std::int32_t>(m);
  std::uint32_t* const slots = point_slot_;  // in a register: a store through it could alias this
  std::uint32_t i = 0;
#if SEAMSTREAM_AVX2_KERNELS
  // In the AVX2 build (choose_avx2 and reduce_avx2 inline this), eight points a step first, one
  // 256-bit register an axis, each lane the four-point step's operations. Not in the SSE2 one:
  // SSE2 has no 32-bit lane multiply, and eight lanes cost it more than twice four.
  typedef float F8 __attribute__((vector_size(32)));         // NOLINT(modernize-use-using): attribute syntax
  typedef std::int32_t I8 __attribute__((vector_size(32)));  // NOLINT(modernize-use-using): attribute syntax
  const float t = top[0];
  const F8 sc8{scale, scale, scale, scale, scale, scale, scale, scale}, zero8{}, top8{t, t, t, t, t, t, t, t};
  if (has_avx2()) {
    for (; i + 8 <= n; i += 8) {
      const float* const axis[3] = {lx + i, ly + i, lz + i};
      I8 h{};
      for (int a = 0; a < 3; ++a) {  // h = (a m + b) m + c, as below (no 32-byte return: the SSE2 ABI)
        F8 v;
        std::memcpy(&v, axis[a], sizeof v);
        v = v * sc8;
        v = v > zero8 ? v : zero8;
        v = v < top8 ? v : top8;
        h = a == 0 ? __builtin_convertvector(v, I8) : h * mi + __builtin_convertvector(v, I8);
      }
      std::memcpy(slots + i, &h, sizeof h);
    }
  }
#endif
  for (; i + 4 <= n; i += 4) {
    const I4 h = (index(lx + i) * mi + index(ly + i)) * mi + index(lz + i);
    std::memcpy(slots + i, &h, sizeof h);
  }
  for (; i < n; ++i) slots[i] = (sub_axis(lx[i], scale, m) * m + sub_axis(ly[i], scale, m)) * m + sub_axis(lz[i], scale, m);
}

// Each point to its sub-cube. While m^3 sub-cubes fit the table, a sub-cube's slot is its index
// (a m + b) m + c: no hashing, no probing; finer grids hash the packed key.
std::uint32_t SubCubeReducer::assign(std::uint32_t n, const SubGrid& g) noexcept {
  if (++stamp_ == 0) {  // stamps wrapped: clear once every 2^32 passes
    for (std::uint32_t i = 0; i <= mask_; ++i) subs_[i].stamp = 0;
    stamp_ = 1;
  }
  const std::uint32_t stamp = stamp_;
  const float scale = 1.0f / g.side_mm;
  const std::uint32_t m = g.divisions;
  const float* lx = local_;
  const float* ly = local_ + cap_;
  const float* lz = local_ + 2 * std::size_t{cap_};
  std::uint32_t used = 0;
  const bool direct = std::uint64_t{m} * m * m <= std::uint64_t{mask_} + 1;
  if (direct && kVectorUnit) {
    // The indices first, four points at a time (no stores to the table in between), then the
    // table: a sub-cube opens where its first point lands.
    // A direct sub-cube needs no key: its slot is its index, and reduce() takes a box centre
    // from the point's own indices (the same for every point of the sub-cube).
    direct_slots(n, scale, m);
    // A sub-cube opens as SubCube{0, 0, 0, 0, max, 0, stamp, kNoKey}: its two halves as two
    // vector stores (the compiler stores the eight fields one by one).
    typedef std::uint32_t U4 __attribute__((vector_size(16)));  // NOLINT(modernize-use-using): attribute syntax
    static_assert(sizeof(SubCube) == 2 * sizeof(U4) && offsetof(SubCube, best) == sizeof(U4));
    const U4 sums{0, 0, 0, 0};
    const U4 rest{std::bit_cast<std::uint32_t>(std::numeric_limits<float>::max()), 0, stamp, kNoKey};
    SubCube* const subs = subs_;  // in registers: the stores could alias this
    const std::uint32_t* const slots = point_slot_;
    for (std::uint32_t i = 0; i < n; ++i) {
      SubCube& s = subs[slots[i]];
      if (s.stamp != stamp) {
        std::memcpy(static_cast<void*>(&s), &sums, sizeof sums);
        std::memcpy(reinterpret_cast<unsigned char*>(&s) + sizeof sums, &rest, sizeof rest);
        ++used;
      }
    }
  } else {
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint32_t a = sub_axis(lx[i], scale, m), b = sub_axis(ly[i], scale, m), c = sub_axis(lz[i], scale, m);
      const std::uint32_t key = (a << 20) | (b << 10) | c;
      if (direct) {
        const std::uint32_t h = (a * m + b) * m + c;
        SubCube& s = subs_[h];
        if (s.stamp != stamp) {
          s = SubCube{0, 0, 0, 0, std::numeric_limits<float>::max(), 0, stamp, key};
          ++used;
        }
        point_slot_[i] = h;
      } else {
        point_slot_[i] = slot(key, stamp, &used);
      }
    }
  }
  assigned_n_ = n;
  assigned_keyed_ = !(direct && kVectorUnit);
  assigned_side_ = g.side_mm;
  assigned_m_ = m;
  assigned_used_ = used;
  assigned_ = true;
  return used;
}

SubGrid SubCubeReducer::choose(const Point* in, std::uint32_t n, const double corner[3], float cell_mm, float r) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) return choose_avx2(in, n, corner, cell_mm, r);
#endif
  return choose_steps(in, n, corner, cell_mm, r);
}

std::uint32_t SubCubeReducer::reduce(const Point* in, std::uint32_t n, const SubGrid& g, SubPick pick, Point* out) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) return reduce_avx2(in, n, g, pick, out);
#endif
  return reduce_steps(in, n, g, pick, out);
}

#if SEAMSTREAM_AVX2_KERNELS
// The same steps, everything they call inlined (flatten), built for AVX2: the same operations in
// the same order, so the same sub-cubes and points; the VEX forms drop register copies.
[[gnu::target("avx2"), gnu::flatten]] SubGrid SubCubeReducer::choose_avx2(const Point* in, std::uint32_t n, const double corner[3],
                                                                          float cell_mm, float r) noexcept {
  return choose_steps(in, n, corner, cell_mm, r);
}
[[gnu::target("avx2"), gnu::flatten]] std::uint32_t SubCubeReducer::reduce_avx2(const Point* in, std::uint32_t n, const SubGrid& g,
                                                                                SubPick pick, Point* out) noexcept {
  return reduce_steps(in, n, g, pick, out);
}
#endif

SubGrid SubCubeReducer::choose_steps(const Point* in, std::uint32_t n, const double corner[3], float cell_mm, float r) noexcept {
  const float want = std::clamp(r, 0.0f, 1.0f) * static_cast<float>(n);
  if (want <= 1.0f) return grid_of_divisions(corner, cell_mm, 1);
  localise(in, n, corner);
  float mf = std::clamp(static_cast<float>(round_count(std::sqrt(want))), 1.0f, static_cast<float>(kMaxDivisions));
  std::uint32_t best_m = 1;
  float best_err = std::numeric_limits<float>::max();
  std::uint32_t tried[5] = {0, 0, 0, 0, 0};
  for (int step = 0; step < 5; ++step) {
    const auto m = static_cast<std::uint32_t>(mf);
    bool seen = false;
    for (int k = 0; k < step; ++k) seen = seen || tried[k] == m;
    if (seen) break;
    tried[step] = m;
    const std::uint32_t occ = assign(n, grid_of_divisions(corner, cell_mm, m));
    const float err = std::fabs(static_cast<float>(occ) - want);
    if (err < best_err) {
      best_err = err;
      best_m = m;
    }
    if (err <= 0.05f * want) break;
    float next = mf * std::sqrt(want / static_cast<float>(occ));
    if (std::fabs(next - mf) < 1.0f) next = static_cast<float>(occ) < want ? mf + 1.0f : mf - 1.0f;
    mf = std::clamp(static_cast<float>(round_count(next)), 1.0f, static_cast<float>(kMaxDivisions));
  }
  return grid_of_divisions(corner, cell_mm, best_m);
}

std::uint32_t SubCubeReducer::reduce_steps(const Point* in, std::uint32_t n, const SubGrid& g, SubPick pick, Point* out) noexcept {
  // choose() left this cell's coordinates and, for the grid it returned, its assignment.
  if (local_in_ != in || local_n_ != n) {
    localise(in, n, g.corner);
    assigned_ = false;
  }
  const bool fresh = assigned_ && assigned_n_ == n && assigned_side_ == g.side_mm && assigned_m_ == g.divisions;
  const std::uint32_t used = fresh ? assigned_used_ : assign(n, g);
  const float* lx = local_;
  const float* ly = local_ + cap_;
  const float* lz = local_ + 2 * std::size_t{cap_};
  local_in_ = nullptr;  // the caller reuses its buffer for the next cell
  assigned_ = false;
  if (pick == SubPick::kGravity && used == n) {
    // Every point alone in its sub-cube: each is its own mean, and every point is kept, in order.
    std::memcpy(out, in, sizeof(Point) * n);
    return n;
  }
  SubCube* const subs = subs_;  // in registers: the stores to the sub-cubes could alias this
  const std::uint32_t* const slots = point_slot_;
  // The nearest point to each sub-cube's centre (cx, cy, cz), in input order, the first at a tie.
  const auto nearest = [lx, ly, lz](SubCube& s, std::uint32_t i, float cx, float cy, float cz) {
    const float dx = lx[i] - cx, dy = ly[i] - cy, dz = lz[i] - cz;
    const float d = dx * dx + dy * dy + dz * dz;
    if (d < s.best) {
      s.best = d;
      s.best_i = i;
    }
  };
  if (pick == SubPick::kGravity) {
    for (std::uint32_t i = 0; i < n; ++i) {
      SubCube& s = subs[slots[i]];
      s.sx += lx[i];
      s.sy += ly[i];
      s.sz += lz[i];
      ++s.count;
    }
    for (std::uint32_t i = 0; i < n; ++i) {
      SubCube& s = subs[slots[i]];
      if (s.count == 1) {  // alone: its own mean (the sums are its coordinates, d = 0)
        s.best_i = i;
        continue;
      }
      // The mean once per sub-cube, at its first point: the sums become the mean and the count
      // 0 (no visited sub-cube has 0 points).
      if (s.count != 0) {
        const float inv = 1.0f / static_cast<float>(s.count);
        s.sx *= inv;
        s.sy *= inv;
        s.sz *= inv;
        s.count = 0;
      }
      nearest(s, i, s.sx, s.sy, s.sz);
    }
  } else {
    const bool keyed = assigned_keyed_;
    const float scale = 1.0f / g.side_mm;
    for (std::uint32_t i = 0; i < n; ++i) {
      SubCube& s = subs[slots[i]];
      // The centre once per sub-cube, at its first point (the sums, unused here, hold it).
      if (s.count == 0) {
        const std::uint32_t m = g.divisions;
        const std::uint32_t a = keyed ? s.key >> 20 : sub_axis(lx[i], scale, m);
        const std::uint32_t b = keyed ? (s.key >> 10) & 1023u : sub_axis(ly[i], scale, m);
        const std::uint32_t c = keyed ? s.key & 1023u : sub_axis(lz[i], scale, m);
        s.sx = box_centre(a, g.side_mm, g.cell_mm);
        s.sy = box_centre(b, g.side_mm, g.cell_mm);
        s.sz = box_centre(c, g.side_mm, g.cell_mm);
        s.count = 1;
      }
      nearest(s, i, s.sx, s.sy, s.sz);
    }
  }
  // Emit in input order: a point is kept when it is its sub-cube's best.
  Point* o = out;
  const Point* const full = out + used;  // every occupied sub-cube's point kept: the rest keep none
  const Point* p = in;  // in + i
  for (std::uint32_t i = 0; i < n && o != full; ++i, ++p) {
    if (subs[slots[i]].best_i == i) *o++ = *p;
  }
  return static_cast<std::uint32_t>(o - out);
}

}  // namespace seamstream::reduce
