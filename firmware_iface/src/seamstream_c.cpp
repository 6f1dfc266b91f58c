// C ABI over the core (Simplifier) and the robot-link encoder.
#include "seamstream/seamstream.h"
#include "seamstream/seamstream_seam.h"

#include <cstdint>
#include <cstring>
#include <new>
#include <type_traits>

#include "seamstream/pipeline/pipeline.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/simplifier.hpp"
#include "seam_vertex.hpp"

namespace ss = seamstream;

namespace fr = seamstream::proto::frame;
namespace pl = seamstream::pipeline;

namespace {
constexpr std::uint32_t kMagic = 0x53534331u;  // "SSC1"
}  // namespace

struct ss_instance {
  std::uint32_t magic;
  pl::Pipeline* pipe;  // the simplifier, the encoder, the point and frame queues (pipeline/pipeline.hpp)
};

namespace {

// A C caller may put any int where the ABI says ss_mode or ss_frame_coding; C++ may not read an enum
// outside its enumerators' range (undefined: clang's -fsanitize=enum stops there). So the checks read
// the integer that is there, from the enum's bytes, before anything reads it as the enum.
template <class E>
long long enum_value(const E& e) {
  std::underlying_type_t<E> v;
  static_assert(sizeof v == sizeof e);
  std::memcpy(&v, &e, sizeof v);
  return static_cast<long long>(v);
}

bool to_cpp(const ss_config* c, const ss_budget* b, ss::Config* cfg, ss::Budget* bud) {
  if (c == nullptr || b == nullptr) return false;
  const long long mode = enum_value(c->mode);
  if (mode < SS_MODE_OCTREE || mode > SS_MODE_FEATURE) return false;
  cfg->mode = static_cast<ss::Mode>(mode);
  cfg->cell_mm = c->cell_mm;
  cfg->sub_mm = c->sub_mm;
  cfg->flat_keep = c->flat_keep;
  cfg->steep_keep = c->steep_keep;
  cfg->threshold = c->threshold;
  cfg->threshold_mode = c->threshold_mean ? ss::ThresholdMode::kMean : ss::ThresholdMode::kAuto;
  cfg->target_keep = c->target_keep;
  cfg->seed = c->seed;
  cfg->travel_axis = c->travel_axis;
  cfg->max_cell_age_points = c->max_cell_age_points;
  cfg->feature_grid = c->feature_grid != 0;
  cfg->feature_reach_mm = c->feature_reach_mm;
  cfg->feature_edge_sigma = c->feature_edge_sigma;
  cfg->feature_ridge = c->feature_ridge;
  cfg->feature_potential = c->feature_potential;
  cfg->feature_flat_share = c->feature_flat_share;
  // flat_stream (since 0.8): refused when on and not built or with a slack outside [1, 1000] (NaN
  // too); when off the slack is not read (a 0.7 caller's zeroed field), the C++ default goes in.
  cfg->flat_stream = c->flat_stream != 0;
  if (cfg->flat_stream) {
    if (!ss::Simplifier::flat_stream_built()) return false;
    if (!(c->flat_stream_slack >= 1.0f && c->flat_stream_slack <= 1000.0f)) return false;
    cfg->flat_stream_slack = c->flat_stream_slack;
  }
  bud->live_cells = b->live_cells;
  bud->points_per_cell = b->points_per_cell;
  bud->window_points = b->window_points;
  bud->calib_points = b->calib_points;
  bud->travel_slabs = b->travel_slabs;
  bud->max_scanline = b->max_scanline;
  bud->feature_rings = b->feature_rings;
  bud->feature_line_stride = b->feature_line_stride;
  // The output queue must take, when empty, everything a push may emit (every live point, which is
  // at most the window (and the feature mode's rings) or the calibration buffer, plus one
  // scanline), or ss_push would refuse forever.
  std::uint64_t rings = 0;
  if (cfg->mode == ss::Mode::kFeature) {
    const std::uint64_t lines = 3u * static_cast<std::uint64_t>(b->feature_line_stride) + 1u;
    rings = lines * b->feature_rings * b->max_scanline;
  }
  const std::uint64_t held = b->window_points + rings;
  const std::uint64_t live_max = held > b->calib_points ? held : b->calib_points;
  if (b->output_points < live_max + b->max_scanline) return false;
  if (c->frames && (c->frame_bytes < 96 || c->frame_bytes > 65535 || c->quantum_nm == 0 || b->output_frames == 0)) return false;
  return true;
}

// The pipeline's configuration from the C one (to_cpp() accepted it).
void to_pipeline(const ss_config* c, const ss_budget* b, const ss::Config& cfg, const ss::Budget& bud,
                 pl::PipelineConfig* pc, pl::PipelineBudget* pb) {
  pc->core = cfg;
  pb->core = bud;
  pb->output_points = b->output_points;
  if (c->frames) {
    pc->frames = true;
    pc->encoder.max_frame_bytes = c->frame_bytes;
    pc->encoder.quantum_nm = c->quantum_nm;
    pc->encoder.coding = fr::Coding::kVarint;  // what every SSRF v2 decoder reads; ss_set_frame_coding for packed
    pb->output_frames = b->output_frames;
  }
}

// The instance, then the pipeline in the rest of the arena.
std::size_t instance_bytes() {
  ss::ArenaLayout a;
  (void)a.take<ss_instance>(1);
  return a.bytes();
}

bool valid(const ss_instance* s) { return s != nullptr && s->magic == kMagic; }

}  // namespace

