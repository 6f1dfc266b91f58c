// The deprecated calls are defined here: no warning for their own definitions.
#define SEAMSTREAM_NO_DEPRECATED_WARNINGS
// The C ABI of the seam stage (seamstream_seam.h) over lib/seam/, and ss_send_seam.
#include "seamstream/seamstream_seam.h"

#include <cstring>
#include <new>

#include "seamstream/core/arena.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"
#include "seamstream/core/ring.hpp"
#include "seamstream/pipeline/seam_stage.hpp"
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
  seamstream::pipeline::SeamStage* stage;  // the joint extractor and the tracker (pipeline/seam_stage.hpp)
  ss::Ring<ss_seam_vertex> queue;         // vertices until ss_seam_poll; full: the oldest goes (counted)
  std::uint64_t vertices_dropped;
  static void on_vertex(void* ctx, const ss::seam::SeamVertex& v) {
    auto* s = static_cast<ss_seam*>(ctx);
    if (s->queue.push_overwrite(seamstream::cabi::to_c(v))) ++s->vertices_dropped;
  }
};

namespace {

seamstream::pipeline::SeamStageConfig stage_config(const ss_seam_config* c) {
  seamstream::pipeline::SeamStageConfig sc;
  (void)to_cpp(c, &sc.joint, &sc.tracker);
  sc.max_points = c->max_points;
  return sc;
}

// The instance and its queue, then the stage.
std::size_t head_bytes(const ss_seam_config* c) {
  ss::ArenaLayout a;
  (void)a.take<ss_seam>(1);
  (void)a.take<ss_seam_vertex>(c->queue);
  return a.bytes();
}

}  // namespace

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
  const std::size_t stage = seamstream::pipeline::SeamStage::required_bytes(stage_config(c));
  return stage == 0 ? 0 : head_bytes(c) + stage;
}

ss_status ss_seam_create(void* mem, size_t len, const ss_seam_config* c, ss_seam** out) {
  if (mem == nullptr || out == nullptr) return SS_ERR_ARGUMENT;
  const std::size_t need = ss_seam_required_bytes(c);
  if (need == 0) return SS_ERR_ARGUMENT;
  if (!ss::arena_aligned(mem)) return SS_ERR_MISALIGNED;
  if (len < need) return SS_ERR_TOO_SMALL;
  ss::ArenaLayout a(mem);
  auto* s = new (a.take<ss_seam>(1)) ss_seam();
  s->queue.reset(a.take<ss_seam_vertex>(c->queue), c->queue);
  s->vertices_dropped = 0;
  const std::size_t head = head_bytes(c);
  ss::Status st;
  s->stage = seamstream::pipeline::SeamStage::create(stage_config(c), static_cast<unsigned char*>(mem) + head, len - head,
                                                     &ss_seam::on_vertex, s, &st);
  if (s->stage == nullptr) return SS_ERR_ARGUMENT;
  s->magic = kSeamMagic;
  *out = s;
  return SS_OK;
}

ss_status ss_seam_push_line(ss_seam* s, const ss_scanline_header* h, const ss_point* pts, size_t n) {
  if (s == nullptr || s->magic != kSeamMagic) return SS_ERR_STATE;
  if (h == nullptr || (n != 0 && pts == nullptr)) return SS_ERR_ARGUMENT;
  static_assert(sizeof(ss_point) == sizeof(ss::Point), "ss_point mirrors seamstream::Point");
  (void)s->stage->profile(reinterpret_cast<const ss::Point*>(pts), n, h->timestamp_ns);
  return SS_OK;
}

size_t ss_seam_poll(ss_seam* s, ss_seam_vertex* out, size_t max) {
  if (s == nullptr || s->magic != kSeamMagic || out == nullptr) return 0;
  std::size_t n = 0;
  while (n < max && s->queue.pop(out + n)) ++n;
  return n;
}

ss_status ss_seam_finish(ss_seam* s) {
  if (s == nullptr || s->magic != kSeamMagic) return SS_ERR_STATE;
  s->stage->flush();
  return SS_OK;
}

void ss_seam_get_stats(const ss_seam* s, ss_seam_stats* o) {
  if (s == nullptr || s->magic != kSeamMagic || o == nullptr) return;
  const ss::seam::TrackerStats& t = s->stage->tracker_stats();
  const seamstream::pipeline::SeamStageStats& ps = s->stage->stats();
  *o = ss_seam_stats{};
  o->profiles = ps.profiles;
  o->profiles_with_joint = ps.profiles_with_joint;
  o->points_truncated = ps.points_truncated;
  o->vertices_dropped = s->vertices_dropped;
  o->joints = t.joints;
  o->joints_low_quality = t.joints_low_quality;
  o->joints_outliers = t.joints_outliers;
  o->vertices = t.vertices;
  o->lost = t.lost;
  o->tacks = t.tacks;
  o->gaps = t.gaps;
}

}  // extern "C"
