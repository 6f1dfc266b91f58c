// The cell window: the live sub-cubes of side d0 around the scan front, in fixed-capacity tables
// keyed by cell index (paper 000, Eqs. 1-5, made incremental; a cell gets its octree code when it
// leaves).
//
// It knows nothing of classification or reduction. It places points into cells (rejecting and
// counting what cannot be placed), tracks the scan front, hands out the slabs of cells that are
// due, and reports a full pool as a return value: the caller (the Simplifier) decides which cell to
// finish to make room and calls place() again. Tables live in an arena laid out by ArenaLayout.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/ring.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::window {

inline constexpr std::uint32_t kNone = 0xFFFFFFFFu;
inline constexpr std::uint32_t kChunkPoints = 16;
/// Largest window along travel: octree codes keep 21 bits of the travel index (octree::kLevels).
inline constexpr std::uint32_t kMaxSlabs = 1u << 21;
/// Travel indices are clamped to +-2^40 cells so that differences of two never overflow.
inline constexpr std::int64_t kTravelLimit = std::int64_t{1} << 40;

struct Chunk {
  Point pts[kChunkPoints];
  std::uint32_t next;
};

enum : std::uint8_t { kFollows = 1 };  // CellMarks::follows
/// CellMarks::flagged: kFlagged by any steep neighbour, kByLine too when that neighbour was part of a
/// line at its classification (it continued a steep cell of the slab behind, or touched one in its slab).
enum : std::uint8_t { kFlagged = 1, kByLine = 2 };

/// What the stages after the window write about a cell; zeroed when the cell is born, never read
/// by the window.
struct CellMarks {
  float curvature;            ///< |H| once classified (0 when not computed)
  float threshold;            ///< threshold in force when it was classified
  std::uint8_t classified;
  std::uint8_t own_steep;     ///< its own curvature was over the threshold (or the follow threshold)
  std::uint8_t flagged;       ///< a neighbour was steep (dilation): kFlagged, kByLine
  std::uint8_t follows;       ///< kFollows: a steep cell of the slab behind touches it (it is steep
                              ///< from classify::kFollowThreshold of the threshold)
};

struct Cell {
  std::uint64_t key;          ///< cell_key(ti, cj, ck), with octree::kFeatureBit on feature cells
  std::int64_t ti;            ///< travel index
  std::uint64_t born;         ///< points_in when its first point arrived
  std::uint32_t head, tail;   ///< chunk list
  std::uint32_t count;        ///< stored points
  std::uint32_t seen;         ///< received points (stored + subsampled away)
  std::uint32_t prev, next;   ///< slab list; next doubles as the free-list link
  std::uint32_t gen;          ///< incremented when the cell is released (age FIFO validity)
  std::int32_t cj, ck;        ///< cross indices
  CellMarks marks;
  /// The cell's box in float (travel, first cross, second cross; the cross sides stop at the
  /// volume's end), as the placing tests a point against it; empty (lo > hi) once released.
  float lo[3], hi[3];
  /// The cell a point leaving this one went to last (kNone: none yet). Consecutive scanlines cross
  /// the same cells in the same order, so it is where the next line's point leaving it goes too.
  std::uint32_t succ;
  /// Thinning (Config::flat_stream): the share of received points stored, in 1/65536 (0: every
  /// point is stored), from the hint of its cross cell (set_hint); thin_acc is the running phase.
  std::uint32_t thin_q;
  std::uint32_t thin_acc;
  /// Of a thinned cell: 1 when it is its column's turn to be fitted in full (it stored Hint::q_fit,
  /// enough for the fit); 0 when it may be re-checked by the plane screen only (it stored Hint::q).
  std::uint8_t thin_fit;
};

/// A hint for the cells born later at cross indices (cj, ck): store only q/65536 of their points
/// (0: all). Written by the stages after the window when a cell of (cj, ck) is finished; a new cell
/// takes it when the hint's cell lies at most kHintReach slabs behind it.
struct Hint {
  std::int64_t ti;
  std::int32_t cj, ck;
  std::uint16_t q;       ///< share a cell re-checked by the plane screen stores (0: all)
  std::uint16_t q_fit;   ///< share a cell fitted in full stores (0: all)
  std::uint8_t run;      ///< the window's: thinned cells born since the last one with thin_fit
  std::uint8_t passed;   ///< the classifier's: cells passed by the screen since the last full fit
  std::uint16_t pad;
  float ref;             ///< the classifier's: off-plane variance of the last cell fitted flat (0: none)
};
/// A thinned cell in kFitEvery of a column is fitted in full (Cell::thin_fit); the others may be
/// re-checked by the plane screen only.
inline constexpr std::uint32_t kFitEvery = 4;
inline constexpr std::int64_t kHintReach = 4;
inline constexpr std::uint32_t kThinOne = 65536;

