#include "seamstream/split_simplifier.hpp"

#include <atomic>
#include <cstring>
#include <new>

#include "seamstream/core/point_channel.hpp"
#include "seamstream/core/ring.hpp"

namespace seamstream {

namespace {

constexpr std::uint32_t kMaxLanes = 16;

enum class InKind : std::uint8_t { kLine = 0, kFinish };
enum class OutKind : std::uint8_t { kCell = 0, kEndLine, kEndScan };

struct InRec {
  std::uint32_t start;
  std::uint32_t count;
  InKind kind;
  ScanlineHeader header;
  const Point* borrowed;  // push_borrowed: the caller's points (count of them), none in the pool
  std::uint32_t borrowed_count;
};

struct OutRec {
  std::uint32_t start;
  std::uint32_t count;
  OutKind kind;
  CellInfo cell;
};

// A processor's pause while a lane waits for the merger without a wait hook.
inline void relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__) || (defined(__ARM_ARCH) && __ARM_ARCH >= 7)
  __asm__ __volatile__("yield");
#endif
}

// `count` objects of T at T's own alignment (above the arena's 16 for the channels' atomics).
template <class T>
T* take_aligned(ArenaLayout& a, std::size_t count) noexcept {
  unsigned char* p = a.take<unsigned char>(sizeof(T) * count + alignof(T));
  return p == nullptr ? nullptr : static_cast<T*>(align_up(static_cast<void*>(p), alignof(T)));
}

struct SplitState;

struct SplitLane {
  PointChannel<InRec> in;
  PointChannel<OutRec> out;
  Simplifier* sim = nullptr;
  SplitState* owner = nullptr;
  std::uint32_t index = 0;
  bool merge_waiting = false;  // the claimer's: the stepping thread is the merger (merges while out is full)
  // Who steps the lane: 0 free, 1 claimed. exchange(1, acquire) takes it, store(0, release) gives it
  // back, so everything one owner did to sim, in's consumer end and out's producer end happens
  // before the next owner's step. On its own line: the two stepping threads write it, not the channels.
  alignas(64) std::atomic<std::uint32_t> claim{0};
};

static_assert(std::atomic<std::uint32_t>::is_always_lock_free, "the lane claim needs a lock-free 32-bit atomic");

struct SplitState {
  SplitBudget sb;
  SplitHooks hooks;
  EmitFn emit = nullptr;
  void* emit_ctx = nullptr;
  SplitLane* lanes = nullptr;
  std::uint32_t n = 0;
  Ring<std::uint8_t> order;  // producer and merger (one thread): whose input is merged next
  bool finishing = false;
  std::uint32_t finish_sent = 0;
  std::uint32_t scans_left = 0;  // lanes whose end of scan the merge has not passed yet
  bool merging = false;
  std::uint32_t emitting_lane = 0;
  std::uint64_t lines_refused = 0, points_refused = 0;
  std::uint64_t merged = 0;
  std::size_t bytes = 0;
  // step_any(kLane)'s first lane, round robin (relaxed: a hint); on its own line, away from the merger's fields.
  alignas(64) std::atomic<std::uint32_t> next_lane{0};

  void hook(SplitPoint p, std::uint32_t lane) const noexcept {
    if (hooks.hook != nullptr) hooks.hook(hooks.ctx, p, lane);
  }
  void wait(std::uint32_t lane) const noexcept {
    if (hooks.wait != nullptr) hooks.wait(hooks.ctx, lane);
    else relax();
  }

  // Lane thread: one record into the lane's output, waiting for room (a merger's step merges meanwhile).
  void put(SplitLane& l, OutKind kind, const CellInfo* cell, const Point* pts, std::size_t count) noexcept {
    Point* dst;
    while ((dst = l.out.reserve(count)) == nullptr)
      if (!l.merge_waiting || merge() != Status::kOk) wait(l.index);
    if (count) std::memcpy(dst, pts, count * sizeof(Point));
    OutRec r{};
    r.kind = kind;
    if (cell != nullptr) r.cell = *cell;
    l.out.commit(r, count);
  }

  Status push(const Scanline& line, bool borrow) noexcept;
  Status merge() noexcept;
  bool try_claim(SplitLane& l) noexcept {
    return l.claim.load(std::memory_order_relaxed) == 0 && l.claim.exchange(1, std::memory_order_acquire) == 0;
  }
  static void unclaim(SplitLane& l) noexcept { l.claim.store(0, std::memory_order_release); }
  Status step_claimed(SplitLane& l, bool merger) noexcept;