extern "C" {

void ss_default_config(ss_config* c) {
  if (c == nullptr) return;
  const ss::Config d;
  *c = ss_config{};
  c->mode = SS_MODE_OCTREE;
  c->cell_mm = d.cell_mm;
  c->sub_mm = d.sub_mm;
  c->flat_keep = d.flat_keep;
  c->steep_keep = d.steep_keep;
  c->threshold = d.threshold;
  c->threshold_mean = 0;
  c->target_keep = 0;
  c->seed = d.seed;
  c->travel_axis = 0;
  c->max_cell_age_points = 0;
  c->frames = 0;
  c->frame_bytes = 1024;
  c->quantum_nm = 10000;
  c->feature_grid = 0;
  c->feature_reach_mm = d.feature_reach_mm;
  c->feature_edge_sigma = d.feature_edge_sigma;
  c->feature_ridge = d.feature_ridge;
  c->feature_potential = d.feature_potential;
  c->feature_flat_share = d.feature_flat_share;
  c->flat_stream = 0;
  c->flat_stream_slack = d.flat_stream_slack;
}

void ss_default_budget(ss_budget* b) {
  if (b == nullptr) return;
  b->live_cells = 512;
  b->points_per_cell = 256;
  b->window_points = 8192;
  b->calib_points = 2048;
  b->travel_slabs = 256;
  b->max_scanline = 1024;
  b->output_points = b->window_points + b->max_scanline;
  b->output_frames = 8;
  b->feature_rings = 1;
  b->feature_line_stride = 2;
}

size_t ss_required_bytes(const ss_config* c, const ss_budget* b) {
  ss::Config cfg;
  ss::Budget bud;
  if (!to_cpp(c, b, &cfg, &bud)) return 0;
  pl::PipelineConfig pc;
  pl::PipelineBudget pb;
  to_pipeline(c, b, cfg, bud, &pc, &pb);
  const std::size_t pipe = pl::Pipeline::required_bytes(pc, pb);
  return pipe == 0 ? 0 : instance_bytes() + pipe;
}

ss_status ss_init(void* mem, size_t len, const ss_config* c, const ss_budget* b, ss_instance** out) {
  if (mem == nullptr || out == nullptr) return SS_ERR_ARGUMENT;
  ss::Config cfg;
  ss::Budget bud;
  if (!to_cpp(c, b, &cfg, &bud)) return SS_ERR_ARGUMENT;
  pl::PipelineConfig pc;
  pl::PipelineBudget pb;
  to_pipeline(c, b, cfg, bud, &pc, &pb);
  const std::size_t pipe = pl::Pipeline::required_bytes(pc, pb);
  if (pipe == 0) return SS_ERR_ARGUMENT;
  if (!ss::arena_aligned(mem)) return SS_ERR_MISALIGNED;
  const std::size_t head = instance_bytes();
  if (len < head + pipe) return SS_ERR_TOO_SMALL;
  auto* s = new (mem) ss_instance();
  s->magic = 0;
  ss::Status st;
  s->pipe = pl::Pipeline::create(pc, pb, static_cast<unsigned char*>(mem) + head, len - head, pl::PipelineHooks{}, &st);
  if (s->pipe == nullptr) return st == ss::Status::kMisaligned ? SS_ERR_MISALIGNED : SS_ERR_ARGUMENT;
  s->magic = kMagic;
  *out = s;
  return SS_OK;
}

ss_status ss_set_frame_coding(ss_instance* s, ss_frame_coding coding) {
  if (!valid(s) || s->pipe->encoder() == nullptr) return SS_ERR_STATE;
  const long long code = enum_value(coding);
  if (code != SS_FRAME_VARINT && code != SS_FRAME_PACKED) return SS_ERR_ARGUMENT;
  if (s->pipe->simplifier().stats().points_in != 0 || s->pipe->encoder()->stats().frames != 0) return SS_ERR_STATE;
  fr::EncoderConfig ec = s->pipe->encoder_config();
  ec.coding = coding == SS_FRAME_PACKED ? fr::Coding::kPacked : fr::Coding::kVarint;
  return s->pipe->reconfigure_encoder(ec) ? SS_OK : SS_ERR_ARGUMENT;
}

ss_status ss_push(ss_instance* s, const ss_scanline_header* h, const ss_point* pts, size_t n) {
  if (!valid(s)) return SS_ERR_STATE;
  if (h == nullptr || (n != 0 && pts == nullptr)) return SS_ERR_ARGUMENT;
  static_assert(sizeof(ss_point) == sizeof(ss::Point), "ss_point mirrors seamstream::Point");
  ss::Scanline l;
  l.header.sensor_id = h->sensor_id;
  l.header.sequence = h->sequence;
  l.header.timestamp_ns = h->timestamp_ns;
  l.header.travel_mm = h->travel_mm;
  l.header.flags = h->flags;
  l.points = reinterpret_cast<const ss::Point*>(pts);  // same layout, checked above
  l.count = n;
  // Everything live plus this line could leave in this call (budget pressure finishes cells
  // early): the pipeline refuses the push while its point queue lacks that room.
  const ss::Status st = s->pipe->push_unfiltered(l);  // the C ABI's pipeline has no stream filter
  if (st == ss::Status::kOutputFull) return SS_ERR_OUTPUT_FULL;
  return st == ss::Status::kOk ? SS_OK : SS_ERR_ARGUMENT;
}

size_t ss_poll_points(ss_instance* s, ss_out_point* out, size_t max) {
  if (!valid(s) || out == nullptr) return 0;
  std::size_t n = 0;
  pl::OutPoint o;
  while (n < max && s->pipe->poll_points(&o, 1) == 1) {
    out[n].p = ss_point{o.p.x_mm, o.p.y_mm, o.p.z_mm, o.p.intensity, o.p.tag};
    out[n++].steep = o.steep;
  }
  return n;
}

ss_status ss_poll_frame(ss_instance* s, uint8_t* buf, size_t cap, size_t* len) {
  if (!valid(s)) return SS_ERR_STATE;
  if (s->pipe->encoder() == nullptr) return SS_ERR_STATE;
  if (buf == nullptr || len == nullptr) return SS_ERR_ARGUMENT;
  const ss::Status st = s->pipe->poll_frame(buf, cap, len);
  if (st == ss::Status::kEmpty) return SS_ERR_EMPTY;
  return st == ss::Status::kOk ? SS_OK : SS_ERR_BUFFER;
}

ss_status ss_flush(ss_instance* s) {
  if (!valid(s)) return SS_ERR_STATE;
  return s->pipe->flush_unfiltered() == ss::Status::kOutputFull ? SS_ERR_OUTPUT_FULL : SS_OK;
}

void ss_get_stats(const ss_instance* s, ss_stats* o) {
  if (!valid(s) || o == nullptr) return;
  const ss::Simplifier& core = s->pipe->simplifier();
  const ss::Stats& t = core.stats();
  const pl::PipelineStats& ps = s->pipe->stats();
  *o = ss_stats{};
  o->points_in = t.points_in;
  o->kept_flat = t.kept_flat;
  o->kept_steep = t.kept_steep;
  o->represented = t.represented;
  o->rejected_nonfinite = t.rejected_nonfinite;
  o->rejected_outside = t.rejected_outside;
  o->rejected_late = t.rejected_late;
  o->rejected_budget = t.rejected_budget;
  o->live_points = t.live_points;
  o->scanlines = t.scanlines;
  o->cells_flat = t.cells_flat;
  o->cells_steep = t.cells_steep;
  o->forced_finishes = t.forced_finishes;
  o->aged_finishes = t.aged_finishes;
  o->cell_overflow_points = t.cell_overflow_points;
  o->points_queued = ps.points_queued;
  if (const fr::Encoder* enc = s->pipe->encoder()) {
    o->frames = enc->stats().frames;
    o->frame_bytes = enc->stats().bytes;
  }
  o->frames_queued = ps.frames_queued;
  o->frames_dropped = ps.frames_dropped;
  o->cells_sparse = t.cells_sparse;
  o->floor_cells = t.floor_cells;
  o->features_edge = t.features_edge;
  o->features_ridge = t.features_ridge;
  o->features_potential = t.features_potential;
  o->feature_reach_mm = core.derived().feature_reach_mm;
  o->cell_mm = core.derived().cell_mm;
  o->threshold = core.derived().threshold;
  o->thinned_points = t.thinned_points;
  o->cells_thinned = t.cells_thinned;
  o->thinned_steep = t.thinned_steep;
  o->peak_live_points = t.peak_live_points;
}

ss_status ss_send_seam(ss_instance* s, const ss_seam_vertex* v) {
  if (!valid(s)) return SS_ERR_STATE;
  if (s->pipe->encoder() == nullptr) return SS_ERR_STATE;
  if (v == nullptr) return SS_ERR_ARGUMENT;
  s->pipe->send_seam(seamstream::cabi::from_c(*v));
  return SS_OK;
}

int ss_flat_stream_built(void) { return ss::Simplifier::flat_stream_built() ? 1 : 0; }

#define SS_STR2(x) #x
#define SS_STR(x) SS_STR2(x)
// The C ABI's version, from the same macros as ss_version_number (the library's own is CMake's project version).
const char* ss_version(void) {
  return "seamstream C ABI " SS_STR(SS_VERSION_MAJOR) "." SS_STR(SS_VERSION_MINOR) "." SS_STR(SS_VERSION_PATCH);
}
uint32_t ss_version_number(void) { return (SS_VERSION_MAJOR << 16) | (SS_VERSION_MINOR << 8) | SS_VERSION_PATCH; }

const char* ss_status_name(ss_status st) {
  switch (st) {
    case SS_OK: return "ok";
    case SS_ERR_ARGUMENT: return "bad argument";
    case SS_ERR_TOO_SMALL: return "memory too small";
    case SS_ERR_MISALIGNED: return "memory misaligned";
    case SS_ERR_STATE: return "bad state";
    case SS_ERR_OUTPUT_FULL: return "output queue full";
    case SS_ERR_EMPTY: return "empty";
    case SS_ERR_BUFFER: return "buffer too small";
  }
  return "unknown";
}

}  // extern "C"