/// The hash key of cell (ti, cj, ck): the low 21 bits of each index side by side (travel on top),
/// the same cells as the octree code tells apart (octree::encode keeps the same bits), at a few
/// instructions instead of the code's bit interleaving, which the per-point path paid every time a
/// scanline entered a cell.
constexpr std::uint64_t cell_key(std::int64_t ti, std::int64_t cj, std::int64_t ck) noexcept {
  constexpr std::uint64_t m = (std::uint64_t{1} << 21) - 1u;
  return (static_cast<std::uint64_t>(ti) & m) << 42 | (static_cast<std::uint64_t>(cj) & m) << 21 |
         (static_cast<std::uint64_t>(ck) & m);
}

/// The capacities the window takes from the Budget.
struct WindowBudget {
  std::uint32_t live_cells;
  std::uint32_t points_per_cell;
  std::uint32_t window_points;
  std::uint32_t travel_slabs;   ///< power of two, at most kMaxSlabs
  bool ages;                    ///< keep the age FIFO (max_cell_age_points > 0)
  std::uint32_t hint_slots = 0; ///< thinning hints (power of two; 0: no thinning)
};

/// Rejections the window counts while placing (added to, never reset).
struct PlaceCounters {
  std::uint64_t nonfinite = 0;
  std::uint64_t outside = 0;
  std::uint64_t late = 0;
  std::uint64_t subsampled = 0;    ///< points dropped by the reservoir of a full cell (represented)
  std::uint64_t thinned = 0;       ///< points of thinned cells not stored (represented)
};

/// Why place() stopped before the end.
struct PlaceResult {
  std::size_t done;         ///< points consumed
  bool pool_full;           ///< done < n: a cell or chunk was needed and the pool was empty
  std::uint32_t protect;    ///< the cell being appended to (do not finish it), or kNone
};

/// Read-only view of a cell's stored points, by index, without copying them.
class CellPoints {
 public:
  CellPoints(const Chunk* chunks, const std::uint32_t* table, std::uint32_t n) noexcept
      : chunks_(chunks), table_(table), n_(n) {}
  std::uint32_t size() const noexcept { return n_; }
  const Point& operator[](std::uint32_t i) const noexcept { return chunks_[table_[i / kChunkPoints]].pts[i % kChunkPoints]; }
  /// Points [c kChunkPoints, min(n, (c + 1) kChunkPoints)) in one run.
  const Point* chunk(std::uint32_t c) const noexcept { return chunks_[table_[c]].pts; }

 private:
  const Chunk* chunks_;
  const std::uint32_t* table_;
  std::uint32_t n_;
};

class CellWindow {
 public:
  /// Lays out (and with a base, places) the tables.
  void layout(ArenaLayout& a, const WindowBudget& b) noexcept;
  /// Clears the tables; call once after layout() with a base.
  void init(std::uint64_t seed) noexcept;

  // -- Geometry ----------------------------------------------------------------------------------
  /// Cell side and the travel axis (0 x, 1 y, 2 z); the cross axes are the other two in order.
  void set_cell(float d0, unsigned travel_axis) noexcept;
  /// Cross volume [min, max) per cross axis; at most 2^21 cells wide (the rest is outside).
  void set_cross_volume(const double lo[2], const double hi[2]) noexcept;
  bool has_volume() const noexcept { return volume_ready_; }
  float cell_mm() const noexcept { return d0_; }
  unsigned travel_axis() const noexcept { return ax_t_; }
  unsigned cross_axis(int a) const noexcept { return a == 0 ? ax_b_ : ax_c_; }
  std::int64_t cross_cells(int a) const noexcept { return cross_cells_[a]; }
  /// Travel index of a coordinate: floor(v / d0), clamped to +-kTravelLimit.
  std::int64_t travel_index(float v) const noexcept;
  /// Corner of a cell, per point axis, in double.
  void corner(const Cell& c, double o[3]) const noexcept;