  static void on_emit(void* ctx, const Point* pts, std::size_t n, const CellInfo& cell) {
    auto* l = static_cast<SplitLane*>(ctx);
    SplitState& m = *l->owner;
    const std::size_t cap = l->out.point_capacity();
    std::size_t at = 0;
    do {  // a cell above the channel's points (never with out_points >= points_per_cell) goes in pieces
      const std::size_t k = n - at < cap ? n - at : cap;
      m.put(*l, OutKind::kCell, &cell, pts + at, k);
      m.hook(SplitPoint::kCellOut, l->index);
      at += k;
    } while (at < n);
  }
};

}  // namespace

struct SplitSimplifier::Impl : SplitState {};

namespace {

struct Layout {
  unsigned char* self;
  void* impl;
  SplitLane* lanes;
  unsigned char* sims[kMaxLanes];
  InRec* in_recs[kMaxLanes];
  Point* in_pts[kMaxLanes];
  OutRec* out_recs[kMaxLanes];
  Point* out_pts[kMaxLanes];
  std::uint8_t* order;
  std::size_t order_cap;
  std::size_t sim_bytes;
  std::size_t bytes;
};

bool valid(const Config& cfg, const Budget& b, const SplitBudget& s, std::size_t* sim_bytes) noexcept {
  *sim_bytes = Simplifier::required_bytes(cfg, b);
  return *sim_bytes != 0 && s.lanes >= 1 && s.lanes <= kMaxLanes && s.in_lines >= 1 && s.out_cells >= 1 &&
         s.in_points >= b.max_scanline && s.out_points >= b.points_per_cell && s.out_points >= 1 &&
         s.in_points <= PointChannel<InRec>::kMaxPoints && s.out_points <= PointChannel<OutRec>::kMaxPoints;
}

Layout lay_out(void* base, std::size_t sim_bytes, const SplitBudget& s) noexcept {
  ArenaLayout a(base);
  Layout L{};
  L.sim_bytes = sim_bytes;
  L.self = a.take<unsigned char>(sizeof(SplitSimplifier));
  L.impl = take_aligned<SplitState>(a, 1);  // its own alignment (the round-robin counter's line)
  L.lanes = take_aligned<SplitLane>(a, s.lanes);
  for (std::uint32_t i = 0; i < s.lanes; ++i) {
    L.sims[i] = a.take<unsigned char>(sim_bytes);
    L.in_recs[i] = a.take<InRec>(s.in_lines);
    L.in_pts[i] = a.take<Point>(s.in_points);
    L.out_recs[i] = a.take<OutRec>(s.out_cells);
    L.out_pts[i] = a.take<Point>(s.out_points);
  }
  // Inputs pushed but not merged, a lane: in its input, in its step, or marked in its output.
  L.order_cap = static_cast<std::size_t>(s.lanes) * (std::size_t{s.in_lines} + s.out_cells + 2);
  L.order = a.take<std::uint8_t>(L.order_cap);
  L.bytes = a.bytes();
  return L;
}

}  // namespace

std::size_t SplitSimplifier::required_bytes(const Config& cfg, const Budget& budget, const SplitBudget& split) noexcept {
  std::size_t sim_bytes = 0;
  if (!valid(cfg, budget, split, &sim_bytes)) return 0;
  return lay_out(nullptr, sim_bytes, split).bytes;
}

SplitSimplifier* SplitSimplifier::create(const Config& cfg, const Budget& budget, const SplitBudget& split, void* arena,
                                         std::size_t bytes, EmitFn emit, void* emit_ctx, const SplitHooks& hooks,
                                         Status* status) noexcept {
  Status dummy;
  Status& st = status != nullptr ? *status : dummy;
  std::size_t sim_bytes = 0;
  if (!valid(cfg, budget, split, &sim_bytes) || emit == nullptr) {
    st = Status::kBadArgument;
    return nullptr;
  }
  if (arena == nullptr || !arena_aligned(arena)) {
    st = arena == nullptr ? Status::kBadArgument : Status::kMisaligned;
    return nullptr;
  }
  const Layout L = lay_out(arena, sim_bytes, split);
  if (bytes < L.bytes) {
    st = Status::kBufferTooSmall;
    return nullptr;
  }
  auto* self = new (L.self) SplitSimplifier();
  Impl* m = new (L.impl) Impl();
  self->impl_ = m;
  m->sb = split;
  m->hooks = hooks;
  m->emit = emit;
  m->emit_ctx = emit_ctx;
  m->n = split.lanes;
  m->lanes = L.lanes;
  m->bytes = L.bytes;
  m->order.reset(L.order, L.order_cap);
  for (std::uint32_t i = 0; i < split.lanes; ++i) {
    SplitLane* l = new (&L.lanes[i]) SplitLane();
    l->owner = m;
    l->index = i;
    l->in.reset(L.in_recs[i], split.in_lines, L.in_pts[i], split.in_points);
    l->out.reset(L.out_recs[i], split.out_cells, L.out_pts[i], split.out_points);
    l->sim = Simplifier::create(cfg, budget, L.sims[i], sim_bytes, &SplitState::on_emit, l, &st);
    if (l->sim == nullptr) return nullptr;
  }
  st = Status::kOk;
  return self;
}

