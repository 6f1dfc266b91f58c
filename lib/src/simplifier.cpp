// The streaming simplification stage. See simplifier.hpp for the contract.
//
// Layout of the arena (all carved at create(), nothing allocated afterwards):
//   Simplifier | Impl | hash slots | cells | point chunks | slab heads | age FIFO |
//   calibration points | calibration line starts | scratch points (2x) | sub-cube table
#include "seamstream/simplifier.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <new>

#include "seamstream/curvature.hpp"
#include "seamstream/octree.hpp"
#include "seamstream/rng.hpp"

namespace seamstream {

namespace {
// Tables are carved out of the 16-aligned arena at 16-aligned offsets; going through void* says
// so to -Wcast-align (ARM), which cannot see the alignment.
template <class T>
inline T* carve(unsigned char* p) noexcept {
  return static_cast<T*>(static_cast<void*>(p));
}
}  // namespace

const char* status_name(Status s) noexcept {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kBadArgument: return "bad argument";
    case Status::kBufferTooSmall: return "buffer too small";
    case Status::kMisaligned: return "misaligned buffer";
    case Status::kBadState: return "bad state";
  }
  return "unknown";
}

const char* mode_name(Mode m) noexcept {
  switch (m) {
    case Mode::kOctreeCurvature: return "octree";
    case Mode::kBoundingBox: return "bbox";
    case Mode::kRandom: return "random";
    case Mode::kGravity: return "gravity";
    case Mode::kCurvatureSampling: return "curvature";
  }
  return "unknown";
}

bool parse_mode(const char* s, Mode* out) noexcept {
  if (s == nullptr || out == nullptr) return false;
  for (Mode m : {Mode::kOctreeCurvature, Mode::kBoundingBox, Mode::kRandom, Mode::kGravity,
                 Mode::kCurvatureSampling}) {
    if (std::strcmp(s, mode_name(m)) == 0) {
      *out = m;
      return true;
    }
  }
  return false;
}

namespace {

constexpr std::uint32_t kNone = 0xFFFFFFFFu;
constexpr std::uint32_t kChunkPoints = 16;
constexpr std::uint32_t kMaxSub = 1023;                    // sub-cube divisions per axis, at most
constexpr std::uint32_t kSpacingSamples = 4096;
constexpr std::uint32_t kStepSamples = 256;
constexpr std::uint32_t kMaxSensors = 8;
constexpr int kHistBins = 128;                             // log2 curvature, 4 bins per octave
constexpr float kHistLo = -24.0f;                          // 2^-24 .. 2^8
constexpr float kTargetHorizon = 8192.0f;                  // points over which a rate error is paid back
constexpr std::int64_t kQuotaPerPoint = 3;                 // finishing work per pushed point: classify + reduce + slack
constexpr float kSteepShare = 0.95f;                       // most of a target budget steep cells may take
constexpr float kAutoReference = 4.5f;                     // auto threshold reference: this x the median
constexpr float kNoiseCurvature = 2.3f;                    // |H| of a noisy plane ~ kNoiseCurvature sigma / L^2

struct Chunk {
  Point pts[kChunkPoints];
  std::uint32_t next;
};

struct Cell {
  std::uint64_t code;
  std::int64_t ti;
  std::uint64_t born;   // points_in when the cell was created
  std::uint32_t head, tail;
  std::uint32_t count;  // stored
  std::uint32_t seen;   // received
  std::uint32_t prev, next;  // slab list; next doubles as the free-list link
  std::uint32_t gen;
  std::int32_t cj, ck;
  float h;              // |H| once classified (0 when not computed)
  float thr;            // threshold in force when it was classified
  std::uint8_t classified, own_steep, flagged, pad;  // flagged: a 26-neighbour was steep
};

struct AgeEntry {
  std::uint32_t id, gen;
};

struct SubCube {
  float sx, sy, sz;
  std::uint32_t count;
  float best;
  std::uint32_t best_i;
  std::uint32_t stamp;
  std::uint32_t key;
};

constexpr std::size_t align_up(std::size_t v, std::size_t a) { return (v + a - 1) / a * a; }

bool is_pow2(std::uint32_t v) { return v != 0 && (v & (v - 1)) == 0; }

std::uint32_t sub_slots_for(std::uint32_t points) {
  std::uint32_t s = 16;
  while (s < 2u * points) s <<= 1;
  return s;
}

std::uint32_t hash_slots_for(std::uint32_t cells) {
  std::uint32_t s = 16;
  while (s < 2u * cells) s <<= 1;
  return s;
}

inline std::uint64_t mix64(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdull;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ull;
  x ^= x >> 33;
  return x;
}

// True when no coordinate is NaN or inf: x * 0 is 0 for finite x and NaN otherwise (IEEE 754;
// the core is never built with -ffast-math).
inline bool finite3(const Point& p) {
  return p.x_mm * 0.0f + p.y_mm * 0.0f + p.z_mm * 0.0f == 0.0f;
}

inline float axis(const Point& p, unsigned a) { return a == 0 ? p.x_mm : (a == 1 ? p.y_mm : p.z_mm); }

struct Layout {
  std::size_t impl, hash, cells, chunks, slabs, tails, ages, calib, calib_lines, scratch, out, slots, bits, chunk_tab, subs, total;
};

}  // namespace

struct Simplifier::Impl {
  Config cfg;
  Budget bud;
  Stats st;
  Derived dv;
  EmitFn emit = nullptr;
  void* emit_ctx = nullptr;
  std::size_t bytes_in_use = 0;

  // Tables.
  std::uint32_t* hash = nullptr;
  std::uint32_t hash_mask = 0;
  Cell* cells = nullptr;
  std::uint32_t free_cell = kNone;
  std::uint32_t live_cells = 0;
  Chunk* chunks = nullptr;
  std::uint32_t n_chunks = 0;
  std::uint32_t free_chunk = kNone;
  std::uint32_t* slab_head = nullptr;
  std::uint32_t* slab_tail = nullptr;
  AgeEntry* ages = nullptr;
  std::uint32_t age_head = 0, age_count = 0;
  Point* calib = nullptr;
  std::uint32_t calib_n = 0;
  std::uint32_t* calib_lines = nullptr;  // start offsets, calib_line_n + 1 entries
  std::uint32_t calib_line_n = 0;
  ScanlineHeader* calib_headers = nullptr;
  Point* scratch = nullptr;
  Point* out = nullptr;
  SubCube* subs = nullptr;
  std::uint32_t sub_mask = 0;
  std::uint32_t* point_slot = nullptr;
  std::uint64_t* pick_bits = nullptr;
  std::uint32_t* chunk_tab = nullptr;
  std::uint32_t sub_stamp = 0;
  std::uint32_t assigned_m = 0, assigned_used = 0;  // the last assign() still in point_slot[]

  // Geometry.
  float d0 = 0.0f, inv_d0 = 0.0f;
  unsigned ax_t = 0, ax_b = 1, ax_c = 2;
  float cross_min[2] = {0, 0};
  std::int64_t cross_cells[2] = {0, 0};
  bool volume_ready = false;
  std::int64_t margin_cells = 1;

