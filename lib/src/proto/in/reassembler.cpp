#include "seamstream/proto/in/reassembler.hpp"

#include <cstring>
#include <new>

#include "seamstream/core/arena.hpp"

namespace seamstream::proto {

namespace {

struct Slot {
  bool used;
  std::uint16_t sensor;
  std::uint32_t sequence;
  std::uint64_t first_ns;
  ProfileHeader h;           // of the first fragment
  std::uint64_t have;        // fragment bitmap
  std::uint32_t points_have;
  Point* pts;                // max_points entries
  std::uint8_t* present;     // per point: arrived
};

// Per-sensor sequence window: bit k of `seen` says highest - k was seen (k < 64).
struct SeqWindow {
  bool init;
  std::uint32_t highest;
  std::uint64_t seen, valid;
};

}  // namespace

struct Reassembler::Impl {
  ReassemblyConfig cfg;
  ReassemblyStats st;
  ProfileFn fn = nullptr;
  void* ctx = nullptr;
  Slot* slots = nullptr;
  SeqWindow* seq = nullptr;
  Point* out = nullptr;  // compaction buffer for incomplete deliveries

  // Classifies the first fragment of a profile not held in a slot. false: drop the fragment.
  // Window bit k stands for sequence highest - k; `valid` marks the bits that are sequence
  // numbers of this stream (not from before its first profile).
  bool admit(std::uint16_t sensor, std::uint32_t s) {
    SeqWindow& w = seq[sensor];
    if (!w.init) {
      w.init = true;
      w.highest = s;
      w.seen = 1;
      w.valid = 1;
      return true;
    }
    const std::int32_t d = static_cast<std::int32_t>(s - w.highest);  // serial arithmetic
    if (d > 0) {
      const std::uint32_t shift = static_cast<std::uint32_t>(d);
      if (shift >= 64) {
        st.profiles_lost += static_cast<std::uint64_t>(__builtin_popcountll(w.valid & ~w.seen)) + (shift - 64);
        w.seen = 0;
        w.valid = ~std::uint64_t{0};
      } else {
        // Valid bits shifted out unseen are lost for good.
        st.profiles_lost += static_cast<std::uint64_t>(__builtin_popcountll((w.valid & ~w.seen) >> (64 - shift)));
        w.seen <<= shift;
        w.valid = (w.valid << shift) | ((std::uint64_t{1} << shift) - 1);
      }
      w.seen |= 1;
      w.highest = s;
      return true;
    }
    const std::uint32_t back = static_cast<std::uint32_t>(-static_cast<std::int64_t>(d));
    if (back >= 64) {
      ++st.fragments_late;
      return false;
    }
    const std::uint64_t bit = std::uint64_t{1} << back;
    if (w.seen & bit) {
      ++st.fragments_duplicate;  // a fragment of a profile already delivered or given up
      return false;
    }
    w.seen |= bit;
    w.valid |= bit;
    ++st.profiles_reordered;
    return true;
  }

  void deliver(Slot& s) {
    Scanline l;
    l.header.sensor_id = s.sensor;
    l.header.sequence = s.sequence;
    l.header.timestamp_ns = s.h.timestamp_ns;
    l.header.travel_mm = static_cast<double>(s.h.travel_um) * 1e-3;
    const std::uint32_t n = s.h.point_count;
    if (s.points_have == n) {
      ++st.profiles_complete;
      l.points = s.pts;
      l.count = n;
    } else {
      ++st.profiles_incomplete_delivered;
      l.header.flags |= kScanlineIncomplete;
      std::size_t k = 0;
      for (std::uint32_t i = 0; i < n; ++i)
        if (s.present[i]) out[k++] = s.pts[i];
      st.points_missing += n - k;
      l.points = out;
      l.count = k;
    }
    st.points_delivered += l.count;
    s.used = false;
    if (fn) fn(ctx, l);
  }

  void give_up(Slot& s) {
    if (cfg.deliver_incomplete && s.points_have > 0) {
      deliver(s);
    } else {
      ++st.profiles_incomplete_dropped;
      st.points_missing += s.h.point_count - s.points_have;
      s.used = false;
    }
  }

