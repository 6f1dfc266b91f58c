// The cell window. See cell_window.hpp.
#include "seamstream/window/cell_window.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "seamstream/core/hash.hpp"
#include "seamstream/core/lanes.hpp"
#include "seamstream/window/octree.hpp"

namespace seamstream::window {

namespace {

// Config::flat_stream's thinning built (CMake SEAMSTREAM_FLAT_STREAM): without it no hint table is
// laid out (Simplifier refuses the option) and the thinning loops are not compiled.
#ifndef SEAMSTREAM_FLAT_STREAM
#define SEAMSTREAM_FLAT_STREAM 1
#endif
constexpr bool kThinBuilt = SEAMSTREAM_FLAT_STREAM != 0;

// A thinned cell's phase step at each entry (a new scanline, mostly): 1 / golden ratio of kThinOne.
constexpr std::uint32_t kGoldenStep = 40503u;

template <unsigned T>
inline float coord(const Point& p) {
  if constexpr (T == 0) return p.x_mm;
  else if constexpr (T == 1) return p.y_mm;
  else return p.z_mm;
}

// One chunk's points, 16 bytes at a time through vector registers. Unrolled by hand: a loop would
// be turned back into a memcpy call.
inline void copy_chunk(Point* dst, const Point* src) noexcept {
  constexpr std::size_t kBytes = sizeof(Point) * kChunkPoints;
  static_assert(kBytes % 64 == 0, "a chunk is a whole number of 64-byte blocks");
  auto* d = reinterpret_cast<unsigned char*>(dst);
  const auto* s = reinterpret_cast<const unsigned char*>(src);
  for (std::size_t o = 0; o < kBytes; o += 64) {
    F4 a, b, c, e;
    std::memcpy(&a, s + o, 16);
    std::memcpy(&b, s + o + 16, 16);
    std::memcpy(&c, s + o + 32, 16);
    std::memcpy(&e, s + o + 48, 16);
    std::memcpy(d + o, &a, 16);
    std::memcpy(d + o + 16, &b, 16);
    std::memcpy(d + o + 32, &c, 16);
    std::memcpy(d + o + 48, &e, 16);
  }
}

#if SEAMSTREAM_AVX2_KERNELS
// copy_chunk by 32-byte moves, inlined into the AVX2 build of release() (flatten).
[[gnu::always_inline]] inline void copy_chunk_wide(Point* dst, const Point* src) noexcept {
  typedef float F8 __attribute__((vector_size(32)));  // NOLINT(modernize-use-using): attribute syntax
  constexpr std::size_t kBytes = sizeof(Point) * kChunkPoints;
  static_assert(kBytes % 64 == 0, "a chunk is a whole number of 64-byte blocks");
  auto* d = reinterpret_cast<unsigned char*>(dst);
  const auto* s = reinterpret_cast<const unsigned char*>(src);
  for (std::size_t o = 0; o < kBytes; o += 64) {
    F8 a, b;
    std::memcpy(&a, s + o, 32);
    std::memcpy(&b, s + o + 32, 32);
    std::memcpy(d + o, &a, 32);
    std::memcpy(d + o + 32, &b, 32);
  }
}
#endif

}  // namespace

void CellWindow::layout(ArenaLayout& a, const WindowBudget& b) noexcept {
  bud_ = b;
  const std::uint32_t slots = open_slots_for(b.live_cells);
  hash_mask_ = slots - 1;
  n_chunks_ = (b.window_points + kChunkPoints - 1) / kChunkPoints;
  age_cap_ = b.ages ? 2u * b.live_cells : 0u;
  hash_ = a.take<std::uint32_t>(slots);
  cells_ = a.take<Cell>(b.live_cells);
  chunks_ = a.take<Chunk>(n_chunks_);
  chunk_tab_ = a.take<std::uint32_t>((b.points_per_cell + kChunkPoints - 1) / kChunkPoints);
  slab_head_ = a.take<std::uint32_t>(b.travel_slabs);
  slab_tail_ = a.take<std::uint32_t>(b.travel_slabs);
  ages_.reset(a.take<AgeEntry>(age_cap_), age_cap_);
  hint_mask_ = b.hint_slots != 0 ? b.hint_slots - 1u : 0u;
  hints_ = b.hint_slots != 0 ? a.take<Hint>(b.hint_slots) : nullptr;
}

void CellWindow::init(std::uint64_t seed) noexcept {
  rng_ = Rng(seed ^ 0xC3115EEDull);
  std::fill(hash_, hash_ + hash_mask_ + 1, kNone);
  for (std::uint32_t i = 0; i < bud_.live_cells; ++i) {
    cells_[i] = Cell{};
    cells_[i].next = (i + 1 < bud_.live_cells) ? i + 1 : kNone;
    cells_[i].prev = kNone;
  }
  free_cell_ = 0;
  for (std::uint32_t i = 0; i < n_chunks_; ++i) chunks_[i].next = (i + 1 < n_chunks_) ? i + 1 : kNone;
  free_chunk_ = 0;
  std::fill(slab_head_, slab_head_ + bud_.travel_slabs, kNone);
  std::fill(slab_tail_, slab_tail_ + bud_.travel_slabs, kNone);
  if (hints_ != nullptr) std::fill(hints_, hints_ + hint_mask_ + 1, Hint{std::numeric_limits<std::int64_t>::min(), 0, 0, 0, 0, 0, 0, 0, 0.0f});
}

// -- Geometry -------------------------------------------------------------------------------------

void CellWindow::set_cell(float d0, unsigned travel_axis) noexcept {
  d0_ = d0;
  inv_d0_ = 1.0f / d0;
  inv_d0d_ = 1.0 / static_cast<double>(d0);
  ax_t_ = travel_axis;
  ax_b_ = (travel_axis + 1u) % 3u;
  ax_c_ = (travel_axis + 2u) % 3u;
  if (ax_b_ > ax_c_) std::swap(ax_b_, ax_c_);
}

void CellWindow::set_cross_volume(const double lo[2], const double hi[2]) noexcept {
  for (int a = 0; a < 2; ++a) {
    cross_lo_[a] = lo[a];
    // Scaled by the same reciprocal as the points (place_loop), so a point at max scales to the
    // span exactly and is outside, and rounding (monotone) keeps every point below max inside.
    const double span = std::min((hi[a] - lo[a]) * inv_d0d_, static_cast<double>(octree::kAxisMask) + 1.0);
    cross_span_[a] = span > 0.0 ? span : 0.0;
    cross_cells_[a] = static_cast<std::int64_t>(std::ceil(cross_span_[a]));
  }
  volume_ready_ = true;
}

std::int64_t CellWindow::travel_index(float v) const noexcept {
  return std::clamp(octree::cell_index(v, 0.0f, inv_d0_), -kTravelLimit, kTravelLimit);
}

void CellWindow::corner(const Cell& c, double o[3]) const noexcept {
  const double d = static_cast<double>(d0_);
  o[ax_t_] = static_cast<double>(c.ti) * d;
  o[ax_b_] = cross_lo_[0] + static_cast<double>(c.cj) * d;
  o[ax_c_] = cross_lo_[1] + static_cast<double>(c.ck) * d;
}

// -- Front ----------------------------------------------------------------------------------------

bool CellWindow::advance_front(std::int64_t ti, std::int64_t margin) noexcept {
  if (!front_init_) {
    front_init_ = true;
    front_ = ti;
    base_ = closed_ = ti - margin - 1;
    cache_ = kNone;
  } else if (ti > front_) {
    front_ = ti;
  }
  // Every term is within +-(kTravelLimit + margin + 1): no overflow.
  return front_ - margin - base_ > static_cast<std::int64_t>(bud_.travel_slabs / 2);
}

void CellWindow::rebase(std::int64_t ti) noexcept {
  base_ = closed_ = ti;
  cache_ = kNone;
}

void CellWindow::set_closed(std::int64_t t) noexcept {
  closed_ = t;
  if (cache_ != kNone && cells_[cache_].ti < t) cache_ = kNone;  // its slab is now late
}

void CellWindow::reset_front() noexcept {
  front_init_ = false;
  cache_ = kNone;
}

// -- Cell table -----------------------------------------------------------------------------------

#if SEAMSTREAM_AVX2_KERNELS
namespace {
// octree::encode by three bit deposits (BMI2, which every AVX2 CPU but a few early VIA ones has;
// checked on its own): the same code at a tenth of the shifts and masks.
[[gnu::target("bmi2")]] std::uint64_t encode_bmi2(std::uint32_t i, std::uint32_t j, std::uint32_t k) noexcept {
  constexpr std::uint64_t kEvery3 = 0x1249249249249249ull;  // bits 0, 3, ..., 60: one axis's 21
  return __builtin_ia32_pdep_di(i & octree::kAxisMask, kEvery3) | __builtin_ia32_pdep_di(j & octree::kAxisMask, kEvery3 << 1) |
         __builtin_ia32_pdep_di(k & octree::kAxisMask, kEvery3 << 2);
}
bool has_bmi2() noexcept {
  static const bool yes = __builtin_cpu_supports("bmi2") != 0;
  return yes;
}
}  // namespace
#endif

std::uint64_t CellWindow::code(const Cell& c) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_bmi2()) {
    return encode_bmi2(static_cast<std::uint32_t>(static_cast<std::uint64_t>(c.ti)), static_cast<std::uint32_t>(c.cj),
                       static_cast<std::uint32_t>(c.ck)) |
           (c.key & octree::kFeatureBit);
  }