Status SplitSimplifier::push(const Scanline& line) noexcept { return impl_->push(line, false); }
Status SplitSimplifier::push_borrowed(const Scanline& line) noexcept { return impl_->push(line, true); }

Status SplitState::push(const Scanline& line, bool borrow) noexcept {
  SplitState& m = *this;
  if (m.merging) return Status::kBadState;
  if (m.finishing) {
    if (m.scans_left != 0 || m.finish_sent != m.n) return Status::kBadState;
    m.finishing = false;  // the merge is done: a new scan
  }
  if ((line.points == nullptr && line.count != 0) || line.count > m.sb.in_points) {
    ++m.lines_refused;
    m.points_refused += line.count;
    return Status::kBadArgument;
  }
  const std::uint32_t lane = line.header.sensor_id % m.n;
  SplitLane& l = m.lanes[lane];
  if (m.order.full()) return Status::kOutputFull;
  const std::size_t copied = borrow ? 0 : line.count;
  Point* dst = l.in.reserve(copied);
  if (dst == nullptr) return Status::kOutputFull;
  if (copied) std::memcpy(dst, line.points, copied * sizeof(Point));
  InRec r{};
  r.kind = InKind::kLine;
  r.header = line.header;
  r.borrowed = borrow ? line.points : nullptr;
  r.borrowed_count = borrow ? static_cast<std::uint32_t>(line.count) : 0;
  l.in.commit(r, copied);
  (void)m.order.push(static_cast<std::uint8_t>(lane));
  m.hook(SplitPoint::kPushed, lane);
  return Status::kOk;
}

Status SplitSimplifier::finish() noexcept {
  Impl& m = *impl_;
  if (m.merging) return Status::kBadState;
  if (!m.finishing) {
    m.finishing = true;
    m.finish_sent = 0;
    m.scans_left = m.n;
  }
  for (; m.finish_sent < m.n; ++m.finish_sent) {
    SplitLane& l = m.lanes[m.finish_sent];
    if (m.order.full() || l.in.reserve(0) == nullptr) return Status::kOutputFull;
    InRec r{};
    r.kind = InKind::kFinish;
    l.in.commit(r, 0);
    (void)m.order.push(static_cast<std::uint8_t>(m.finish_sent));
    m.hook(SplitPoint::kPushed, m.finish_sent);
  }
  return Status::kOk;
}

Status SplitSimplifier::step(std::uint32_t lane) noexcept {
  Impl& m = *impl_;
  if (lane >= m.n) return Status::kBadArgument;
  SplitLane& l = m.lanes[lane];
  if (!m.try_claim(l)) return Status::kEmpty;  // another thread is stepping it
  const Status st = m.step_claimed(l, false);
  SplitState::unclaim(l);
  return st;
}

Status SplitSimplifier::step_any(StepAs as, std::uint32_t* stepped) noexcept {
  Impl& m = *impl_;
  const bool merger = as == StepAs::kMerger;
  std::uint32_t first = 0;
  if (!merger) {
    first = m.next_lane.fetch_add(1, std::memory_order_relaxed) % m.n;
  } else {
    (void)m.merge();  // what is ready goes first, so the merge's next input is one not stepped yet
    if (const std::uint8_t* front = m.order.peek()) first = *front;  // the lane the merge waits for
  }
  for (std::uint32_t k = 0; k < m.n; ++k) {
    const std::uint32_t i = (first + k) % m.n;
    SplitLane& l = m.lanes[i];
    if (!m.try_claim(l)) continue;
    const Status st = m.step_claimed(l, merger);
    SplitState::unclaim(l);
    if (st == Status::kOk) {
      if (stepped != nullptr) *stepped = i;
      return st;
    }
  }
  return Status::kEmpty;
}

