// The C ABI of the stream filters (seamstream_filter.h) over lib/filter/.
#include "seamstream/seamstream_filter.h"

#include <new>

#include "seamstream/core/arena.hpp"
#include "seamstream/filter/stream_filter.hpp"

namespace ss = seamstream;

namespace {
constexpr std::uint32_t kFilterMagic = 0x5353464Cu;  // "SSFL"

bool to_cpp(const ss_filter_config* c, ss::filter::StreamFilterConfig* f) {
  if (c == nullptr || c->n_limits > ss::filter::StreamFilterConfig::kMaxLimits) return false;
  for (std::uint32_t i = 0; i < c->n_limits; ++i) f->limits[i] = {c->limits[i].axis, c->limits[i].lo, c->limits[i].hi};
  f->n_limits = c->n_limits;
  f->sor_k = c->sor_k;
  f->sor_mult = c->sor_mult;
  f->max_scanline = c->max_scanline;
  f->max_sensors = c->max_sensors;
  return ss::filter::StreamFilter::required_bytes(*f) != 0;
}
}  // namespace

struct ss_filter {
  std::uint32_t magic;
  ss::filter::StreamFilter f;
  ss_filter_line_fn fn;
  void* ctx;
  static void on_line(void* c, const ss::Scanline& l) {
    auto* s = static_cast<ss_filter*>(c);
    if (s->fn == nullptr) return;
    const ss_scanline_header h{l.header.sensor_id, l.header.sequence, l.header.timestamp_ns, l.header.travel_mm, l.header.flags};
    static_assert(sizeof(ss_point) == sizeof(ss::Point), "ss_point mirrors seamstream::Point");
    s->fn(s->ctx, &h, reinterpret_cast<const ss_point*>(l.points), l.count);
  }
};

extern "C" {

void ss_filter_default_config(ss_filter_config* c) {
  if (c == nullptr) return;
  *c = ss_filter_config{};
  c->sor_mult = 1.0f;
  c->max_scanline = 2048;
  c->max_sensors = 1;
}

size_t ss_filter_required_bytes(const ss_filter_config* c) {
  ss::filter::StreamFilterConfig f;
  if (!to_cpp(c, &f)) return 0;
  ss::ArenaLayout a;
  (void)a.take<ss_filter>(1);
  return a.bytes() + ss::filter::StreamFilter::required_bytes(f);
}

ss_status ss_filter_init(void* mem, size_t len, const ss_filter_config* c, ss_filter_line_fn fn, void* ctx, ss_filter** out) {
  if (mem == nullptr || out == nullptr) return SS_ERR_ARGUMENT;
  const std::size_t need = ss_filter_required_bytes(c);
  if (need == 0) return SS_ERR_ARGUMENT;
  if (!ss::arena_aligned(mem)) return SS_ERR_MISALIGNED;
  if (len < need) return SS_ERR_TOO_SMALL;
  ss::filter::StreamFilterConfig f;
  (void)to_cpp(c, &f);
  ss::ArenaLayout a(mem);
  auto* s = new (a.take<ss_filter>(1)) ss_filter();
  s->fn = fn;
  s->ctx = ctx;
  void* rest = static_cast<unsigned char*>(mem) + a.bytes();
  if (!s->f.init(rest, len - a.bytes(), f, &ss_filter::on_line, s)) return SS_ERR_ARGUMENT;
  s->magic = kFilterMagic;
  *out = s;
  return SS_OK;
}

ss_status ss_filter_push(ss_filter* f, const ss_scanline_header* h, const ss_point* pts, size_t n) {
  if (f == nullptr || f->magic != kFilterMagic) return SS_ERR_STATE;
  if (h == nullptr || (n != 0 && pts == nullptr)) return SS_ERR_ARGUMENT;
  ss::Scanline l;
  l.header.sensor_id = h->sensor_id;
  l.header.sequence = h->sequence;
  l.header.timestamp_ns = h->timestamp_ns;
  l.header.travel_mm = h->travel_mm;
  l.header.flags = h->flags;
  l.points = reinterpret_cast<const ss::Point*>(pts);
  l.count = n;
  f->f.push(l);
  return SS_OK;
}

ss_status ss_filter_flush(ss_filter* f) {
  if (f == nullptr || f->magic != kFilterMagic) return SS_ERR_STATE;
  f->f.flush();
  return SS_OK;
}

void ss_filter_get_stats(const ss_filter* f, ss_filter_stats* out) {
  if (out == nullptr) return;
  *out = ss_filter_stats{};
  if (f == nullptr || f->magic != kFilterMagic) return;
  const auto& s = f->f.stats();
  *out = ss_filter_stats{s.in, s.out, s.outside, s.outliers, s.untested, s.mean, s.stddev};
}

}  // extern "C"