#endif
  return octree::encode(static_cast<std::uint32_t>(static_cast<std::uint64_t>(c.ti)), static_cast<std::uint32_t>(c.cj),
                        static_cast<std::uint32_t>(c.ck)) |
         (c.key & octree::kFeatureBit);
}

std::uint32_t CellWindow::hash_slot(std::uint64_t key) const noexcept {
  return static_cast<std::uint32_t>(mix64(key)) & hash_mask_;
}

std::uint32_t CellWindow::hint_slot(std::int32_t cj, std::int32_t ck) const noexcept {
  return static_cast<std::uint32_t>(mix64(cell_key(0, cj, ck))) & hint_mask_;
}

void CellWindow::set_hint(std::int64_t ti, std::int32_t cj, std::int32_t ck, std::uint32_t q, std::uint32_t q_fit) noexcept {
  if (!kThinBuilt || hints_ == nullptr) return;
  Hint& h = hints_[hint_slot(cj, ck)];
  const auto share = [](std::uint32_t v) { return static_cast<std::uint16_t>(v >= kThinOne ? 0u : v); };
  if (h.cj != cj || h.ck != ck || h.ti == std::numeric_limits<std::int64_t>::min()) {
    h = Hint{ti, cj, ck, 0, 0, 0, 0, 0, 0.0f};
  }
  h.ti = ti;
  h.q = share(q);
  h.q_fit = share(q_fit);
}

Hint* CellWindow::hint_at(std::int32_t cj, std::int32_t ck) noexcept {
  if (!kThinBuilt || hints_ == nullptr) return nullptr;
  Hint& h = hints_[hint_slot(cj, ck)];
  return h.cj == cj && h.ck == ck && h.ti != std::numeric_limits<std::int64_t>::min() ? &h : nullptr;
}

std::uint32_t CellWindow::lookup(std::uint64_t key) const noexcept {
  for (std::uint32_t s = hash_slot(key);; s = (s + 1) & hash_mask_) {
    const std::uint32_t id = hash_[s];
    if (id == kNone) return kNone;
    if (cells_[id].key == key) return id;
  }
}