// The caller holds l's claim.
Status SplitState::step_claimed(SplitLane& l, bool merger) noexcept {
  SplitState& m = *this;
  m.hook(SplitPoint::kStepIn, l.index);
  const Point* pts = nullptr;
  const InRec* r = l.in.peek(&pts);
  if (r == nullptr) return Status::kEmpty;
  l.merge_waiting = merger;
  OutKind end = OutKind::kEndLine;
  if (r->kind == InKind::kLine) {
    Scanline s;
    s.header = r->header;
    s.points = r->borrowed != nullptr ? r->borrowed : pts;
    s.count = r->borrowed != nullptr ? r->borrowed_count : r->count;
    (void)l.sim->push(s);  // the only refusals (null points, re-entry) cannot happen here
  } else {
    (void)l.sim->flush();
    end = OutKind::kEndScan;
  }
  m.put(l, end, nullptr, nullptr, 0);
  l.in.pop();
  return Status::kOk;
}

Status SplitSimplifier::poll() noexcept { return impl_->merge(); }

Status SplitState::merge() noexcept {
  SplitState& m = *this;
  if (m.merging) return Status::kBadState;
  m.merging = true;
  bool any = false;
  for (const std::uint8_t* lane; (lane = m.order.peek()) != nullptr;) {
    SplitLane& l = m.lanes[*lane];
    const Point* pts = nullptr;
    const OutRec* r = l.out.peek(&pts);
    if (r == nullptr) break;
    any = true;
    if (r->kind == OutKind::kCell) {
      m.emitting_lane = *lane;
      m.emit(m.emit_ctx, pts, r->count, r->cell);
      m.hook(SplitPoint::kPolled, *lane);
    } else {
      if (r->kind == OutKind::kEndScan && m.scans_left > 0) --m.scans_left;
      ++m.merged;
      (void)m.order.pop();
    }
    l.out.pop();
  }
  m.merging = false;
  return any ? Status::kOk : Status::kEmpty;
}

bool SplitSimplifier::done() const noexcept {
  return impl_->finishing && impl_->finish_sent == impl_->n && impl_->scans_left == 0;
}
std::uint64_t SplitSimplifier::merged_inputs() const noexcept { return impl_->merged; }
std::uint32_t SplitSimplifier::emitting_lane() const noexcept { return impl_->emitting_lane; }
std::uint32_t SplitSimplifier::lanes() const noexcept { return impl_->n; }
const Stats& SplitSimplifier::stats(std::uint32_t lane) const noexcept {
  return impl_->lanes[lane < impl_->n ? lane : 0].sim->stats();
}
const Derived& SplitSimplifier::derived(std::uint32_t lane) const noexcept {
  return impl_->lanes[lane < impl_->n ? lane : 0].sim->derived();
}
std::uint64_t SplitSimplifier::lines_refused() const noexcept { return impl_->lines_refused; }
std::uint64_t SplitSimplifier::points_refused() const noexcept { return impl_->points_refused; }
std::size_t SplitSimplifier::state_bytes() const noexcept { return impl_->bytes; }

Stats SplitSimplifier::total_stats() const noexcept {
  Stats t;
  for (std::uint32_t i = 0; i < impl_->n; ++i) {
    const Stats& s = impl_->lanes[i].sim->stats();
    t.points_in += s.points_in;
    t.kept_flat += s.kept_flat;
    t.kept_steep += s.kept_steep;
    t.represented += s.represented;
    t.rejected_nonfinite += s.rejected_nonfinite;
    t.rejected_outside += s.rejected_outside;
    t.rejected_late += s.rejected_late;
    t.rejected_budget += s.rejected_budget;
    t.live_points += s.live_points;
    t.scanlines += s.scanlines;
    t.scanlines_oversize += s.scanlines_oversize;
    t.cells_flat += s.cells_flat;
    t.cells_steep += s.cells_steep;
    t.cells_sparse += s.cells_sparse;
    t.cells_neighbourhood += s.cells_neighbourhood;
    t.floor_cells += s.floor_cells;
    t.forced_finishes += s.forced_finishes;
    t.aged_finishes += s.aged_finishes;
    t.cell_overflow_points += s.cell_overflow_points;
    t.front_jumps += s.front_jumps;
    t.reversals += s.reversals;
    t.peak_live_cells += s.peak_live_cells;
    t.peak_live_points += s.peak_live_points;
    t.features_edge += s.features_edge;
    t.features_ridge += s.features_ridge;
    t.features_potential += s.features_potential;
  }
  return t;
}

}  // namespace seamstream