  // Window.
  bool front_init = false;
  std::int64_t front = 0;   // newest scanline's trailing travel index (monotone)
  std::int64_t t_cls = 0;   // lowest slab not yet fully classified
  std::int64_t t_red = 0;   // lowest slab not yet fully reduced (t_red <= t_cls)
  std::uint32_t cls_cursor = kNone;  // last classified cell of slab t_cls
  std::uint32_t cache_cell = kNone;
  std::int64_t cache_ti = 0;
  std::int32_t cache_cj = 0, cache_ck = 0;
  float cache_lo[3] = {0, 0, 0}, cache_hi[3] = {0, 0, 0};

  // Classification and rate control.
  double curv_sum = 0.0;
  std::uint64_t curv_n = 0;
  std::uint32_t hist[kHistBins] = {};
  float threshold = 0.0f;
  std::uint64_t fin_points = 0, fin_kept = 0, fin_steep_points = 0;
  float carry = 0.0f;
  Rng rng{1};

  // Calibration samples.
  float spacing[kSpacingSamples];
  std::uint32_t spacing_n = 0;
  float noise[kSpacingSamples];
  std::uint32_t noise_n = 0;
  float steps[kStepSamples];
  std::uint32_t steps_n = 0;
  float last_travel[kMaxSensors];
  bool has_last[kMaxSensors] = {};

  // ---------------------------------------------------------------------------------------------
  static Layout layout(const Budget& b) {
    Layout l{};
    std::size_t o = align_up(sizeof(Simplifier), 16);
    l.impl = o;
    o = align_up(o + sizeof(Impl), 16);
    l.hash = o;
    o = align_up(o + sizeof(std::uint32_t) * hash_slots_for(b.live_cells), 16);
    l.cells = o;
    o = align_up(o + sizeof(Cell) * b.live_cells, 16);
    l.chunks = o;
    o = align_up(o + sizeof(Chunk) * ((b.window_points + kChunkPoints - 1) / kChunkPoints), 16);
    l.slabs = o;
    o = align_up(o + sizeof(std::uint32_t) * b.travel_slabs, 16);
    l.tails = o;
    o = align_up(o + sizeof(std::uint32_t) * b.travel_slabs, 16);
    l.ages = o;
    o = align_up(o + sizeof(AgeEntry) * b.live_cells, 16);
    l.calib = o;
    o = align_up(o + sizeof(Point) * b.calib_points, 16);
    l.calib_lines = o;
    // line starts (n + 1) followed by headers (n)
    o = align_up(o + sizeof(std::uint32_t) * (b.calib_points ? 1025u : 1u), 16);
    o = align_up(o + sizeof(ScanlineHeader) * (b.calib_points ? 1024u : 0u), 16);
    l.scratch = o;
    o = align_up(o + sizeof(Point) * b.points_per_cell, 16);
    l.out = o;
    o = align_up(o + sizeof(Point) * b.points_per_cell, 16);
    l.slots = o;
    o = align_up(o + sizeof(std::uint32_t) * b.points_per_cell, 16);
    l.bits = o;
    o = align_up(o + sizeof(std::uint64_t) * ((b.points_per_cell + 63) / 64), 16);
    l.chunk_tab = o;
    o = align_up(o + sizeof(std::uint32_t) * ((b.points_per_cell + kChunkPoints - 1) / kChunkPoints), 16);
    l.subs = o;
    o = align_up(o + sizeof(SubCube) * sub_slots_for(b.points_per_cell), 16);
    l.total = o;
    return l;
  }

  // ---------------------------------------------------------------------------------------------
  // Cell table.
  std::uint32_t slot_of(std::uint64_t code) const {
    return static_cast<std::uint32_t>(mix64(code)) & hash_mask;
  }

  std::uint32_t lookup(std::uint64_t code) const {
    for (std::uint32_t s = slot_of(code);; s = (s + 1) & hash_mask) {
      const std::uint32_t id = hash[s];
      if (id == kNone) return kNone;
      if (cells[id].code == code) return id;
    }
  }

  void hash_insert(std::uint32_t id) {
    std::uint32_t s = slot_of(cells[id].code);
    while (hash[s] != kNone) s = (s + 1) & hash_mask;
    hash[s] = id;
  }

  // Backward-shift deletion keeps linear probing tombstone-free.
  void hash_erase(std::uint64_t code) {
    std::uint32_t s = slot_of(code);
    while (hash[s] != kNone && cells[hash[s]].code != code) s = (s + 1) & hash_mask;
    if (hash[s] == kNone) return;
    std::uint32_t hole = s;
    for (std::uint32_t j = (hole + 1) & hash_mask; hash[j] != kNone; j = (j + 1) & hash_mask) {
      const std::uint32_t home = slot_of(cells[hash[j]].code);
      // Move j into the hole unless its home lies cyclically in (hole, j].
      const bool stays = (hole <= j) ? (home > hole && home <= j) : (home > hole || home <= j);
      if (!stays) {
        hash[hole] = hash[j];
        hole = j;
      }
    }
    hash[hole] = kNone;
  }

  std::uint32_t& slab(std::int64_t ti) {
    return slab_head[static_cast<std::uint64_t>(ti) & (bud.travel_slabs - 1u)];
  }

  std::uint32_t& tail_of(std::int64_t ti) {
    return slab_tail[static_cast<std::uint64_t>(ti) & (bud.travel_slabs - 1u)];
  }

  void slab_unlink(std::uint32_t id) {
    Cell& c = cells[id];
    if (c.prev != kNone) cells[c.prev].next = c.next;
    else slab(c.ti) = c.next;
    if (c.next != kNone) cells[c.next].prev = c.prev;
    else tail_of(c.ti) = c.prev;
    if (cls_cursor == id) cls_cursor = kNone;
    c.prev = c.next = kNone;
  }

  std::uint32_t alloc_chunk() {
    const std::uint32_t k = free_chunk;
    if (k != kNone) {
      free_chunk = chunks[k].next;
      chunks[k].next = kNone;
    }
    return k;
  }

  // Creates a live cell; kNone when the cell pool or the chunk pool is empty.
  std::uint32_t create_cell(std::uint64_t code, std::int64_t ti, std::int32_t cj, std::int32_t ck) {
    if (free_cell == kNone || free_chunk == kNone) return kNone;
    const std::uint32_t id = free_cell;
    Cell& c = cells[id];
    free_cell = c.next;
    const std::uint32_t k = alloc_chunk();
    c.code = code;
    c.ti = ti;
    c.cj = cj;
    c.ck = ck;
    c.born = st.points_in;
    c.head = c.tail = k;
    c.count = c.seen = 0;
    c.h = c.thr = 0.0f;
    c.classified = c.own_steep = c.flagged = 0;
    // Append at the slab's tail, so a classification walk over the slab sees late-born cells.
    std::uint32_t& t = tail_of(ti);
    c.prev = t;
    c.next = kNone;
    if (t != kNone) cells[t].next = id;
    else slab(ti) = id;
    t = id;
    hash_insert(id);
    ++live_cells;
    if (live_cells > st.peak_live_cells) st.peak_live_cells = live_cells;
    if (cfg.max_cell_age_points != 0) {
      ages[(age_head + age_count) % bud.live_cells] = AgeEntry{id, c.gen};
      ++age_count;
    }
    return id;
  }

  // ---------------------------------------------------------------------------------------------
  // Finishing a cell happens in two steps, one slab apart: classification (curvature, threshold,
  // marking the 26 neighbours of a steep cell) once the front has passed the cell's slab, and
  // reduction (sampling, emit, free) once the next slab is classified too, so that every
  // neighbour had its say.

