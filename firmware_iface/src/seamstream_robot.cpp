// The robot correction's C ABI (seamstream_robot.h) over robot::CorrectionStage.
#include "seamstream/seamstream_robot.h"

#include <cstring>

#include "seam_vertex.hpp"
#include "seamstream/robot/correction.hpp"

namespace rb = seamstream::robot;

struct ss_robot {
  rb::CorrectionStage* stage;
};

namespace {

bool to_cpp(const ss_robot_config* c, rb::CorrectionConfig* o) {
  if (c == nullptr || c->mode > SS_ROBOT_ABSOLUTE || c->on_loss > SS_ROBOT_RAMP) return false;
  o->side = c->side;
  o->mode = c->mode == SS_ROBOT_ABSOLUTE ? rb::CorrMode::kAbsolute : rb::CorrMode::kRelative;
  o->on_loss = c->on_loss == SS_ROBOT_RAMP ? rb::OnLoss::kRampToZero : rb::OnLoss::kHold;
  o->lag_cycles = c->lag_cycles;
  o->gain = c->gain;
  o->deadband_mm = c->deadband_mm;
  o->max_step_mm = c->max_step_mm;
  o->max_total_mm = c->max_total_mm;
  o->torch_offset_mm = c->torch_offset_mm;
  o->cross_offset_mm = c->cross_offset_mm;
  o->ramp_mm = c->ramp_mm;
  o->min_motion_mm = c->min_motion_mm;
  o->max_gap_mm = c->max_gap_mm;
  o->max_age_ms = c->max_age_ms;
  o->vertex_capacity = c->vertex_capacity;
  o->quantum_mm = c->quantum_mm;
  return true;
}

// The wrapper sits in front of the stage in the caller's memory.
constexpr std::size_t kHead = seamstream::align_up(sizeof(ss_robot));

}  // namespace

extern "C" {

void ss_robot_default_config(ss_robot_config* c) {
  if (c == nullptr) return;
  const rb::CorrectionConfig d;
  c->side = d.side;
  c->mode = SS_ROBOT_RELATIVE;
  c->on_loss = SS_ROBOT_HOLD;
  c->lag_cycles = d.lag_cycles;
  c->gain = d.gain;
  c->deadband_mm = d.deadband_mm;
  c->max_step_mm = d.max_step_mm;
  c->max_total_mm = d.max_total_mm;
  c->torch_offset_mm = d.torch_offset_mm;
  c->cross_offset_mm = d.cross_offset_mm;
  c->ramp_mm = d.ramp_mm;
  c->min_motion_mm = d.min_motion_mm;
  c->max_gap_mm = d.max_gap_mm;
  c->max_age_ms = d.max_age_ms;
  c->vertex_capacity = d.vertex_capacity;
  c->quantum_mm = d.quantum_mm;
}

size_t ss_robot_required_bytes(const ss_robot_config* c) {
  rb::CorrectionConfig cc;
  if (!to_cpp(c, &cc)) return 0;
  const std::size_t n = rb::CorrectionStage::required_bytes(cc);
  return n == 0 ? 0 : kHead + n;
}

ss_status ss_robot_init(void* mem, size_t len, const ss_robot_config* c, ss_robot** out) {
  rb::CorrectionConfig cc;
  if (mem == nullptr || out == nullptr || !to_cpp(c, &cc)) return SS_ERR_ARGUMENT;
  *out = nullptr;
  const std::size_t need = rb::CorrectionStage::required_bytes(cc);
  if (need == 0) return SS_ERR_ARGUMENT;
  if (!seamstream::arena_aligned(mem)) return SS_ERR_MISALIGNED;
  if (len < kHead + need) return SS_ERR_TOO_SMALL;
  seamstream::Status st = seamstream::Status::kOk;
  rb::CorrectionStage* s = rb::CorrectionStage::create(cc, static_cast<unsigned char*>(mem) + kHead, len - kHead, &st);
  if (s == nullptr) return st == seamstream::Status::kBufferTooSmall ? SS_ERR_TOO_SMALL : SS_ERR_ARGUMENT;
  auto* r = static_cast<ss_robot*>(mem);
  r->stage = s;
  *out = r;
  return SS_OK;
}

ss_status ss_robot_push_vertex(ss_robot* r, const ss_seam_vertex* v) {
  if (r == nullptr || v == nullptr) return SS_ERR_ARGUMENT;
  r->stage->push_vertex(seamstream::cabi::from_c(*v));
  return SS_OK;
}

ss_status ss_robot_end_of_source(ss_robot* r) {
  if (r == nullptr) return SS_ERR_ARGUMENT;
  r->stage->end_of_source();
  return SS_OK;
}

ss_status ss_robot_cycle(ss_robot* r, const double tcp_mm[3], uint64_t now_ns, ss_robot_output* out) {
  if (r == nullptr || tcp_mm == nullptr || out == nullptr) return SS_ERR_ARGUMENT;
  rb::CycleIn in;
  std::memcpy(in.tcp_mm, tcp_mm, sizeof in.tcp_mm);
  in.now_ns = now_ns;
  rb::CycleOut o;
  r->stage->cycle(in, &o);
  std::memcpy(out->corr_mm, o.corr_mm, sizeof out->corr_mm);
  std::memcpy(out->total_mm, o.total_mm, sizeof out->total_mm);
  std::memcpy(out->dir, o.dir, sizeof out->dir);
  out->age_ms = o.age_ms;
  out->state = static_cast<uint8_t>(o.state);
  out->clamped = o.clamped ? 1u : 0u;
  out->lag = o.lag;
  return SS_OK;
}

ss_status ss_robot_resync(ss_robot* r) {
  if (r == nullptr) return SS_ERR_ARGUMENT;
  r->stage->resync();
  return SS_OK;
}

void ss_robot_get_stats(const ss_robot* r, ss_robot_stats* out) {
  if (r == nullptr || out == nullptr) return;
  const rb::CorrectionStats& s = r->stage->stats();
  out->cycles = s.cycles;
  out->tracking = s.tracking;
  out->held_no_seam = s.held_no_seam;
  out->held_lost = s.held_lost;
  out->held_ended = s.held_ended;
  out->held_no_motion = s.held_no_motion;
  out->held_lag = s.held_lag;
  out->clamped_step = s.clamped_step;
  out->clamped_total = s.clamped_total;
  out->deadband = s.deadband;
  out->vertices = s.vertices;
  out->vertices_lost = s.vertices_lost;
  out->vertices_other_side = s.vertices_other_side;
  out->vertices_bad = s.vertices_bad;
  out->vertices_dropped = s.vertices_dropped;
  out->stale = s.stale;
  out->resyncs = s.resyncs;
  out->lag_changes = s.lag_changes;
  out->largest_mm = s.largest_mm;
}

}  // extern "C"