  // -- Front and slabs ---------------------------------------------------------------------------
  /// Moves the front to the trailing travel index of a new scanline (never backwards). The first
  /// call opens the window margin + 1 slabs behind it. Returns true when front - margin is more
  /// than half the window ahead of the base: the caller must finish everything, then rebase().
  bool advance_front(std::int64_t ti, std::int64_t margin) noexcept;
  void rebase(std::int64_t ti) noexcept;
  std::int64_t front() const noexcept { return front_; }
  /// The base: lowest slab that may hold live cells (the window's origin).
  std::int64_t base() const noexcept { return base_; }
  void set_base(std::int64_t t) noexcept { base_ = t; }
  /// Points before this slab are late (rejected): the stages have closed it.
  std::int64_t closed() const noexcept { return closed_; }
  void set_closed(std::int64_t t) noexcept;
  std::uint32_t slabs() const noexcept { return bud_.travel_slabs; }
  /// First live cell of slab ti (kNone when empty); then next(id).
  std::uint32_t first(std::int64_t ti) const noexcept { return slab_head_[slot(ti)]; }
  std::uint32_t next(std::uint32_t id) const noexcept { return cells_[id].next; }
  /// Forgets the front (end of scan): the next scanline opens a new window.
  void reset_front() noexcept;

  // -- Cells -------------------------------------------------------------------------------------
  Cell& cell(std::uint32_t id) noexcept { return cells_[id]; }
  const Cell& cell(std::uint32_t id) const noexcept { return cells_[id]; }
  std::uint32_t live() const noexcept { return live_; }
  std::uint32_t peak_live() const noexcept { return peak_live_; }
  std::uint64_t live_points() const noexcept { return live_points_; }
  /// Points placed from now on go to the feature cells of their cubes (codes with
  /// octree::kFeatureBit), or back to the plain ones. O(1).
  void set_feature_cells(bool on) noexcept;
  /// Live cell with this key (cell_key, with octree::kFeatureBit for a feature cell), or kNone.
  /// O(1) expected.
  std::uint32_t lookup(std::uint64_t key) const noexcept;
  /// Live plain cell (ti, cj, ck), or kNone.
  std::uint32_t find(std::int64_t ti, std::int64_t cj, std::int64_t ck) const noexcept { return lookup(cell_key(ti, cj, ck)); }
  /// The cell's octree code (paper 000, Eq. 5), with octree::kFeatureBit on a feature cell.
  static std::uint64_t code(const Cell& c) noexcept;
  /// Places points into cells from `points_in` on (the born stamp of new cells). Stops early when
  /// a cell or chunk is needed and its pool is empty. O(n).
  PlaceResult place(const Point* pts, std::size_t n, std::uint64_t points_in, PlaceCounters& k) noexcept;
  /// When place() stopped for a chunk and none can be freed: p goes into the reservoir of the
  /// cell being appended to (counted as subsampled). O(points_per_cell / 16).
  void squeeze(const Point& p, PlaceCounters& k) noexcept;
  /// A view of the cell's stored points, valid until the cell is released.
  CellPoints points(std::uint32_t id) noexcept;
  /// Copies the cell's stored points to dst (Budget::points_per_cell entries), releases the cell
  /// and returns the number copied. O(points).
  std::uint32_t release(std::uint32_t id, Point* dst) noexcept;

  // -- Thinning hints (Config::flat_stream) ------------------------------------------------------
  /// Cells born from now on at (cj, ck) within kHintReach slabs after ti store q/kThinOne of their
  /// points (q 0 or >= kThinOne: all). Direct-mapped: a later hint of another cross cell in the same
  /// slot replaces it. No-op without hint slots. O(1).
  /// q_fit: the share of the column's cell that is fitted in full (every kFitEvery-th thinned
  /// cell); q: the others'. A hint of the same (cj, ck) keeps its run, passed and ref.
  void set_hint(std::int64_t ti, std::int32_t cj, std::int32_t ck, std::uint32_t q, std::uint32_t q_fit) noexcept;
  /// The hint of (cj, ck), or nullptr when its slot holds another cross cell's or none (the
  /// classifier's passed and ref are written through it).
  Hint* hint_at(std::int32_t cj, std::int32_t ck) noexcept;
  bool thinning() const noexcept { return hints_ != nullptr; }

  // -- Age FIFO (latency bound) ------------------------------------------------------------------
  /// The oldest live cell born before `born_before`, removed from the FIFO; kNone when none.
  /// Amortised O(1).
  std::uint32_t pop_aged(std::uint64_t born_before) noexcept;
  void clear_ages() noexcept { ages_.clear(); }

  /// Checks the tables' invariants (for tests). O(capacity).
  bool self_check() const noexcept;