  bool needs_curvature() const {
    return cfg.mode == Mode::kOctreeCurvature || cfg.mode == Mode::kCurvatureSampling;
  }

  // Copies the cell's stored points to scratch; with `release` its chunks go back to the pool.
  std::uint32_t gather(Cell& c, bool release) {
    std::uint32_t n = 0;
    for (std::uint32_t k = c.head; k != kNone;) {
      const std::uint32_t take = std::min(kChunkPoints, c.count - n);
      std::memcpy(scratch + n, chunks[k].pts, sizeof(Point) * take);
      n += take;
      const std::uint32_t nx = chunks[k].next;
      if (release) {
        chunks[k].next = free_chunk;
        free_chunk = k;
      }
      k = nx;
    }
    return n;
  }

  void classify_cell(std::uint32_t id) {
    Cell& c = cells[id];
    c.classified = 1;
    if (!needs_curvature()) return;
    CellInfo info{};
    curvature_of(c, &info);
    c.h = info.curvature;
    c.thr = threshold;
    c.own_steep = (cfg.mode == Mode::kOctreeCurvature && c.h > 0.0f && threshold > 0.0f && c.h > threshold) ? 1 : 0;
    if (c.own_steep && cfg.dilate != Dilate::kNone) flag_neighbours(c);
  }

  // Marks the live neighbours of a steep cell: the 8 around it in its own cross-section slab, or
  // all 26 (paper 000, Section 3: (i +- 1, j +- 1, k +- 1)).
  void flag_neighbours(const Cell& c) {
    const int span = cfg.dilate == Dilate::kFull ? 1 : 0;
    for (int di = -span; di <= span; ++di)
      for (int dj = -1; dj <= 1; ++dj)
        for (int dk = -1; dk <= 1; ++dk) {
          if (di == 0 && dj == 0 && dk == 0) continue;
          const std::int64_t nj = c.cj + dj, nk = c.ck + dk;
          if (nj < 0 || nk < 0 || nj >= cross_cells[0] || nk >= cross_cells[1]) continue;
          const std::uint64_t code = octree::encode(static_cast<std::uint32_t>(static_cast<std::uint64_t>(c.ti + di)),
                                                    static_cast<std::uint32_t>(nj), static_cast<std::uint32_t>(nk));
          const std::uint32_t n = lookup(code);
          if (n != kNone) cells[n].flagged = 1;
        }
  }

  void reduce_cell(std::uint32_t id) {
    Cell& c = cells[id];
    slab_unlink(id);
    hash_erase(c.code);
    if (cache_cell == id) cache_cell = kNone;
    assigned_m = 0;
    const std::uint32_t n = gather(c, true);
    st.live_points -= n;
    CellInfo info{c.code, c.ti, c.h, c.thr, PointClass::kFlat, c.seen, c.born};
    const std::uint32_t kept = reduce(c, n, &info);
    if (info.cls == PointClass::kSteep) {
      st.kept_steep += kept;
      ++st.cells_steep;
      fin_steep_points += c.seen;
    } else {
      st.kept_flat += kept;
      ++st.cells_flat;
    }
    st.represented += n - kept;
    fin_points += c.seen;
    fin_kept += kept;
    if (kept != 0 && emit != nullptr) emit(emit_ctx, out, kept, info);
    ++c.gen;
    c.next = free_cell;
    free_cell = id;
    --live_cells;
  }

  // Out of order (budget, age): classify if not yet done, then reduce.
  void finish_now(std::uint32_t id) {
    if (!cells[id].classified) classify_cell(id);
    reduce_cell(id);
  }

  // Kept points go to out[]; returns their number.
  std::uint32_t reduce(const Cell& c, std::uint32_t n, CellInfo* info) {
    if (n == 0) return 0;
    const float target = cfg.target_keep;
    const float corr = target > 0.0f
                           ? (target * static_cast<float>(fin_points) - static_cast<float>(fin_kept)) /
                                 kTargetHorizon
                           : 0.0f;
    switch (cfg.mode) {
      case Mode::kRandom: {
        const float r = target > 0.0f ? target + corr : cfg.flat_keep;
        return sample_random(n, r);
      }
      case Mode::kBoundingBox:
      case Mode::kGravity: {
        const bool centre = cfg.mode == Mode::kBoundingBox;
        if (target <= 0.0f && cfg.sub_mm > 0.0f) return sub_reduce(c, n, fixed_m(), centre);
        const float r = target > 0.0f ? target + corr : cfg.flat_keep;
        return sub_reduce(c, n, choose_m(c, n, r), centre);
      }
      case Mode::kCurvatureSampling: {
        const float h = c.h;
        const float mean = curv_n ? static_cast<float>(curv_sum / static_cast<double>(curv_n)) : h;
        const float base = target > 0.0f ? target + corr : cfg.flat_keep;
        const float r = mean > 0.0f ? base * h / mean : base;
        info->cls = (c.h > c.thr && c.thr > 0.0f) ? PointClass::kSteep : PointClass::kFlat;
        return sample_random(n, r);
      }
      case Mode::kOctreeCurvature:
      default: {
        const bool steep = c.own_steep || c.flagged;
        info->cls = steep ? PointClass::kSteep : PointClass::kFlat;
        float steep_rate = cfg.steep_keep;
        float flat_rate = cfg.flat_keep;
        if (target > 0.0f) {
          const float phi = fin_points > 1000
                                ? static_cast<float>(fin_steep_points) / static_cast<float>(fin_points)
                                : 0.1f;
          steep_rate = std::min(cfg.steep_keep, kSteepShare * target / std::max(phi, 1e-3f));
          flat_rate = (target - steep_rate * phi) / std::max(1.0f - phi, 1e-3f) + corr;
          if (steep) steep_rate = std::clamp(steep_rate + corr, 0.0f, 1.0f);
        }
        dv.flat_rate = std::clamp(flat_rate, 0.0f, 1.0f);
        dv.steep_rate = steep_rate;
        if (!steep) return sample_random(n, flat_rate);
        const std::uint32_t m = (target <= 0.0f && cfg.sub_mm > 0.0f) ? fixed_m() : choose_m(c, n, steep_rate);
        return sub_reduce(c, n, m, false);
      }
    }
  }