void CellWindow::hash_insert(std::uint32_t id) noexcept {
  std::uint32_t s = hash_slot(cells_[id].key);
  while (hash_[s] != kNone) s = (s + 1) & hash_mask_;
  hash_[s] = id;
}

// Backward-shift deletion keeps linear probing tombstone-free.
void CellWindow::hash_erase(std::uint64_t key) noexcept {
  std::uint32_t s = hash_slot(key);
  while (hash_[s] != kNone && cells_[hash_[s]].key != key) s = (s + 1) & hash_mask_;
  if (hash_[s] == kNone) return;
  std::uint32_t hole = s;
  for (std::uint32_t j = (hole + 1) & hash_mask_; hash_[j] != kNone; j = (j + 1) & hash_mask_) {
    const std::uint32_t home = hash_slot(cells_[hash_[j]].key);
    // Move j into the hole unless its home lies cyclically in (hole, j].
    const bool stays = (hole <= j) ? (home > hole && home <= j) : (home > hole || home <= j);
    if (!stays) {
      hash_[hole] = hash_[j];
      hole = j;
    }
  }
  hash_[hole] = kNone;
}

std::uint32_t CellWindow::create(std::uint64_t key, std::int64_t ti, std::int32_t cj, std::int32_t ck,
                                 std::uint64_t born) noexcept {
  if (free_cell_ == kNone || free_chunk_ == kNone) return kNone;
  const std::uint32_t id = free_cell_;
  Cell& c = cells_[id];
  free_cell_ = c.next;
  const std::uint32_t k = free_chunk_;
  free_chunk_ = chunks_[k].next;
  chunks_[k].next = kNone;
  c.key = key;
  c.ti = ti;
  c.cj = cj;
  c.ck = ck;
  c.born = born;
  c.head = c.tail = k;
  c.count = c.seen = 0;
  c.marks = CellMarks{};
  set_box(c);
  c.succ = kNone;
  c.thin_q = 0;
  c.thin_acc = 0;
  c.thin_fit = 0;
  if (kThinBuilt && hints_ != nullptr) {
    // The hint of the cell of the same cross indices finished last, when it lies a few slabs behind
    // (a stale one, from before a front jump or of another pass, is ignored).
    Hint& h = hints_[hint_slot(cj, ck)];
    if (h.cj == cj && h.ck == ck && h.ti < ti && ti - h.ti <= kHintReach && (key & octree::kFeatureBit) == 0 && h.q != 0) {
      // Every kFitEvery-th thinned cell of the column stores enough for the full fit, the others
      // the share the screen needs.
      const bool fit = h.run + 1u >= kFitEvery;
      h.run = fit ? std::uint8_t{0} : static_cast<std::uint8_t>(h.run + 1u);
      const std::uint32_t q = fit ? h.q_fit : h.q;
      c.thin_fit = fit ? 1 : 0;
      // The phase makes the first point stored (load_box steps it by kGoldenStep, put() adds q before
      // the test): a cell that received points keeps one (Config::cell_floor), however few it gets.
      if (q != 0) {
        c.thin_q = q;
        c.thin_acc = (2u * kThinOne - q - kGoldenStep) & (kThinOne - 1u);
      }
    }
  }
  // Append at the slab's tail, so a walk over the slab sees late-born cells.
  std::uint32_t& t = slab_tail_[slot(ti)];
  c.prev = t;
  c.next = kNone;
  if (t != kNone) cells_[t].next = id;
  else slab_head_[slot(ti)] = id;
  t = id;
  hash_insert(id);
  ++live_;
  peak_live_ = std::max(peak_live_, live_);
  if (age_cap_ != 0) push_age(id);
  return id;
}

CellPoints CellWindow::points(std::uint32_t id) noexcept {
  const Cell& c = cells_[id];
  std::uint32_t n = 0;
  for (std::uint32_t k = c.head; k != kNone && n * kChunkPoints < c.count; k = chunks_[k].next) chunk_tab_[n++] = k;
  return CellPoints(chunks_, chunk_tab_, c.count);
}

std::uint32_t CellWindow::release(std::uint32_t id, Point* dst) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) return release_avx2(id, dst);
#endif
  return release_steps<false>(id, dst);
}

#if SEAMSTREAM_AVX2_KERNELS
[[gnu::target("avx2"), gnu::flatten]] std::uint32_t CellWindow::release_avx2(std::uint32_t id, Point* dst) noexcept {
  return release_steps<true>(id, dst);
}
#endif

template <bool Wide>
std::uint32_t CellWindow::release_steps(std::uint32_t id, Point* dst) noexcept {
  Cell& c = cells_[id];
  // Slab list.
  if (c.prev != kNone) cells_[c.prev].next = c.next;
  else slab_head_[slot(c.ti)] = c.next;
  if (c.next != kNone) cells_[c.next].prev = c.prev;
  else slab_tail_[slot(c.ti)] = c.prev;
  hash_erase(c.key);
  if (cache_ == id) cache_ = kNone;
  // Points out, chunks back to the pool. The pool's head, the chunk table and the count in locals:
  // the points' stores may alias the members, which were reloaded (and free_chunk_ stored) at
  // every chunk.
  Chunk* const chunks = chunks_;
  const std::uint32_t count = c.count;
  std::uint32_t n = 0;
  std::uint32_t free = free_chunk_;
  for (std::uint32_t k = c.head; k != kNone;) {
    const std::uint32_t take = std::min(kChunkPoints, count - n);
    // A full chunk goes by 16-byte moves: memcpy of a few hundred bytes compiles to rep movs,
    // whose start-up cost was most of release()'s time.
    if (kVectorUnit && take == kChunkPoints) {
#if SEAMSTREAM_AVX2_KERNELS
      if constexpr (Wide) copy_chunk_wide(dst + n, chunks[k].pts);
      else copy_chunk(dst + n, chunks[k].pts);
#else
      copy_chunk(dst + n, chunks[k].pts);
#endif
    } else {
      std::memcpy(dst + n, chunks[k].pts, sizeof(Point) * take);
    }
    n += take;
    const std::uint32_t nx = chunks[k].next;
    chunks[k].next = free;
    free = k;
    k = nx;
  }
  free_chunk_ = free;
  live_points_ -= n;
  ++c.gen;
  // An empty box: a cell that still names this one its successor never places a point here.
  c.lo[0] = 1.0f;
  c.hi[0] = 0.0f;
  c.succ = kNone;
  c.prev = kNone;
  c.next = free_cell_;
  free_cell_ = id;
  --live_;
  return n;
}

