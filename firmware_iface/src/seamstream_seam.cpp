// The C ABI of the seam stage (seamstream_seam.h) over lib/seam/, and ss_send_seam.
#include "seamstream/seamstream_seam.h"

#include <cstring>
#include <new>

#include "seamstream/core/arena.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"
#include "seam_vertex.hpp"

namespace ss = seamstream;

namespace {
constexpr std::uint32_t kSeamMagic = 0x5EA3u;

bool to_cpp(const ss_seam_config* c, ss::seam::JointConfig* jc, ss::seam::TrackerConfig* tc) {
  if (c == nullptr || c->travel_axis > 2 || c->max_points == 0 || c->max_points > (1u << 24) || c->queue == 0 ||
      c->queue > (1u << 20) || c->capacity < 4 || c->capacity > (1u << 20))
    return false;
  jc->travel_axis = c->travel_axis;
  jc->up_u = c->up_u;
  jc->up_v = c->up_v;
  tc->travel_axis = c->travel_axis;
  tc->step_mm = c->step_mm;
  tc->window_mm = c->window_mm;
  tc->capacity = c->capacity;
  return true;
}

}  // namespace

struct ss_seam {
  std::uint32_t magic;
  ss::seam::JointExtractor ex;
  ss::seam::SeamTracker tr;
  ss_seam_vertex* queue;
  std::size_t cap, head, count;
  ss_seam_stats st;
  static void on_vertex(void* ctx, const ss::seam::SeamVertex& v) {
    auto* s = static_cast<ss_seam*>(ctx);
    if (s->count == s->cap) {  // full: the oldest goes (counted)
      s->head = (s->head + 1) % s->cap;
      --s->count;
      ++s->st.vertices_dropped;
    }
    s->queue[(s->head + s->count) % s->cap] = seamstream::cabi::to_c(v);
    ++s->count;
  }
};

extern "C" {

void ss_seam_default_config(ss_seam_config* c) {
  if (c == nullptr) return;
  c->travel_axis = 0;
  c->up_u = 0.0f;
  c->up_v = 1.0f;
  c->step_mm = 1.0f;
  c->window_mm = 6.0f;
  c->max_points = 2048;
  c->capacity = 128;
  c->queue = 64;
}

size_t ss_seam_required_bytes(const ss_seam_config* c) {
  ss::seam::JointConfig jc;
  ss::seam::TrackerConfig tc;
  if (!to_cpp(c, &jc, &tc)) return 0;
  ss::ArenaLayout a;
  (void)a.take<ss_seam>(1);
  (void)a.take<ss_seam_vertex>(c->queue);
  ss::seam::JointExtractor ex;
  ss::seam::SeamTracker tr;
  ex.layout(a, c->max_points);
  tr.layout(a, c->capacity);
  return a.bytes();
}

int ss_seam_init(void* mem, size_t len, const ss_seam_config* c, ss_seam** out) {
  if (mem == nullptr || out == nullptr) return SS_ERR_ARGUMENT;
  const std::size_t need = ss_seam_required_bytes(c);
  if (need == 0) return SS_ERR_ARGUMENT;
  if (!ss::arena_aligned(mem)) return SS_ERR_MISALIGNED;
  if (len < need) return SS_ERR_TOO_SMALL;
  ss::seam::JointConfig jc;
  ss::seam::TrackerConfig tc;
  (void)to_cpp(c, &jc, &tc);
  ss::ArenaLayout a(mem);
  auto* s = new (a.take<ss_seam>(1)) ss_seam();
  s->queue = a.take<ss_seam_vertex>(c->queue);
  s->cap = c->queue;
  s->head = s->count = 0;
  s->st = ss_seam_stats{};
  s->ex.layout(a, c->max_points);
  s->tr.layout(a, c->capacity);
  if (s->ex.configure(jc) != ss::Status::kOk || s->tr.configure(tc, &ss_seam::on_vertex, s) != ss::Status::kOk)
    return SS_ERR_ARGUMENT;
  s->magic = kSeamMagic;
  *out = s;
  return SS_OK;
}

int ss_seam_push(ss_seam* s, const ss_scanline_header* h, const ss_point* pts, size_t n) {
  if (s == nullptr || s->magic != kSeamMagic || h == nullptr || (n != 0 && pts == nullptr)) return SS_ERR_ARGUMENT;
  static_assert(sizeof(ss_point) == sizeof(ss::Point), "ss_point mirrors seamstream::Point");
  ss::seam::Joint j[ss::seam::JointExtractor::kMaxJoints];
  const std::uint64_t before = s->ex.truncated();
  const int k = s->ex.extract(reinterpret_cast<const ss::Point*>(pts), n, j);
  s->st.points_truncated += s->ex.truncated() - before;
  ++s->st.profiles;
  s->st.profiles_with_joint += k > 0 ? 1u : 0u;
  for (int i = 0; i < k; ++i) s->tr.add(j[i], h->timestamp_ns);
  return SS_OK;
}

size_t ss_seam_poll(ss_seam* s, ss_seam_vertex* out, size_t max) {
  if (s == nullptr || s->magic != kSeamMagic || out == nullptr) return 0;
  std::size_t n = 0;
  while (n < max && s->count != 0) {
    out[n++] = s->queue[s->head];
    s->head = (s->head + 1) % s->cap;
    --s->count;
  }
  return n;
}

int ss_seam_flush(ss_seam* s) {
  if (s == nullptr || s->magic != kSeamMagic) return SS_ERR_ARGUMENT;
  s->tr.flush();
  return SS_OK;
}

void ss_seam_get_stats(const ss_seam* s, ss_seam_stats* o) {
  if (s == nullptr || s->magic != kSeamMagic || o == nullptr) return;
  const ss::seam::TrackerStats& t = s->tr.stats();
  *o = s->st;
  o->joints = t.joints;
  o->joints_low_quality = t.joints_low_quality;
  o->joints_outliers = t.joints_outliers;
  o->vertices = t.vertices;
  o->lost = t.lost;
  o->tacks = t.tacks;
  o->gaps = t.gaps;
}

}  // extern "C"
