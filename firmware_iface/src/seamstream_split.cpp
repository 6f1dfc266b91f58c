// C ABI over two cores (seamstream_split.h): core 0 copies scanlines into a PointChannel (an SPSC
// ring of entries and a pool of points; no atomic wider than 32 bits on a 32-bit target) in the
// caller's memory, core 1 takes them through an ss_instance.
#include "seamstream/seamstream_split.h"

#include <atomic>
#include <cstdint>
#include <cstring>
#include <new>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/point_channel.hpp"
#include "seamstream/core/types.hpp"

namespace ss = seamstream;

namespace {

constexpr std::uint32_t kMagic = 0x53535032u;  // "SSP2"
constexpr std::uint32_t kMaxRingLines = 65536;
constexpr std::uint32_t kMaxRingPoints = 1u << 30;

enum class Kind : std::uint32_t { kLine = 0, kFlush };

struct Entry {
  std::uint32_t start;  // set by the channel
  std::uint32_t count;  // set by the channel
  Kind kind;
  ss_scanline_header header;
};

// Each core's counters on a cache line of their own (no false sharing between the cores).
struct alignas(64) Core0Counts {
  std::uint64_t lines_in = 0, points_in = 0, flushes_in = 0, ring_full = 0, lines_refused = 0, points_refused = 0;
};
struct alignas(64) Core1Counts {
  std::uint64_t lines_stepped = 0, flushes_stepped = 0, step_output_full = 0;
};

static_assert(kMaxRingPoints == ss::PointChannel<Entry>::kMaxPoints, "the ring's pool limit is the channel's");

bool valid_budget(const ss_budget* bud, const ss_split_budget* sb) {
  return bud != nullptr && sb != nullptr && sb->ring_lines >= 1 && sb->ring_lines <= kMaxRingLines &&
         sb->ring_points >= bud->max_scanline && sb->ring_points <= kMaxRingPoints;
}

}  // namespace

struct ss_split {
  std::uint32_t magic = 0;
  ss_instance* inst = nullptr;
  ss::PointChannel<Entry> ring;
  Core0Counts c0;
  Core1Counts c1;
};

namespace {

struct Layout {
  unsigned char* self;
  Entry* entries;
  ss::Point* points;
  unsigned char* inst;
  std::size_t inst_bytes;
  std::size_t bytes;
};

// The split (at its own 64-byte alignment), the ring's entries and points, then the instance.
Layout lay_out(void* base, const ss_split_budget& sb, std::size_t inst_bytes) {
  ss::ArenaLayout a(base);
  Layout L{};
  unsigned char* raw = a.take<unsigned char>(sizeof(ss_split) + alignof(ss_split));
  L.self = raw == nullptr ? nullptr : static_cast<unsigned char*>(ss::align_up(static_cast<void*>(raw), alignof(ss_split)));
  L.entries = a.take<Entry>(sb.ring_lines);
  L.points = a.take<ss::Point>(sb.ring_points);
  L.inst = a.take<unsigned char>(inst_bytes);
  L.inst_bytes = inst_bytes;
  L.bytes = a.bytes();
  return L;
}

bool valid(const ss_split* sp) { return sp != nullptr && sp->magic == kMagic; }

}  // namespace