// -- Age FIFO -------------------------------------------------------------------------------------

// Entries of released cells stay until they reach the head; when the FIFO is full they are
// squeezed out (at most live_cells entries are alive, so at least half the capacity frees up).
void CellWindow::push_age(std::uint32_t id) noexcept {
  if (ages_.full()) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < ages_.size(); ++i) {
      const AgeEntry e = ages_.at(i);
      if (cells_[e.id].gen == e.gen && e.id != id) ages_.at(kept++) = e;
    }
    ages_.truncate(kept);
  }
  (void)ages_.push(AgeEntry{id, cells_[id].gen});  // room: at most live_cells of 2 * live_cells entries are alive
}

std::uint32_t CellWindow::pop_aged(std::uint64_t born_before) noexcept {
  for (const AgeEntry* head = ages_.peek(); head != nullptr; head = ages_.peek()) {
    const AgeEntry e = *head;
    const bool alive = cells_[e.id].gen == e.gen;
    if (alive && cells_[e.id].born >= born_before) return kNone;
    (void)ages_.pop();
    if (alive) return e.id;
  }
  return kNone;
}

// -- Placing points -------------------------------------------------------------------------------

PlaceResult CellWindow::place(const Point* pts, std::size_t n, std::uint64_t points_in, PlaceCounters& k) noexcept {
  switch (ax_t_) {
    case 0: return place_axis<0>(pts, n, points_in, k);
    case 1: return place_axis<1>(pts, n, points_in, k);
    default: return place_axis<2>(pts, n, points_in, k);
  }
}

// Reservoir sampling inside a full cell keeps the stored set a uniform sample of all received.
[[gnu::always_inline]] inline bool CellWindow::append(const Point& p, PlaceCounters& k) noexcept {
  Cell& c = cells_[cache_];
  if (c.count < bud_.points_per_cell) {
    if (c.count != 0 && c.count % kChunkPoints == 0) {
      const std::uint32_t nk = free_chunk_;
      if (nk == kNone) return false;
      free_chunk_ = chunks_[nk].next;
      chunks_[nk].next = kNone;
      chunks_[c.tail].next = nk;
      c.tail = nk;
    }
    ++c.seen;
    chunks_[c.tail].pts[c.count % kChunkPoints] = p;
    ++c.count;
    return true;
  }
  squeeze(p, k);
  return true;
}

void CellWindow::squeeze(const Point& p, PlaceCounters& k) noexcept {
  Cell& c = cells_[cache_];
  ++c.seen;
  ++k.subsampled;
  const std::uint32_t r = rng_.below(c.seen);
  if (r < c.count) {
    std::uint32_t ch = c.head;
    for (std::uint32_t skip = r / kChunkPoints; skip != 0; --skip) ch = chunks_[ch].next;
    chunks_[ch].pts[r % kChunkPoints] = p;
  }
}

void CellWindow::set_feature_cells(bool on) noexcept {
  const std::uint64_t bit = on ? octree::kFeatureBit : 0;
  if (bit != code_bit_) cache_ = kNone;  // the cached box is a cell of the other kind
  code_bit_ = bit;
}

// The box place_loop compares, in the order (travel, first cross, second cross); the cross sides
// stop at the volume's end, so a box test never takes a point outside it.
void CellWindow::set_box(Cell& c) const noexcept {
  const double d = static_cast<double>(d0_);
  const double lb = cross_lo_[0] + static_cast<double>(c.cj) * d, lc = cross_lo_[1] + static_cast<double>(c.ck) * d;
  c.lo[0] = static_cast<float>(static_cast<double>(c.ti) * d);
  c.hi[0] = static_cast<float>(static_cast<double>(c.ti + 1) * d);
  c.lo[1] = static_cast<float>(lb);
  c.hi[1] = static_cast<float>(std::min(lb + d, cross_lo_[0] + cross_span_[0] * d));
  c.lo[2] = static_cast<float>(lc);
  c.hi[2] = static_cast<float>(std::min(lc + d, cross_lo_[1] + cross_span_[1] * d));
}

bool CellWindow::open_cell(std::int64_t ti, std::int32_t cj, std::int32_t ck, std::uint64_t born,
                           std::uint32_t from) noexcept {
  const std::uint64_t key = cell_key(ti, cj, ck) | code_bit_;
  std::uint32_t id = lookup(key);
  if (id == kNone) id = create(key, ti, cj, ck, born);
  if (id == kNone) return false;
  if (from != kNone && from != id) cells_[from].succ = id;
  cache_ = id;
  return true;
}