 private:
  struct AgeEntry {
    std::uint32_t id, gen;
  };
  std::uint32_t slot(std::int64_t ti) const noexcept {
    return static_cast<std::uint32_t>(static_cast<std::uint64_t>(ti) & (bud_.travel_slabs - 1u));
  }
  std::uint32_t hash_slot(std::uint64_t key) const noexcept;
  std::uint32_t hint_slot(std::int32_t cj, std::int32_t ck) const noexcept;
  void hash_insert(std::uint32_t id) noexcept;
  void hash_erase(std::uint64_t key) noexcept;
  std::uint32_t create(std::uint64_t key, std::int64_t ti, std::int32_t cj, std::int32_t ck, std::uint64_t born) noexcept;
  void push_age(std::uint32_t id) noexcept;
  template <unsigned T, bool Thin>
  struct PlaceRun;  // place_loop's run of points into the cached cell (cell_window.cpp)
  /// Wide: runs inside the cached cell are tested and stored four points at a time (the AVX2 build).
  template <unsigned T, bool Thin, bool Wide = false>
  PlaceResult place_loop(const Point* pts, std::size_t n, std::uint64_t points_in, PlaceCounters& k) noexcept;
  /// release()'s steps; Wide: full chunks copied by 32-byte moves (the AVX2 build).
  template <bool Wide>
  std::uint32_t release_steps(std::uint32_t id, Point* dst) noexcept;
  std::uint32_t release_avx2(std::uint32_t id, Point* dst) noexcept;
  /// place_loop built for AVX2 (x86-64, chosen at run time: core/lanes.hpp).
  template <unsigned T, bool Thin>
  PlaceResult place_loop_avx2(const Point* pts, std::size_t n, std::uint64_t points_in, PlaceCounters& k) noexcept;
  template <unsigned T>
  PlaceResult place_axis(const Point* pts, std::size_t n, std::uint64_t points_in, PlaceCounters& k) noexcept;
  /// Finds or creates cell (ti, cj, ck) and makes it the cached one, the successor of `from`
  /// (kNone: none); false when the pool is empty.
  bool open_cell(std::int64_t ti, std::int32_t cj, std::int32_t ck, std::uint64_t born, std::uint32_t from) noexcept;
  /// The float box of a new cell (Cell::lo, Cell::hi).
  void set_box(Cell& c) const noexcept;
  /// Stores p in the cached cell; false when a chunk is needed and none is free.
  bool append(const Point& p, PlaceCounters& k) noexcept;

  WindowBudget bud_{};
  std::uint32_t* hash_ = nullptr;
  std::uint32_t hash_mask_ = 0;
  Cell* cells_ = nullptr;
  std::uint32_t free_cell_ = kNone;
  std::uint32_t live_ = 0, peak_live_ = 0;
  std::uint64_t live_points_ = 0;
  Chunk* chunks_ = nullptr;
  std::uint32_t n_chunks_ = 0;
  std::uint32_t free_chunk_ = kNone;
  std::uint32_t* chunk_tab_ = nullptr;   // one cell's chunk ids, for CellPoints
  std::uint32_t* slab_head_ = nullptr;
  std::uint32_t* slab_tail_ = nullptr;
  Hint* hints_ = nullptr;
  std::uint32_t hint_mask_ = 0;
  Ring<AgeEntry> ages_;  // cells in the order they were born, for the age limit
  std::uint32_t age_cap_ = 0;
  Rng rng_{1};   // reservoir sampling in full cells

  float d0_ = 0.0f, inv_d0_ = 0.0f;
  // 1 / d0 in double, for the cross indices: their origin lies 2^20 cells off the scan, where the
  // float reciprocal's rounding moved the index path's cell sides by up to 1/16 of a cell from the
  // boxes the placing tests (until 3146a8e, 2026-12-22).
  double inv_d0d_ = 0.0;
  unsigned ax_t_ = 0, ax_b_ = 1, ax_c_ = 2;
  double cross_lo_[2] = {0, 0};
  double cross_span_[2] = {0, 0};        // (hi - lo) / d0: the exact limit of the scaled coordinate
  std::int64_t cross_cells_[2] = {0, 0};  // ceil of the span: cells that hold part of the volume
  bool volume_ready_ = false;

  bool front_init_ = false;
  std::int64_t front_ = 0, base_ = 0, closed_ = 0;

  std::uint64_t code_bit_ = 0;  // octree::kFeatureBit while feature points are placed

  // The cell the last point went to (its indices and box are the Cell's).
  std::uint32_t cache_ = kNone;
};

}  // namespace seamstream::window