extern "C" {

void ss_split_default_budget(const ss_budget* bud, ss_split_budget* out) {
  if (out == nullptr) return;
  out->ring_lines = 4;
  out->ring_points = 4u * (bud != nullptr ? bud->max_scanline : 1024u);
}

size_t ss_split_required_bytes(const ss_config* cfg, const ss_budget* bud, const ss_split_budget* sb) {
  if (!valid_budget(bud, sb)) return 0;
  const std::size_t inst = ss_required_bytes(cfg, bud);
  return inst == 0 ? 0 : lay_out(nullptr, *sb, inst).bytes;
}

ss_status ss_split_init(void* mem, size_t len, const ss_config* cfg, const ss_budget* bud, const ss_split_budget* sb,
                        ss_split** out) {
  if (mem == nullptr || out == nullptr || !valid_budget(bud, sb)) return SS_ERR_ARGUMENT;
  const std::size_t inst_bytes = ss_required_bytes(cfg, bud);
  if (inst_bytes == 0) return SS_ERR_ARGUMENT;
  if (!ss::arena_aligned(mem)) return SS_ERR_MISALIGNED;
  const Layout L = lay_out(mem, *sb, inst_bytes);
  if (len < L.bytes) return SS_ERR_TOO_SMALL;
  auto* sp = new (L.self) ss_split();
  const ss_status st = ss_init(L.inst, L.inst_bytes, cfg, bud, &sp->inst);
  if (st != SS_OK) return st;
  static_assert(sizeof(ss_point) == sizeof(ss::Point), "ss_point mirrors seamstream::Point");
  sp->ring.reset(L.entries, sb->ring_lines, L.points, sb->ring_points);
  sp->magic = kMagic;
  *out = sp;
  return SS_OK;
}

ss_status ss_split_push(ss_split* sp, const ss_scanline_header* h, const ss_point* pts, size_t n) {
  if (!valid(sp)) return SS_ERR_STATE;
  if (h == nullptr) return SS_ERR_ARGUMENT;
  if ((n != 0 && pts == nullptr) || n > sp->ring.point_capacity()) {
    ++sp->c0.lines_refused;
    sp->c0.points_refused += n;
    return SS_ERR_ARGUMENT;
  }
  ss::Point* dst = sp->ring.reserve(n);
  if (dst == nullptr) {
    ++sp->c0.ring_full;
    return SS_ERR_OUTPUT_FULL;
  }
  if (n != 0) std::memcpy(static_cast<void*>(dst), pts, n * sizeof(ss::Point));
  Entry e{};
  e.kind = Kind::kLine;
  e.header = *h;
  sp->ring.commit(e, n);
  ++sp->c0.lines_in;
  sp->c0.points_in += n;
  return SS_OK;
}

ss_status ss_split_flush(ss_split* sp) {
  if (!valid(sp)) return SS_ERR_STATE;
  if (sp->ring.reserve(0) == nullptr) {
    ++sp->c0.ring_full;
    return SS_ERR_OUTPUT_FULL;
  }
  Entry e{};
  e.kind = Kind::kFlush;
  sp->ring.commit(e, 0);
  ++sp->c0.flushes_in;
  return SS_OK;
}

ss_status ss_split_step(ss_split* sp) {
  if (!valid(sp)) return SS_ERR_STATE;
  const ss::Point* pts = nullptr;
  const Entry* e = sp->ring.peek(&pts);
  if (e == nullptr) return SS_ERR_EMPTY;
  const bool line = e->kind == Kind::kLine;
  const ss_status st = line ? ss_push(sp->inst, &e->header, reinterpret_cast<const ss_point*>(pts), e->count)
                            : ss_flush(sp->inst);
  if (st == SS_ERR_OUTPUT_FULL) {
    ++sp->c1.step_output_full;
    return st;
  }
  ++(line ? sp->c1.lines_stepped : sp->c1.flushes_stepped);
  sp->ring.pop();
  return st;
}

ss_instance* ss_split_instance(ss_split* sp) { return valid(sp) ? sp->inst : nullptr; }

void ss_split_get_stats(const ss_split* sp, ss_split_stats* o) {
  if (!valid(sp) || o == nullptr) return;
  *o = ss_split_stats{};
  o->lines_in = sp->c0.lines_in;
  o->points_in = sp->c0.points_in;
  o->flushes_in = sp->c0.flushes_in;
  o->ring_full = sp->c0.ring_full;
  o->lines_refused = sp->c0.lines_refused;
  o->points_refused = sp->c0.points_refused;
  o->lines_stepped = sp->c1.lines_stepped;
  o->flushes_stepped = sp->c1.flushes_stepped;
  o->step_output_full = sp->c1.step_output_full;
}

}  // extern "C"