// The per-point hot loop, specialised on the travel axis. Indices are computed in double relative
// to the window's origin, range-checked in floating point before any conversion (so no undefined
// float-to-int conversion), then truncated: every value is >= 0 there, so truncation is floor.
template <unsigned T>
PlaceResult CellWindow::place_axis(const Point* pts, std::size_t n, std::uint64_t points_in, PlaceCounters& k) noexcept {
  // Stored points are added to live_points_ once at the end (every placed point is stored,
  // subsampled, thinned or rejected).
  const std::uint64_t rejected0 = k.nonfinite + k.outside + k.late, sub0 = k.subsampled + k.thinned;
  PlaceResult r{};
  const bool thin = kThinBuilt && hints_ != nullptr;
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) {
    r = thin ? place_loop_avx2<T, kThinBuilt>(pts, n, points_in, k) : place_loop_avx2<T, false>(pts, n, points_in, k);
  } else
#endif
  {
    r = thin ? place_loop<T, kThinBuilt>(pts, n, points_in, k) : place_loop<T, false>(pts, n, points_in, k);
  }
  const std::uint64_t stored = r.done - (k.nonfinite + k.outside + k.late - rejected0) - (k.subsampled + k.thinned - sub0);
  live_points_ += stored;
  return r;
}

// place_loop's state of a run of points into the cached cell. The cached cell's box is in
// members (locals once inlined: the point stores cannot make the compiler reload it); with no
// cached cell the box is empty (lo > hi) and every point takes the full path. A run is stored
// through a slot pointer and the cell's counts are written back when the run ends (kept in the
// Cell, each point's count update would wait on the previous point's store). [slot, slot_end) is
// what the current chunk takes before append() must link a new one (or the cell is full). Its
// members were lambdas in place_loop: built for speed they are forced inline (the loop's code as
// with the lambdas: plain inline members compile to another schedule), built for size (-Os, the
// M7 image) they are left to the compiler, which keeps the larger out of line as it did the lambdas.
#if defined(__OPTIMIZE_SIZE__)
#define SS_PLACE_INLINE
#else
#define SS_PLACE_INLINE [[gnu::always_inline]]
#endif
// On x86-64 the box test of the fast path is two vector compares of the point's first 16 bytes (x,
// y, z, intensity) against the box in point-axis order (the intensity lane masked off): nine
// instructions (six in the AVX2 build) where the six scalar compares and their branches took
// fifteen, and the point stays in a register for its store. Elsewhere (NEON has no cheap lane mask; the Cortex-M7 no vector
// unit) the six scalar compares.
#if defined(__SSE2__)
#define SS_PLACE_VECTOR_BOX 1
#include <immintrin.h>
#else
#define SS_PLACE_VECTOR_BOX 0
#endif
#if SEAMSTREAM_AVX2_KERNELS
namespace {
// The AVX2 build's run test: the four points from p (80 bytes) as two 32-byte blocks, bytes 0-31
// (point 0's x, y, z, intensity and tag, point 1's x, y, z) and 40-71 (points 2 and 3 the same),
// against the box by point axis in lanes 0-2 and 5-7 (box4), by the compares of PlaceRun::in_box
// (v < lo as lo > v, not v < hi as not hi > v: NaN is out; the quiet forms, as the tag lanes may
// hold any bits). A lane of a (points 0, 1) or b (points 2, 3) is set where the point is out on
// that axis; lanes 3 and 4 are never read (the masks of xyz4 and lead_in4), so a point counted in
// is one in_box takes in. Inlined into place_loop_avx2 (flatten).
struct Out4 {
  __m256 a, b;
};
[[gnu::target("avx2")]] inline Out4 out_box4(const Point* p, __m256 lo, __m256 hi) noexcept {
  const __m256 a = _mm256_loadu_ps(&p[0].x_mm), b = _mm256_loadu_ps(&p[2].x_mm);
  static_assert(sizeof(Point) == 5 * sizeof(float) && offsetof(Point, x_mm) == 0, "a point is five floats, x first");
  return Out4{_mm256_or_ps(_mm256_cmp_ps(lo, a, _CMP_GT_OQ), _mm256_cmp_ps(hi, a, _CMP_NGT_UQ)),
              _mm256_or_ps(_mm256_cmp_ps(lo, b, _CMP_GT_OQ), _mm256_cmp_ps(hi, b, _CMP_NGT_UQ))};
}
// A box by point axis (x, y, z, lane 3 unused) in lanes 0-2 and 5-7, as out_box4 compares it.
[[gnu::target("avx2")]] inline __m256 box4(F4 v) noexcept {
  return _mm256_permutevar8x32_ps(_mm256_castps128_ps256(v), _mm256_setr_epi32(0, 1, 2, 3, 3, 0, 1, 2));
}
// Whether all four are in: no x, y or z lane of either register set (the sign bits of lanes 0-2, 5-7).
[[gnu::target("avx2")]] inline bool all_in4(Out4 o, __m256 xyz) noexcept { return _mm256_testz_ps(_mm256_or_ps(o.a, o.b), xyz) != 0; }
[[gnu::target("avx2")]] inline __m256 xyz4() noexcept { return _mm256_castsi256_ps(_mm256_setr_epi32(-1, -1, -1, 0, 0, -1, -1, -1)); }
// How many of the four are in, counted from the first (4: all): the first out lane's bit is in
// 0-2 (point 0), 5-7 (1), 8-10 (2) or 13-15 (3), a quarter of which is the point's index.
[[gnu::target("avx2")]] inline unsigned lead_in4(Out4 o) noexcept {
  const unsigned out = (static_cast<unsigned>(_mm256_movemask_ps(o.a)) | static_cast<unsigned>(_mm256_movemask_ps(o.b)) << 8) & 0xE7E7u;
  return static_cast<unsigned>(std::countr_zero(out | 1u << 16)) / 4u;
}
}  // namespace
#endif
template <unsigned T, bool Thin>
struct CellWindow::PlaceRun {
  CellWindow& w;
  PlaceCounters& k;
#if SS_PLACE_VECTOR_BOX
  F4 vlo = splat(1.0f), vhi = splat(0.0f);  // the box by point axis (x, y, z; lane 3 unused)
#else
  float lo0 = 1.0f, lo1 = 1.0f, lo2 = 1.0f, hi0 = 0.0f, hi1 = 0.0f, hi2 = 0.0f;
#endif
  // The cached cell (cells_[cache_]; nullptr while there is none), kept with the box by load_box:
  // the stores of a run's counts may alias cache_, so a cell reached through it was reloaded and
  // its address recomputed at every step.
  Cell* cur = nullptr;
  Point* run_begin = nullptr;
  Point* slot = nullptr;
  Point* slot_end = nullptr;
  // Thin only: the cached cell's thinning step and phase (Cell::thin_q, thin_acc), and the points
  // of the run not stored.
  std::uint32_t q = 0, acc = 0, skipped = 0;