  // Mean curvature of the cell in scratch[0, n): fit centred on the point nearest the cell's
  // gravity centre. Updates the running distribution and the threshold.
  float curvature_of(const Cell& c, CellInfo* info) {
    const std::uint32_t n = c.count;
    if (n < 6) {
      ++st.cells_sparse;
      return 0.0f;
    }
    // Chunk table, so points can be read in place by index (no gather of the whole cell).
    std::uint32_t nch = 0;
    for (std::uint32_t k = c.head; k != kNone && nch * kChunkPoints < n; k = chunks[k].next) chunk_tab[nch++] = k;
    auto at = [&](std::uint32_t i) -> const Point& { return chunks[chunk_tab[i / kChunkPoints]].pts[i % kChunkPoints]; };
    // Gravity centre, summed relative to the first point: absolute coordinates of a long scan
    // would cost precision.
    const Point& p0 = at(0);
    const float ox = p0.x_mm, oy = p0.y_mm, oz = p0.z_mm;
    float mx = 0, my = 0, mz = 0;
    for (std::uint32_t k = 0, i = 0; k < nch; ++k) {
      const Point* q = chunks[chunk_tab[k]].pts;
      const std::uint32_t take = std::min(kChunkPoints, n - i);
      for (std::uint32_t j = 0; j < take; ++j) {
        mx += q[j].x_mm - ox;
        my += q[j].y_mm - oy;
        mz += q[j].z_mm - oz;
      }
      i += take;
    }
    const float inv = 1.0f / static_cast<float>(n);
    mx = mx * inv + ox;
    my = my * inv + oy;
    mz = mz * inv + oz;
    // The original point nearest the gravity centre (branch-free select).
    std::uint32_t best = 0;
    float bd = std::numeric_limits<float>::max();
    for (std::uint32_t k = 0, i = 0; k < nch; ++k) {
      const Point* q = chunks[chunk_tab[k]].pts;
      const std::uint32_t take = std::min(kChunkPoints, n - i);
      for (std::uint32_t j = 0; j < take; ++j) {
        const float dx = q[j].x_mm - mx, dy = q[j].y_mm - my, dz = q[j].z_mm - mz;
        const float d = dx * dx + dy * dy + dz * dz;
        const bool better = d < bd;
        bd = better ? d : bd;
        best = better ? i + j : best;
      }
      i += take;
    }
    // Up to kFitPoints points spread over the cell, the centre among them.
    Point fit[kFitPoints];
    const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
    std::uint32_t centre = m;
    for (std::uint32_t k = 0; k < m; ++k) {
      std::uint32_t idx = m == n ? k : static_cast<std::uint32_t>(fit_pick(k, m, n));
      if (k + 1 == m && centre == m && idx != best) idx = best;
      if (idx == best) centre = k;
      fit[k] = at(idx);
    }
    const CurvatureResult r = fit_mean_curvature(fit, m, centre);
    if (!r.valid) {
      ++st.cells_sparse;
      return 0.0f;
    }
    const float h = r.mean_curvature;
    info->curvature = h;
    curv_sum += static_cast<double>(h);
    ++curv_n;
    int bin = 0;
    if (h > 0.0f) {
      bin = static_cast<int>(std::floor((std::log2(h) - kHistLo) * 4.0f));
      bin = std::clamp(bin, 0, kHistBins - 1);
    }
    ++hist[bin];
    if (curv_n < 64 || (curv_n & 15u) == 0) update_threshold();
    info->threshold = threshold;
    return h;
  }

  void update_threshold() {
    const float mean = static_cast<float>(curv_sum / static_cast<double>(curv_n));
    std::uint64_t acc = 0;
    const std::uint64_t half = (curv_n + 1) / 2;
    float median = 0.0f;
    for (int b = 0; b < kHistBins; ++b) {
      acc += hist[b];
      if (acc >= half) {
        median = std::exp2(kHistLo + (static_cast<float>(b) + 0.5f) / 4.0f);
        break;
      }
    }
    const float factor = cfg.threshold > 0.0f ? cfg.threshold : 1.0f;
    threshold = factor * (cfg.threshold_mode == ThresholdMode::kMean ? mean : kAutoReference * median);
    dv.threshold = threshold;
    dv.curvature_mean = mean;
    dv.curvature_median = median;
  }

  // Random sampling: exactly floor(r n + carry) points, uniformly (Knuth's selection sampling).
  std::uint32_t sample_random(std::uint32_t n, float r) {
    r = std::clamp(r, 0.0f, 1.0f);
    const float want = r * static_cast<float>(n) + carry;
    std::uint32_t k = static_cast<std::uint32_t>(want);
    if (k > n) k = n;
    carry = std::clamp(want - static_cast<float>(k), 0.0f, 1.0f);
    if (k == n) {
      std::memcpy(out, scratch, sizeof(Point) * n);
      return n;
    }
    if (k == 0) return 0;
    // Floyd's algorithm draws a uniform k-subset with k random numbers; the subset is marked in
    // a bitmap and emitted in input order. For k > n/2 the complement is drawn instead.
    const bool invert = 2 * k > n;
    const std::uint32_t draw = invert ? n - k : k;
    const std::uint32_t words = (n + 63) / 64;
    for (std::uint32_t w = 0; w < words; ++w) pick_bits[w] = 0;
    for (std::uint32_t j = n - draw; j < n; ++j) {
      const std::uint32_t t = rng.below(j + 1);
      const std::uint32_t b = (pick_bits[t >> 6] >> (t & 63u)) & 1u ? j : t;
      pick_bits[b >> 6] |= std::uint64_t{1} << (b & 63u);
    }
    std::uint32_t chosen = 0;
    for (std::uint32_t w = 0; w < words; ++w) {
      std::uint64_t bits = invert ? ~pick_bits[w] : pick_bits[w];
      if (w + 1 == words && (n & 63u) != 0) bits &= (std::uint64_t{1} << (n & 63u)) - 1u;
      while (bits != 0) {
        const unsigned i = static_cast<unsigned>(__builtin_ctzll(bits));
        out[chosen++] = scratch[w * 64 + i];
        bits &= bits - 1;
      }
    }
    return chosen;
  }

  std::uint32_t fixed_m() const {
    const float m = std::round(d0 / cfg.sub_mm);
    return static_cast<std::uint32_t>(std::clamp(m, 1.0f, static_cast<float>(kMaxSub)));
  }

  // Corner of cell c, per axis, in the points' frame.
  struct CellFrame {
    double o[3];
  };
  CellFrame frame_of(const Cell& c) const {
    CellFrame f{};
    f.o[ax_t] = static_cast<double>(c.ti) * static_cast<double>(d0);
    f.o[ax_b] = static_cast<double>(cross_min[0]) + static_cast<double>(c.cj) * static_cast<double>(d0);
    f.o[ax_c] = static_cast<double>(cross_min[1]) + static_cast<double>(c.ck) * static_cast<double>(d0);
    return f;
  }

  static inline std::uint32_t sub_axis(float local, float scale, std::uint32_t m) {
    const float s = local * scale;
    if (!(s > 0.0f)) return 0;
    const std::uint32_t u = static_cast<std::uint32_t>(s);  // s > 0: truncation is floor
    return u >= m ? m - 1 : u;
  }

  inline void local_of(const CellFrame& f, const Point& p, float* l) const {
    l[0] = static_cast<float>(static_cast<double>(p.x_mm) - f.o[0]);
    l[1] = static_cast<float>(static_cast<double>(p.y_mm) - f.o[1]);
    l[2] = static_cast<float>(static_cast<double>(p.z_mm) - f.o[2]);
  }

  // Sub-cube table: open addressing over (at least) twice the points a cell can hold; an entry
  // belongs to the current pass when its stamp matches. Slot of each point goes to point_slot[].
  std::uint32_t sub_slot(std::uint32_t key, std::uint32_t stamp, std::uint32_t* used) {
    std::uint32_t h = static_cast<std::uint32_t>(mix64(key)) & sub_mask;
    for (;; h = (h + 1) & sub_mask) {
      SubCube& s = subs[h];
      if (s.stamp != stamp) {
        s = SubCube{0, 0, 0, 0, std::numeric_limits<float>::max(), 0, stamp, key};
        ++*used;
        return h;
      }
      if (s.key == key) return h;
    }
  }