  void feed(const PacketView& v, std::uint64_t now) {
    const ProfileHeader& h = v.h;
    if (h.sensor_id >= cfg.sensors) {
      ++st.fragments_bad_sensor;
      return;
    }
    if (h.point_count > cfg.max_points) {
      ++st.fragments_oversize;
      return;
    }
    Slot* slot = nullptr;
    for (std::uint32_t i = 0; i < cfg.slots; ++i)
      if (slots[i].used && slots[i].sensor == h.sensor_id && slots[i].sequence == h.sequence) slot = &slots[i];
    if (slot == nullptr) {
      if (!admit(h.sensor_id, h.sequence)) return;
      Slot* oldest = nullptr;
      for (std::uint32_t i = 0; i < cfg.slots && slot == nullptr; ++i) {
        if (!slots[i].used) slot = &slots[i];
        else if (oldest == nullptr || slots[i].first_ns < oldest->first_ns) oldest = &slots[i];
      }
      if (slot == nullptr) {
        if (oldest == nullptr) return;  // no slots at all: required_bytes() refuses that budget
        ++st.profiles_evicted;
        give_up(*oldest);
        slot = oldest;
      }
      slot->used = true;
      slot->sensor = h.sensor_id;
      slot->sequence = h.sequence;
      slot->first_ns = now;
      slot->h = h;
      slot->have = 0;
      slot->points_have = 0;
      std::memset(slot->present, 0, h.point_count);
    } else if (slot->h.point_count != h.point_count || slot->h.frag_count != h.frag_count ||
               slot->h.encoding != h.encoding) {
      ++st.fragments_inconsistent;
      return;
    }
    const std::uint64_t bit = std::uint64_t{1} << h.frag_index;
    if (slot->have & bit) {
      ++st.fragments_duplicate;
      return;
    }
    slot->have |= bit;
    ++st.fragments;
    decode_points(v, slot->pts + h.first_point);
    for (std::uint32_t i = 0; i < h.frag_points; ++i) {
      std::uint8_t& p = slot->present[h.first_point + i];
      slot->points_have += p == 0;
      p = 1;
    }
    const std::uint64_t all = h.frag_count >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << h.frag_count) - 1;
    if ((slot->have & all) == all) {
      if (slot->points_have != slot->h.point_count) {
        // Every fragment arrived but they do not cover the profile: a sender bug; deliver flagged.
        ++st.fragments_inconsistent;
      }
      deliver(*slot);
    }
  }
};

std::size_t Reassembler::required_bytes(const ReassemblyConfig& c) noexcept {
  if (c.slots == 0 || c.max_points == 0 || c.max_points > kMaxProfilePoints || c.sensors == 0 || c.sensors > 65536)
    return 0;
  return lay(nullptr, c, nullptr);
}

// One layout for both passes: with a null base it only counts.
std::size_t Reassembler::lay(void* base, const ReassemblyConfig& c, Reassembler** self) noexcept {
  ArenaLayout a(base);
  Reassembler* r = a.take<Reassembler>(1);
  Impl* m = a.take<Impl>(1);
  if (base != nullptr) {
    r = new (r) Reassembler();
    r->impl_ = new (m) Impl();
    m->cfg = c;
    *self = r;
  }
  Slot* slots = a.take<Slot>(c.slots);
  SeqWindow* seq = a.take<SeqWindow>(c.sensors);
  if (base != nullptr) {
    m->slots = slots;
    m->seq = seq;
    for (std::uint32_t i = 0; i < c.sensors; ++i) seq[i] = SeqWindow{false, 0, 0, 0};
  }
  for (std::uint32_t i = 0; i < c.slots; ++i) {
    Point* pts = a.take<Point>(c.max_points);
    std::uint8_t* present = a.take<std::uint8_t>(c.max_points);
    if (base != nullptr) {
      slots[i] = Slot{};
      slots[i].pts = pts;
      slots[i].present = present;
    }
  }
  Point* out = a.take<Point>(c.max_points);
  if (base != nullptr) m->out = out;
  return a.bytes();
}

Reassembler* Reassembler::create(const ReassemblyConfig& c, void* arena, std::size_t bytes, ProfileFn fn,
                                 void* ctx) noexcept {
  const std::size_t need = required_bytes(c);
  if (need == 0 || arena == nullptr || bytes < need || !arena_aligned(arena)) return nullptr;
  Reassembler* self = nullptr;
  (void)lay(arena, c, &self);
  self->impl_->fn = fn;
  self->impl_->ctx = ctx;
  return self;
}

void Reassembler::feed(const PacketView& v, std::uint64_t now_ns) noexcept { impl_->feed(v, now_ns); }

void Reassembler::expire(std::uint64_t now_ns) noexcept {
  Impl& m = *impl_;
  for (std::uint32_t i = 0; i < m.cfg.slots; ++i) {
    Slot& s = m.slots[i];
    if (s.used && now_ns - s.first_ns > m.cfg.timeout_ns) m.give_up(s);
  }
}

void Reassembler::flush() noexcept {
  Impl& m = *impl_;
  // Oldest first, so deliveries keep their order.
  for (;;) {
    Slot* oldest = nullptr;
    for (std::uint32_t i = 0; i < m.cfg.slots; ++i)
      if (m.slots[i].used && (oldest == nullptr || m.slots[i].first_ns < oldest->first_ns)) oldest = &m.slots[i];
    if (oldest == nullptr) break;
    m.give_up(*oldest);
  }
  // Holes still open in the windows will never be filled.
  for (std::uint32_t i = 0; i < m.cfg.sensors; ++i) {
    SeqWindow& w = m.seq[i];
    if (!w.init) continue;
    m.st.profiles_lost += static_cast<std::uint64_t>(__builtin_popcountll(w.valid & ~w.seen));
    w.init = false;
  }
}

const ReassemblyStats& Reassembler::stats() const noexcept { return impl_->st; }

}  // namespace seamstream::proto