  SS_PLACE_INLINE void load_box() noexcept {
    cur = &w.cells_[w.cache_];
    const Cell& c = *cur;
#if SS_PLACE_VECTOR_BOX
    vlo = box_lo(c);
    vhi = box_hi(c);
#else
    lo0 = c.lo[0], lo1 = c.lo[1], lo2 = c.lo[2];
    hi0 = c.hi[0], hi1 = c.hi[1], hi2 = c.hi[2];
#endif
    if constexpr (Thin) {
      q = c.thin_q;
      // Each entry into the cell (mostly a new scanline) moves the phase by the golden ratio, so a
      // line whose points in the cell are a multiple of 1 / q does not store the same columns as
      // the line before it.
      acc = (c.thin_acc + kGoldenStep) & (kThinOne - 1u);
    }
  }
  SS_PLACE_INLINE void end_run() noexcept {
    const auto run = static_cast<std::uint32_t>(slot - run_begin);
    if constexpr (Thin) {
      if (cur != nullptr) {
        Cell& c = *cur;
        c.count += run;
        c.seen += run + skipped;
        c.thin_acc = acc;
        k.thinned += skipped;
        skipped = 0;
      }
    } else if (run != 0) {
      Cell& c = *cur;
      c.count += run;
      c.seen += run;
    }
    run_begin = slot = slot_end = nullptr;
  }
  SS_PLACE_INLINE void begin_run() noexcept {
    const Cell& c = *cur;
    const std::uint32_t in_chunk = c.count % kChunkPoints;
    if (c.count >= w.bud_.points_per_cell || (in_chunk == 0 && c.count != 0)) return;  // append() links or squeezes
    run_begin = slot = &w.chunks_[c.tail].pts[in_chunk];
    slot_end = slot + std::min(kChunkPoints - in_chunk, w.bud_.points_per_cell - c.count);
  }
  // The end of a chunk's room: append() links a new chunk (or squeezes a full cell).
  SS_PLACE_INLINE bool store_slow(const Point& p) noexcept {
    end_run();
    if (!w.append(p, k)) return false;
    begin_run();
    return true;
  }
  // p into the cached cell: false when a chunk is needed and none is free. A thinned cell stores
  // q / kThinOne of its points, evenly along the run (the phase carries over), and counts the rest.
  // v: p's first 16 bytes already in a register (the vector box test's), stored from there.
  SS_PLACE_INLINE bool put(const Point& p, const F4* v = nullptr) noexcept {
    if constexpr (Thin) {
      if (q != 0) {
        acc += q;
        if (acc < kThinOne) {
          ++skipped;
          return true;
        }
        acc -= kThinOne;
      }
    }
    if (slot != slot_end) {
      if (v != nullptr) {
        std::memcpy(&slot->x_mm, v, sizeof(F4));
        slot->tag = p.tag;
        ++slot;
      } else {
        *slot++ = p;
      }
      return true;
    }
    return store_slow(p);
  }
#if SS_PLACE_VECTOR_BOX
  // A cell's box by point axis (Cell::lo and hi are by travel, first cross, second cross), lane 3
  // whatever follows (never compared). Along x the box is in memory as the point's lanes are: one
  // 16-byte load each (the 4 bytes past lo and hi are Cell fields).
  static_assert(offsetof(Cell, hi) == offsetof(Cell, lo) + 3 * sizeof(float) && offsetof(Cell, hi) + sizeof(F4) <= sizeof(Cell));
  SS_PLACE_INLINE static F4 box_lo(const Cell& c) noexcept {
    if constexpr (T == 0) return load4(&c.lo[0]);
    else if constexpr (T == 1) return F4{c.lo[1], c.lo[0], c.lo[2], 0.0f};
    else return F4{c.lo[1], c.lo[2], c.lo[0], 0.0f};
  }
  SS_PLACE_INLINE static F4 box_hi(const Cell& c) noexcept {
    if constexpr (T == 0) return load4(&c.hi[0]);
    else if constexpr (T == 1) return F4{c.hi[1], c.hi[0], c.hi[2], 0.0f};
    else return F4{c.hi[1], c.hi[2], c.hi[0], 0.0f};
  }
  // v (a point's x, y, z, intensity) lies in [lo, hi) in x, y and z (false for NaN, as the scalar
  // compares): no lane of x, y, z below lo or not below hi. cmpltps and cmpnltps by name:
  // ~(v < hi) in vector syntax compiles to a compare and two bitwise steps. The SSE intrinsics of
  // <immintrin.h>, which GCC and Clang both have (the GCC-only __builtin_ia32_* forms broke Clang).
  SS_PLACE_INLINE static bool in_box(F4 v, F4 lo, F4 hi) noexcept {
    const __m128 out = _mm_or_ps(_mm_cmplt_ps(v, lo), _mm_cmpnlt_ps(v, hi));
    return (_mm_movemask_ps(out) & 7) == 0;
  }
  SS_PLACE_INLINE static F4 load4(const float* f) noexcept { return _mm_loadu_ps(f); }
  // v (a point's x, y, z, intensity) lies in the box in x, y and z (false for NaN, as the scalar
  // compares): no lane of x, y, z below lo or not below hi.
  SS_PLACE_INLINE bool in_box(F4 v) const noexcept { return in_box(v, vlo, vhi); }
#else
  SS_PLACE_INLINE bool in_box(const Point& p) const noexcept {
    const float pt = coord<T>(p), pb = coord<T == 0 ? 1 : 0>(p), pc = coord<T == 2 ? 1 : 2>(p);
    return pt >= lo0 && pt < hi0 && pb >= lo1 && pb < hi1 && pc >= lo2 && pc < hi2;
  }
#endif
#if SEAMSTREAM_AVX2_KERNELS
  // The AVX2 build's fast path (place_loop<T, Thin, true>): from `at`, while four points remain,
  // the leading points in the box go into the run four at a time, as far as the chunk's room
  // takes them, a full chunk followed by a new one (next_chunk). Returns the first point not
  // stored (out of the box, past the room, or one of the last three), which the point-by-point
  // path takes; `out` is set when that point is known to be out of the box. Every point stored
  // here is one in_box takes in and put() stores in the same slot, so the cells and their points
  // are the same.
  [[gnu::target("avx2")]] const Point* run4(const Point* at, const Point* end, bool& out) noexcept {
    out = false;
    if (end - at < 4) return at;
    Point* s = slot;
    const __m256 lo = box4(vlo), hi = box4(vhi), xyz = xyz4();
    for (;;) {
      const Out4 o = out_box4(at, lo, hi);
      const bool wide_room = slot_end - s >= 4;
      if (wide_room && all_in4(o, xyz)) {
        copy4(s, at);
        s += 4;
        at += 4;
        if (end - at < 4) break;
        continue;
      }
      const unsigned in = lead_in4(o);
      if (wide_room) {
        copy_lead(s, at, in);
        s += in;
        at += in;
        out = true;
        break;
      }
      const auto room = static_cast<unsigned>(slot_end - s);  // 0 to 3 (0 also when no run began)
      if (in <= room) {
        copy_lead(s, at, in);
        s += in;
        at += in;
        out = true;
        break;
      }
      // The run fills the chunk and the point after it is in the box: on into a new chunk, which
      // append() would link for that point.
      copy_lead(s, at, room);
      at += room;
      slot = s + room;
      if (!next_chunk()) return at;
      s = slot;
      if (end - at < 4) break;
    }
    slot = s;
    return at;
  }
  // The run has filled its chunk (slot == slot_end), or none began because the cell's chunk was
  // full, and the next point is in the box: the run ends, and a new chunk is linked and begins the
  // next run, as append() does for that point. False (nothing changed) when the cell is full or no
  // chunk is free: the point-by-point path (store_slow) handles the point.
  [[gnu::target("avx2")]] bool next_chunk() noexcept {
    if (cur == nullptr || w.free_chunk_ == kNone) return false;
    Cell& c = *cur;
    const auto run = static_cast<std::uint32_t>(slot - run_begin);
    const std::uint32_t count = c.count + run;
    if (count >= w.bud_.points_per_cell || count % kChunkPoints != 0 || count == 0) return false;
    c.count = count;
    c.seen += run;
    const std::uint32_t nk = w.free_chunk_;
    w.free_chunk_ = w.chunks_[nk].next;
    w.chunks_[nk].next = kNone;
    w.chunks_[c.tail].next = nk;
    c.tail = nk;
    run_begin = slot = w.chunks_[nk].pts;
    slot_end = slot + std::min(kChunkPoints, w.bud_.points_per_cell - count);
    return true;
  }
  // The first n (0 to 3) of the four points from s.
  static void copy_lead(Point* d, const Point* s, unsigned n) noexcept {
    if (n > 0) copy1(d, s);
    if (n > 1) copy1(d + 1, s + 1);
    if (n > 2) copy1(d + 2, s + 2);
  }
  // Four points (80 bytes) by two 32-byte moves and a 16-byte one; one by a 16-byte and a 4-byte.
  [[gnu::target("avx2")]] static void copy4(Point* d, const Point* s) noexcept {
    float* df = &d->x_mm;
    const float* sf = &s->x_mm;
    const __m256 a = _mm256_loadu_ps(sf), b = _mm256_loadu_ps(sf + 8);
    const __m128 c = _mm_loadu_ps(sf + 16);
    _mm256_storeu_ps(df, a);
    _mm256_storeu_ps(df + 8, b);
    _mm_storeu_ps(df + 16, c);
  }
  static void copy1(Point* d, const Point* s) noexcept { std::memcpy(d, s, sizeof(Point)); }
#endif
  // The cached cell becomes `id`: the run so far ended, the new box and run begun.
  SS_PLACE_INLINE void switch_to(std::uint32_t id) noexcept {
    end_run();
    w.cache_ = id;
    load_box();
    begin_run();
  }
};
#undef SS_PLACE_INLINE