  // Assigns every point of scratch[0, n) to its sub-cube for m divisions; returns the number used.
  std::uint32_t assign(const CellFrame& f, std::uint32_t n, std::uint32_t m) {
    if (++sub_stamp == 0) {  // stamps wrapped: clear once every 2^32 passes
      for (std::uint32_t i = 0; i <= sub_mask; ++i) subs[i].stamp = 0;
      sub_stamp = 1;
    }
    const std::uint32_t stamp = sub_stamp;
    const float scale = static_cast<float>(m) * inv_d0;
    std::uint32_t used = 0;
    for (std::uint32_t i = 0; i < n; ++i) {
      float l[3];
      local_of(f, scratch[i], l);
      const std::uint32_t key =
          (sub_axis(l[0], scale, m) << 20) | (sub_axis(l[1], scale, m) << 10) | sub_axis(l[2], scale, m);
      point_slot[i] = sub_slot(key, stamp, &used);
    }
    assigned_m = m;
    assigned_used = used;
    return used;
  }

  // Divisions per axis whose occupied sub-cubes come closest to r n kept points. A surface fills
  // about m^2 sub-cubes, so each step rescales m by sqrt(want / occupied); at most 5 passes.
  std::uint32_t choose_m(const Cell& c, std::uint32_t n, float r) {
    const float want = std::clamp(r, 0.0f, 1.0f) * static_cast<float>(n);
    if (want <= 1.0f) return 1;
    const CellFrame f = frame_of(c);
    float mf = std::clamp(std::round(std::sqrt(want)), 1.0f, static_cast<float>(kMaxSub));
    std::uint32_t best_m = 1;
    float best_err = std::numeric_limits<float>::max();
    std::uint32_t tried[5] = {0, 0, 0, 0, 0};
    for (int step = 0; step < 5; ++step) {
      const std::uint32_t m = static_cast<std::uint32_t>(mf);
      bool seen = false;
      for (int k = 0; k < step; ++k) seen = seen || tried[k] == m;
      if (seen) break;
      tried[step] = m;
      const std::uint32_t occ = assign(f, n, m);
      const float err = std::fabs(static_cast<float>(occ) - want);
      if (err < best_err) {
        best_err = err;
        best_m = m;
      }
      if (err <= 0.05f * want) break;
      float next = mf * std::sqrt(want / static_cast<float>(occ));
      if (std::fabs(next - mf) < 1.0f) next = static_cast<float>(occ) < want ? mf + 1.0f : mf - 1.0f;
      mf = std::clamp(std::round(next), 1.0f, static_cast<float>(kMaxSub));
    }
    return best_m;
  }

  // Keeps, per occupied sub-cube, the original point nearest its mean (gravity, Eqs. 12-13) or
  // nearest its geometric centre (bounding box).
  std::uint32_t sub_reduce(const Cell& c, std::uint32_t n, std::uint32_t m, bool box_centre) {
    const CellFrame f = frame_of(c);
    const std::uint32_t used = (m == assigned_m) ? assigned_used : assign(f, n, m);
    assigned_m = 0;
    const float side = d0 / static_cast<float>(m);
    if (!box_centre) {
      for (std::uint32_t i = 0; i < n; ++i) {
        float l[3];
        local_of(f, scratch[i], l);
        SubCube& s = subs[point_slot[i]];
        s.sx += l[0];
        s.sy += l[1];
        s.sz += l[2];
        ++s.count;
      }
    }
    for (std::uint32_t i = 0; i < n; ++i) {
      float l[3];
      local_of(f, scratch[i], l);
      SubCube& s = subs[point_slot[i]];
      float cx, cy, cz;
      if (box_centre) {
        cx = (static_cast<float>(s.key >> 20) + 0.5f) * side;
        cy = (static_cast<float>((s.key >> 10) & 1023u) + 0.5f) * side;
        cz = (static_cast<float>(s.key & 1023u) + 0.5f) * side;
      } else {
        const float inv = 1.0f / static_cast<float>(s.count);
        cx = s.sx * inv;
        cy = s.sy * inv;
        cz = s.sz * inv;
      }
      const float dx = l[0] - cx, dy = l[1] - cy, dz = l[2] - cz;
      const float d = dx * dx + dy * dy + dz * dz;
      if (d < s.best) {
        s.best = d;
        s.best_i = i;
      }
    }
    // Emit in input order: a point is kept when it is its sub-cube's best.
    std::uint32_t kept = 0;
    for (std::uint32_t i = 0; i < n && kept < used; ++i) {
      if (subs[point_slot[i]].best_i == i) out[kept++] = scratch[i];
    }
    return kept;
  }

  // ---------------------------------------------------------------------------------------------
  // Window management.

  // Finishes the oldest live cell other than `protect`; false when there is none.
  bool force_finish_oldest(std::uint32_t protect) {
    for (std::uint32_t s = 0; s < bud.travel_slabs; ++s) {
      for (std::uint32_t id = slab(t_red + s); id != kNone; id = cells[id].next) {
        if (id == protect) continue;
        finish_now(id);
        ++st.forced_finishes;
        return true;
      }
    }
    return false;
  }

  // Cells whose first point is older than max_cell_age_points.
  void finish_aged() {
    if (cfg.max_cell_age_points == 0) return;
    while (age_count != 0) {
      const AgeEntry e = ages[age_head];
      const Cell& c = cells[e.id];
      const bool alive = c.gen == e.gen;
      if (alive && c.born + cfg.max_cell_age_points > st.points_in) break;
      age_head = (age_head + 1) % bud.live_cells;
      --age_count;
      if (alive) {
        finish_now(e.id);
        ++st.aged_finishes;
      }
    }
  }

  // Classifies due slabs (behind front - margin) and reduces the slabs behind the classified
  // ones, until `quota` stored points have been processed.
  void finish_due(std::int64_t quota) {
    const std::int64_t due_end = front - margin_cells;
    for (;;) {
      if (t_red < t_cls) {
        const std::uint32_t h = slab(t_red);
        if (h == kNone) {
          ++t_red;
          continue;
        }
        if (quota <= 0) return;
        quota -= static_cast<std::int64_t>(cells[h].count) + 1;
        reduce_cell(h);
        continue;
      }
      if (t_cls < due_end) {
        std::uint32_t id = cls_cursor == kNone ? slab(t_cls) : cells[cls_cursor].next;
        while (id != kNone && cells[id].classified) id = cells[id].next;
        if (id == kNone) {
          ++t_cls;
          cls_cursor = kNone;
          if (cache_cell != kNone && cache_ti < t_cls) cache_cell = kNone;  // its slab is now late
          continue;
        }
        if (quota <= 0) return;
        quota -= static_cast<std::int64_t>(cells[id].count) + 1;
        classify_cell(id);
        cls_cursor = id;
        continue;
      }
      return;
    }
  }

  // Everything live: classify slab by slab, then reduce.
  void finish_all() {
    for (std::uint32_t s = 0; s < bud.travel_slabs; ++s)
      for (std::uint32_t id = slab(t_red + s); id != kNone; id = cells[id].next)
        if (!cells[id].classified) classify_cell(id);
    for (std::uint32_t s = 0; s < bud.travel_slabs; ++s) {
      std::uint32_t& h = slab(t_red + s);
      while (h != kNone) reduce_cell(h);
    }
    cls_cursor = kNone;
  }

  void set_volume(const Point* pts, std::size_t n) {
    double sb = 0, sc = 0;
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!finite3(pts[i])) continue;
      sb += static_cast<double>(axis(pts[i], ax_b));
      sc += static_cast<double>(axis(pts[i], ax_c));
      ++k;
    }
    if (k == 0) return;
    const double half = std::ldexp(static_cast<double>(d0), octree::kLevels - 1);
    const double lim = std::ldexp(static_cast<double>(d0), octree::kLevels);
    for (int a = 0; a < 2; ++a) {
      double lo, hi;
      if (cfg.cross_min_mm[a] <= cfg.cross_max_mm[a]) {
        lo = cfg.cross_min_mm[a];
        hi = cfg.cross_max_mm[a];
      } else {
        const double c = (a == 0 ? sb : sc) / static_cast<double>(k);
        lo = c - half;
        hi = c + half;
      }
      hi = std::min(hi, lo + lim);
      cross_min[a] = static_cast<float>(lo);
      cross_cells[a] = static_cast<std::int64_t>(std::floor((hi - lo) / static_cast<double>(d0)));
    }
    volume_ready = true;
  }

  // Places validated points into cells. Points counted in points_in by the caller.
  void place(const Point* pts, std::size_t n) {
    if (!volume_ready) set_volume(pts, n);
    // Trailing edge of this scanline along the travel axis. NaN compares false and is skipped;
    // the select compiles to a branch-free minss.
    float tmin = std::numeric_limits<float>::max();
    switch (ax_t) {
      case 0: for (std::size_t i = 0; i < n; ++i) tmin = pts[i].x_mm < tmin ? pts[i].x_mm : tmin; break;
      case 1: for (std::size_t i = 0; i < n; ++i) tmin = pts[i].y_mm < tmin ? pts[i].y_mm : tmin; break;
      default: for (std::size_t i = 0; i < n; ++i) tmin = pts[i].z_mm < tmin ? pts[i].z_mm : tmin; break;
    }
    if (tmin == -std::numeric_limits<float>::infinity()) {  // rare: skip -inf coordinates
      tmin = std::numeric_limits<float>::max();
      for (std::size_t i = 0; i < n; ++i) {
        const float t = axis(pts[i], ax_t);
        if (t < tmin && t > -std::numeric_limits<float>::max()) tmin = t;
      }
    }
    if (tmin != std::numeric_limits<float>::max()) {
      const std::int64_t ft = octree::cell_index(tmin, 0.0f, inv_d0);
      if (!front_init) {
        front_init = true;
        front = ft;
        t_cls = t_red = ft - margin_cells - 1;
        cls_cursor = kNone;
      } else if (ft > front) {
        front = ft;
      }
      const std::int64_t span = static_cast<std::int64_t>(bud.travel_slabs);
      if (front - margin_cells - t_red > span / 2) {
        // The scan front left the window behind (a gap in the scan, or finishing fell behind):
        // finish everything now and move the window.
        finish_all();
        t_cls = t_red = front - margin_cells;
        ++st.front_jumps;
      }
    }
    switch (ax_t) {
      case 0: place_points<0>(pts, n); break;
      case 1: place_points<1>(pts, n); break;
      default: place_points<2>(pts, n); break;
    }
    if (st.live_points > st.peak_live_points) st.peak_live_points = st.live_points;
  }

  template <unsigned T>
  static inline float coord(const Point& p) {
    if constexpr (T == 0) return p.x_mm;
    else if constexpr (T == 1) return p.y_mm;
    else return p.z_mm;
  }

  // The per-point hot loop, specialised on the travel axis. Indices are computed in double
  // relative to the window's origin, range-checked in floating point before any conversion (so
  // no undefined float-to-int conversion), then truncated: every value is >= 0 there, so
  // truncation is floor.
  template <unsigned T>
  void place_points(const Point* pts, std::size_t n) {
    constexpr unsigned B = T == 0 ? 1 : 0;
    constexpr unsigned C = T == 2 ? 1 : 2;
    const double inv = static_cast<double>(inv_d0);
    const double t0 = static_cast<double>(t_red);
    const double late = static_cast<double>(t_cls - t_red);
    const double span = static_cast<double>(bud.travel_slabs);
    const double b0 = static_cast<double>(cross_min[0]), c0 = static_cast<double>(cross_min[1]);
    const double nb = static_cast<double>(cross_cells[0]), nc = static_cast<double>(cross_cells[1]);
    for (std::size_t i = 0; i < n; ++i) {
      const Point& p = pts[i];
      // Fast path: inside the box of the cell the previous point went to (consecutive points of a
      // scanline mostly share a cell). NaN fails every comparison and takes the full path.
      if (cache_cell != kNone && coord<T>(p) >= cache_lo[0] && coord<T>(p) < cache_hi[0] && coord<B>(p) >= cache_lo[1] &&
          coord<B>(p) < cache_hi[1] && coord<C>(p) >= cache_lo[2] && coord<C>(p) < cache_hi[2]) {
        append(cells[cache_cell], cache_cell, p);
        continue;
      }
      if (!finite3(p)) {
        ++st.rejected_nonfinite;
        continue;
      }
      const double rt = static_cast<double>(coord<T>(p)) * inv - t0;
      const double rb = (static_cast<double>(coord<B>(p)) - b0) * inv;
      const double rc = (static_cast<double>(coord<C>(p)) - c0) * inv;
      if (!(rb >= 0.0 && rb < nb && rc >= 0.0 && rc < nc && rt < span)) {
        ++st.rejected_outside;
        continue;
      }
      if (rt < late) {
        ++st.rejected_late;
        continue;
      }
      const std::int64_t ti = t_red + static_cast<std::int64_t>(rt);
      const std::int32_t cj = static_cast<std::int32_t>(rb), ck = static_cast<std::int32_t>(rc);
      if (cache_cell != kNone && ti == cache_ti && cj == cache_cj && ck == cache_ck) {
        append(cells[cache_cell], cache_cell, p);
      } else {
        insert(p, ti, cj, ck);
      }
    }
  }

  void insert(const Point& p, std::int64_t ti, std::int32_t cj, std::int32_t ck) {
    const std::uint64_t code = octree::encode(static_cast<std::uint32_t>(static_cast<std::uint64_t>(ti)),
                                              static_cast<std::uint32_t>(cj), static_cast<std::uint32_t>(ck));
    std::uint32_t id = lookup(code);
    if (id == kNone) {
      id = create_cell(code, ti, cj, ck);
      while (id == kNone && force_finish_oldest(kNone)) id = create_cell(code, ti, cj, ck);
      if (id == kNone) {
        ++st.rejected_budget;
        return;
      }
    }
    cache_cell = id;
    cache_ti = ti;
    cache_cj = cj;
    cache_ck = ck;
    // The cell's box, in the order (travel, first cross, second cross) place_points compares.
    const double d = static_cast<double>(d0);
    cache_lo[0] = static_cast<float>(static_cast<double>(ti) * d);
    cache_hi[0] = static_cast<float>(static_cast<double>(ti + 1) * d);
    cache_lo[1] = static_cast<float>(static_cast<double>(cross_min[0]) + static_cast<double>(cj) * d);
    cache_hi[1] = static_cast<float>(static_cast<double>(cross_min[0]) + static_cast<double>(cj + 1) * d);
    cache_lo[2] = static_cast<float>(static_cast<double>(cross_min[1]) + static_cast<double>(ck) * d);
    cache_hi[2] = static_cast<float>(static_cast<double>(cross_min[1]) + static_cast<double>(ck + 1) * d);
    append(cells[id], id, p);
  }

  [[gnu::always_inline]] inline void append(Cell& c, std::uint32_t id, const Point& p) {
    ++c.seen;
    if (c.count < bud.points_per_cell) {
      if (c.count != 0 && c.count % kChunkPoints == 0) {
        std::uint32_t k = alloc_chunk();
        while (k == kNone && force_finish_oldest(id)) k = alloc_chunk();
        if (k == kNone) {
          overflow(c, p);
          return;
        }
        chunks[c.tail].next = k;
        c.tail = k;
      }
      chunks[c.tail].pts[c.count % kChunkPoints] = p;
      ++c.count;
      ++st.live_points;
      return;
    }
    overflow(c, p);
  }

  // Reservoir sampling inside a full cell: the stored set stays a uniform sample of all received.
  void overflow(Cell& c, const Point& p) {
    ++st.cell_overflow_points;
    ++st.represented;
    ++fin_points;  // accounted as finished-and-dropped for rate control
    const std::uint32_t r = rng.below(c.seen);
    if (r >= c.count) return;  // the new point is the one dropped
    std::uint32_t k = c.head;
    for (std::uint32_t skip = r / kChunkPoints; skip != 0; --skip) k = chunks[k].next;
    chunks[k].pts[r % kChunkPoints] = p;
  }

  // ---------------------------------------------------------------------------------------------
  // Calibration: derive the cell side from the first scanlines.
  void calib_take(const Scanline& line, std::size_t n) {
    const std::uint32_t cap_lines = 1024;
    std::size_t i = 0;
    const std::uint32_t start = calib_n;
    for (; i < n && calib_n < bud.calib_points; ++i) {
      const Point& p = line.points[i];
      if (!finite3(p)) {
        ++st.rejected_nonfinite;
        continue;
      }
      calib[calib_n++] = p;
      ++st.live_points;
    }
    if (calib_n > start || i < n) {
      calib_headers[calib_line_n] = line.header;
      calib_lines[++calib_line_n] = calib_n;
      sample_line(calib + start, calib_n - start, line.header.sensor_id);
    }
    const bool full = calib_n >= bud.calib_points || calib_line_n >= cap_lines;
    if (full || calib_line_n >= cfg.calib_scanlines) {
      calibrate();
      if (i < n) place(line.points + i, n - i);  // the rest of the line that did not fit
    }
  }

  void sample_line(const Point* pts, std::uint32_t n, std::uint32_t sensor) {
    double tsum = 0;
    for (std::uint32_t i = 0; i < n; ++i) {
      tsum += static_cast<double>(axis(pts[i], ax_t));
      if (i >= 2 && noise_n < kSpacingSamples) {
        // Second difference: how far the middle of three neighbours is from their chord's midpoint.
        const float ex = pts[i - 1].x_mm - 0.5f * (pts[i - 2].x_mm + pts[i].x_mm);
        const float ey = pts[i - 1].y_mm - 0.5f * (pts[i - 2].y_mm + pts[i].y_mm);
        const float ez = pts[i - 1].z_mm - 0.5f * (pts[i - 2].z_mm + pts[i].z_mm);
        noise[noise_n++] = std::sqrt(ex * ex + ey * ey + ez * ez);
      }
      if (i == 0 || spacing_n >= kSpacingSamples) continue;
      const float dx = pts[i].x_mm - pts[i - 1].x_mm, dy = pts[i].y_mm - pts[i - 1].y_mm,
                  dz = pts[i].z_mm - pts[i - 1].z_mm;
      const float d = std::sqrt(dx * dx + dy * dy + dz * dz);
      if (d > 0.0f) spacing[spacing_n++] = d;
    }
    if (n == 0) return;
    const float t = static_cast<float>(tsum / n);
    const std::uint32_t s = sensor % kMaxSensors;
    if (has_last[s] && steps_n < kStepSamples) {
      const float d = std::fabs(t - last_travel[s]);
      if (d > 0.0f) steps[steps_n++] = d;
    }
    has_last[s] = true;
    last_travel[s] = t;
  }

  static float median_of(float* v, std::uint32_t n) {
    if (n == 0) return 0.0f;
    std::nth_element(v, v + n / 2, v + n);
    return v[n / 2];
  }

  void set_cell(float cell) {
    d0 = cell;
    inv_d0 = 1.0f / d0;
    const float margin = cfg.margin_mm > 0.0f ? cfg.margin_mm : d0;
    margin_cells = static_cast<std::int64_t>(std::ceil(margin * inv_d0));
    dv.cell_mm = d0;
    dv.calibrated = true;
  }

  void calibrate() {
    const float su = median_of(spacing, spacing_n);
    const float sv = median_of(steps, steps_n);
    dv.line_spacing_mm = su;
    dv.travel_step_mm = sv;
    // Range noise: the median second difference along a line is 0.826 sigma for Gaussian noise
    // along the ray (half-normal of 1.5 sigma^2).
    const float sigma = median_of(noise, noise_n) / 0.826f;
    dv.noise_mm = sigma;
    float cell = 1.0f;
    if (su > 0.0f) {
      const float area = sv > 0.0f ? su * std::max(sv, su) : su * su;
      cell = std::sqrt(cfg.points_per_cell * area);
    } else if (sv > 0.0f) {
      cell = sv * std::sqrt(cfg.points_per_cell);
    }
    // Noise floor: a 30-point quadric over a cell of side L reads about 2.3 sigma / L^2 of mean
    // curvature from noise alone (measured on planes, see tests). Grow the cell until that is a
    // third of the smallest feature curvature to resolve.
    if (cfg.feature_curvature > 0.0f && sigma > 0.0f) {
      const float noise_cell = std::sqrt(3.0f * kNoiseCurvature * sigma / cfg.feature_curvature);
      dv.noise_cell_mm = noise_cell;
      cell = std::max(cell, noise_cell);
    }
    set_cell(cell);
    // Replay what was held, line by line, through the normal path.
    for (std::uint32_t l = 0; l < calib_line_n; ++l) {
      const std::uint32_t a = calib_lines[l], b = calib_lines[l + 1];
      st.live_points -= b - a;
      place(calib + a, b - a);
      finish_aged();
      finish_due(kQuotaPerPoint * static_cast<std::int64_t>(b - a) + 1);
    }
    calib_n = 0;
    calib_line_n = 0;
  }
};