template <unsigned T, bool Thin, bool Wide>
PlaceResult CellWindow::place_loop(const Point* pts, std::size_t n, std::uint64_t points_in, PlaceCounters& k) noexcept {
  constexpr unsigned B = T == 0 ? 1 : 0;
  constexpr unsigned C = T == 2 ? 1 : 2;
  const double inv = inv_d0d_;
  const double t0 = static_cast<double>(base_);
  const double late = static_cast<double>(closed_ - base_);
  const double span = static_cast<double>(bud_.travel_slabs);
  const double b0 = cross_lo_[0], c0 = cross_lo_[1];
  const double nb = cross_span_[0], nc = cross_span_[1];
  PlaceRun<T, Thin> r{*this, k};
  if (cache_ != kNone) {
    r.load_box();
    r.begin_run();
  }
  // By pointer only (the index of a stop is its distance from pts): one step a point less.
  const Point* const end = pts + n;
  for (const Point* at = pts; at != end; ++at) {
#if SEAMSTREAM_AVX2_KERNELS
    bool out = false;  // *at is known to be out of the cached box (run4 found it)
    if constexpr (Wide && !Thin) {
      at = r.run4(at, end, out);
      if (at == end) break;
    }
#else
    constexpr bool out = false;
#endif
    const Point& p = *at;
    // Fast path: inside the box of the cell the previous point went to (consecutive points of a
    // scanline mostly share a cell). NaN fails every comparison and takes the full path.
#if SS_PLACE_VECTOR_BOX
    F4 v;
    std::memcpy(&v, &p.x_mm, sizeof v);
    if (!out && r.in_box(v)) [[likely]] {
      if (!r.put(p, &v)) return PlaceResult{static_cast<std::size_t>(at - pts), true, cache_};
      continue;
    }
#else
    if (!out && r.in_box(p)) {
      if (!r.put(p)) return PlaceResult{static_cast<std::size_t>(at - pts), true, cache_};
      continue;
    }
#endif
#if !SS_PLACE_VECTOR_BOX
    const float pt = coord<T>(p), pb = coord<B>(p), pc = coord<C>(p);
#endif
    // Leaving the cached cell, the point mostly enters the cell the previous line's point leaving
    // it entered (its successor): that cell's box first, the index path and the hash table only
    // when the point is not in it. Any live cell whose box holds the point is the one the index
    // path finds (up to the boxes' rounding to float, as on the fast path), unless its slab is
    // closed or it is a cell of the other kind.
    if (r.cur != nullptr) {
      const std::uint32_t s = r.cur->succ;
      if (s != kNone) {
        const Cell& c = cells_[s];
#if SS_PLACE_VECTOR_BOX
        const bool in = PlaceRun<T, Thin>::in_box(v, PlaceRun<T, Thin>::box_lo(c), PlaceRun<T, Thin>::box_hi(c));
#else
        const bool in = pt >= c.lo[0] && pt < c.hi[0] && pb >= c.lo[1] && pb < c.hi[1] && pc >= c.lo[2] && pc < c.hi[2];
#endif
        if (in && c.ti >= closed_ && (c.key & octree::kFeatureBit) == code_bit_) {
          r.switch_to(s);
          if (!r.put(p)) return PlaceResult{static_cast<std::size_t>(at - pts), true, cache_};
          continue;
        }
      }
    }
    if (!is_finite(p)) {
      ++k.nonfinite;
      continue;
    }
    const double rt = static_cast<double>(coord<T>(p)) * inv - t0;
    const double rb = (static_cast<double>(coord<B>(p)) - b0) * inv;
    const double rc = (static_cast<double>(coord<C>(p)) - c0) * inv;
    if (!(rb >= 0.0 && rb < nb && rc >= 0.0 && rc < nc && rt < span)) {
      ++k.outside;
      continue;
    }
    if (rt < late) {
      ++k.late;
      continue;
    }
    const std::int64_t ti = base_ + static_cast<std::int64_t>(rt);
    const std::int32_t cj = static_cast<std::int32_t>(rb), ck = static_cast<std::int32_t>(rc);
    if (r.cur == nullptr || ti != r.cur->ti || cj != r.cur->cj || ck != r.cur->ck) {
      const std::uint32_t from = cache_;
      if (r.cur != nullptr) r.end_run();
      if (!open_cell(ti, cj, ck, points_in, from)) return PlaceResult{static_cast<std::size_t>(at - pts), true, kNone};
      r.load_box();
      r.begin_run();
    }
    if (!r.put(p)) return PlaceResult{static_cast<std::size_t>(at - pts), true, cache_};
  }
  if (r.cur != nullptr) r.end_run();
  return PlaceResult{n, false, kNone};
}