// -----------------------------------------------------------------------------------------------

std::size_t Simplifier::required_bytes(const Config& cfg, const Budget& b) noexcept {
  if (b.live_cells == 0 || b.points_per_cell == 0 || b.window_points < b.points_per_cell ||
      !is_pow2(b.travel_slabs) || b.travel_slabs < 4 || b.live_cells > (1u << 28) ||
      b.window_points > (1u << 30) || b.max_scanline == 0)
    return 0;
  if (cfg.cell_mm <= 0.0f && b.calib_points == 0) return 0;
  return Impl::layout(b).total;
}

Simplifier* Simplifier::create(const Config& cfg, const Budget& b, void* arena, std::size_t bytes,
                               EmitFn emit, void* emit_ctx, Status* status) noexcept {
  Status dummy;
  if (status == nullptr) status = &dummy;
  const std::size_t need = required_bytes(cfg, b);
  const bool bad_cfg = !(cfg.cell_mm >= 0.0f) || !(cfg.sub_mm >= 0.0f) || !(cfg.flat_keep >= 0.0f) ||
                       cfg.flat_keep > 1.0f || !(cfg.target_keep >= 0.0f) || cfg.target_keep > 1.0f ||
                       !(cfg.steep_keep > 0.0f) || cfg.steep_keep > 1.0f || cfg.travel_axis > 2 ||
                       !(cfg.points_per_cell >= 1.0f) || !(cfg.threshold >= 0.0f) ||
                       cfg.calib_scanlines == 0;
  if (need == 0 || bad_cfg || arena == nullptr) {
    *status = Status::kBadArgument;
    return nullptr;
  }
  if (reinterpret_cast<std::uintptr_t>(arena) % kArenaAlignment != 0) {
    *status = Status::kMisaligned;
    return nullptr;
  }
  if (bytes < need) {
    *status = Status::kBufferTooSmall;
    return nullptr;
  }
  const Layout l = Impl::layout(b);
  auto* base = static_cast<unsigned char*>(arena);
  auto* self = new (base) Simplifier();
  Impl* im = new (base + l.impl) Impl();
  self->impl_ = im;
  im->cfg = cfg;
  im->bud = b;
  im->emit = emit;
  im->emit_ctx = emit_ctx;
  im->bytes_in_use = need;
  im->rng = Rng(cfg.seed);
  im->ax_t = cfg.travel_axis;
  im->ax_b = (cfg.travel_axis + 1u) % 3u;
  im->ax_c = (cfg.travel_axis + 2u) % 3u;
  if (im->ax_b > im->ax_c) std::swap(im->ax_b, im->ax_c);

  const std::uint32_t slots = hash_slots_for(b.live_cells);
  im->hash = carve<std::uint32_t>(base + l.hash);
  im->hash_mask = slots - 1;
  std::fill(im->hash, im->hash + slots, kNone);
  im->cells = carve<Cell>(base + l.cells);
  for (std::uint32_t i = 0; i < b.live_cells; ++i) {
    im->cells[i] = Cell{};
    im->cells[i].next = (i + 1 < b.live_cells) ? i + 1 : kNone;
    im->cells[i].prev = kNone;
  }
  im->free_cell = 0;
  im->n_chunks = (b.window_points + kChunkPoints - 1) / kChunkPoints;
  im->chunks = carve<Chunk>(base + l.chunks);
  for (std::uint32_t i = 0; i < im->n_chunks; ++i) im->chunks[i].next = (i + 1 < im->n_chunks) ? i + 1 : kNone;
  im->free_chunk = 0;
  im->slab_head = carve<std::uint32_t>(base + l.slabs);
  std::fill(im->slab_head, im->slab_head + b.travel_slabs, kNone);
  im->slab_tail = carve<std::uint32_t>(base + l.tails);
  std::fill(im->slab_tail, im->slab_tail + b.travel_slabs, kNone);
  im->ages = carve<AgeEntry>(base + l.ages);
  im->calib = carve<Point>(base + l.calib);
  im->calib_lines = carve<std::uint32_t>(base + l.calib_lines);
  im->calib_lines[0] = 0;
  im->calib_headers = carve<ScanlineHeader>(base + align_up(l.calib_lines + sizeof(std::uint32_t) * (b.calib_points ? 1025u : 1u), 16));
  im->scratch = carve<Point>(base + l.scratch);
  im->out = carve<Point>(base + l.out);
  im->point_slot = carve<std::uint32_t>(base + l.slots);
  im->pick_bits = carve<std::uint64_t>(base + l.bits);
  im->chunk_tab = carve<std::uint32_t>(base + l.chunk_tab);
  im->subs = carve<SubCube>(base + l.subs);
  im->sub_mask = sub_slots_for(b.points_per_cell) - 1;
  for (std::uint32_t i = 0; i <= im->sub_mask; ++i) im->subs[i] = SubCube{0, 0, 0, 0, 0, 0, 0, 0};
  if (cfg.cell_mm > 0.0f) im->set_cell(cfg.cell_mm);
  *status = Status::kOk;
  return self;
}