#if SEAMSTREAM_AVX2_KERNELS
// The same loop, everything it calls inlined (flatten), built for AVX2: the same operations, so the
// same cells and points; the VEX three-operand compares drop the fast path's register copies.
template <unsigned T, bool Thin>
[[gnu::target("avx2"), gnu::flatten]] PlaceResult CellWindow::place_loop_avx2(const Point* pts, std::size_t n, std::uint64_t points_in,
                                                                              PlaceCounters& k) noexcept {
  return place_loop<T, Thin, true>(pts, n, points_in, k);
}
#endif

#undef SS_PLACE_VECTOR_BOX

// -- Invariants -----------------------------------------------------------------------------------

bool CellWindow::self_check() const noexcept {
  std::uint64_t stored = 0;
  std::uint32_t live = 0;
  for (std::uint32_t s = 0; s < bud_.travel_slabs; ++s) {
    std::uint32_t prev = kNone;
    for (std::uint32_t id = slab_head_[s]; id != kNone; id = cells_[id].next) {
      const Cell& c = cells_[id];
      if (c.prev != prev) return false;
      if (c.next == kNone && slab_tail_[s] != id) return false;
      if (slot(c.ti) != s) return false;
      if (lookup(c.key) != id) return false;
      if (c.count > bud_.points_per_cell || c.count > c.seen) return false;
      if (c.ti < base_ || c.ti >= base_ + static_cast<std::int64_t>(bud_.travel_slabs)) return false;
      stored += c.count;
      ++live;
      prev = id;
      if (live > bud_.live_cells) return false;
    }
  }
  if (live != live_ || stored != live_points_) return false;
  if (ages_.size() > age_cap_) return false;
  std::uint32_t in_hash = 0;
  for (std::uint32_t s = 0; s <= hash_mask_; ++s) in_hash += hash_[s] != kNone;
  return in_hash == live;
}

}  // namespace seamstream::window