Status Simplifier::push(const Scanline& line) noexcept {
  Impl& m = *impl_;
  if (line.count != 0 && line.points == nullptr) return Status::kBadArgument;
  ++m.st.scanlines;
  m.st.points_in += line.count;
  std::size_t n = line.count;
  if (n > m.bud.max_scanline) {
    ++m.st.scanlines_oversize;
    m.st.rejected_budget += n - m.bud.max_scanline;
    n = m.bud.max_scanline;
  }
  if (!m.dv.calibrated) {
    m.calib_take(line, n);
    return Status::kOk;
  }
  m.place(line.points, n);
  m.finish_aged();
  m.finish_due(kQuotaPerPoint * static_cast<std::int64_t>(n) + 1);
  return Status::kOk;
}

void Simplifier::set_target_keep(float target) noexcept {
  Impl& m = *impl_;
  if (!(target >= 0.0f)) target = 0.0f;
  if (target > 1.0f) target = 1.0f;
  // The rate controller pays back past error against the target; a new target starts that
  // integral afresh, so the kept rate follows the new value instead of the old debt.
  m.fin_kept = static_cast<std::uint64_t>(static_cast<double>(m.fin_points) * static_cast<double>(target));
  m.cfg.target_keep = target;
}

Status Simplifier::flush() noexcept {
  Impl& m = *impl_;
  if (!m.dv.calibrated && m.calib_line_n != 0) m.calibrate();
  if (m.dv.calibrated) m.finish_all();
  m.front_init = false;
  m.age_head = 0;
  m.age_count = 0;
  m.cache_cell = kNone;
  return Status::kOk;
}

const Stats& Simplifier::stats() const noexcept { return impl_->st; }
const Derived& Simplifier::derived() const noexcept { return impl_->dv; }
const Config& Simplifier::config() const noexcept { return impl_->cfg; }
std::size_t Simplifier::state_bytes() const noexcept { return impl_->bytes_in_use; }

bool Simplifier::self_check() const noexcept {
  const Impl& m = *impl_;
  if (!m.st.balanced()) return false;
  // Every live cell is in the hash table and in its slab list; stored points add up.
  std::uint64_t stored = m.calib_n;
  std::uint32_t live = 0;
  for (std::uint32_t s = 0; s < m.bud.travel_slabs; ++s) {
    std::uint32_t prev = kNone;
    for (std::uint32_t id = m.slab_head[s]; id != kNone; id = m.cells[id].next) {
      const Cell& c = m.cells[id];
      if (c.prev != prev) return false;
      if (c.next == kNone && m.slab_tail[s] != id) return false;
      if ((static_cast<std::uint64_t>(c.ti) & (m.bud.travel_slabs - 1u)) != s) return false;
      if (m.lookup(c.code) != id) return false;
      if (c.count > m.bud.points_per_cell || c.count > c.seen) return false;
      stored += c.count;
      ++live;
      prev = id;
      if (live > m.bud.live_cells) return false;
    }
  }
  if (live != m.live_cells || stored != m.st.live_points) return false;
  std::uint32_t in_hash = 0;
  for (std::uint32_t s = 0; s <= m.hash_mask; ++s) in_hash += m.hash[s] != kNone;
  return in_hash == live;
}

}  // namespace seamstream
