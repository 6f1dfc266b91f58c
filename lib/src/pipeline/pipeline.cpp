// The scanner-side pipeline (pipeline/pipeline.hpp, docs/pipeline.md).
#include "seamstream/pipeline/pipeline.hpp"

#include <cstring>
#include <new>

namespace seamstream::pipeline {

namespace fr = proto::frame;

struct Pipeline::Parts {
  std::size_t core_bytes = 0, filter_bytes = 0, seam_bytes = 0, total = 0;
  unsigned char *core = nullptr, *filter = nullptr, *seam = nullptr;
  fr::Encoder* enc = nullptr;
  filter::StreamFilter* filter_obj = nullptr;
  OutPoint* points = nullptr;
  Frame* frames = nullptr;
  std::uint8_t* frame_bytes = nullptr;
  Point* moved = nullptr;
};

// One layout for required_bytes and create: with a null base it only counts. False when a part's
// configuration is unusable.
bool Pipeline::lay(const PipelineConfig& c, const PipelineBudget& b, void* base, Parts* p) noexcept {
  p->core_bytes = Simplifier::required_bytes(c.core, b.core);
  if (p->core_bytes == 0) return false;
  if (c.filter && (p->filter_bytes = filter::StreamFilter::required_bytes(c.filter_cfg)) == 0) return false;
  if (c.seam && (p->seam_bytes = SeamStage::required_bytes(c.seam_cfg)) == 0) return false;
  if (c.frames && (c.encoder.max_frame_bytes == 0 || c.encoder.max_frame_bytes > fr::kMaxFrame)) return false;
  ArenaLayout a(base);
  (void)a.take<Pipeline>(1);
  p->core = a.take<unsigned char>(p->core_bytes);
  p->points = a.take<OutPoint>(b.output_points);
  if (c.frames) {
    p->enc = a.take<fr::Encoder>(1);
    p->frames = a.take<Frame>(b.output_frames);
    p->frame_bytes = a.take<std::uint8_t>(b.output_frames * c.encoder.max_frame_bytes);
  }
  if (c.filter) {
    p->filter_obj = a.take<filter::StreamFilter>(1);
    p->filter = a.take<unsigned char>(p->filter_bytes);
  }
  if (c.seam) p->seam = a.take<unsigned char>(p->seam_bytes);
  if (c.transform != nullptr) p->moved = a.take<Point>(b.core.points_per_cell);
  p->total = a.bytes();
  return true;
}

std::size_t Pipeline::required_bytes(const PipelineConfig& cfg, const PipelineBudget& budget) noexcept {
  Parts p;
  return lay(cfg, budget, nullptr, &p) ? p.total : 0;
}

Pipeline* Pipeline::create(const PipelineConfig& cfg, const PipelineBudget& budget, void* arena, std::size_t bytes,
                           const PipelineHooks& hooks, Status* status, SeamStagePart* seam_part) noexcept {
  Status dummy;
  Status& st = status ? *status : dummy;
  if (seam_part) *seam_part = SeamStagePart::kNone;
  Parts p;
  if (arena == nullptr || !lay(cfg, budget, nullptr, &p)) return st = Status::kBadArgument, nullptr;
  if (!arena_aligned(arena)) return st = Status::kMisaligned, nullptr;
  if (bytes < p.total) return st = Status::kBufferTooSmall, nullptr;
  (void)lay(cfg, budget, arena, &p);
  Pipeline* s = new (arena) Pipeline();
  s->hooks_ = hooks;
  s->max_scanline_ = budget.core.max_scanline;
  s->travel_axis_ = cfg.core.travel_axis;
  s->points_.reset(p.points, budget.output_points);
  s->core_ = Simplifier::create(cfg.core, budget.core, p.core, p.core_bytes, &Pipeline::on_cell, s, &st);
  if (s->core_ == nullptr) return nullptr;
  if (cfg.filter) {
    if (p.filter_obj == nullptr) return st = Status::kBadArgument, nullptr;  // lay() gave it no room
    s->filter_ = new (p.filter_obj) filter::StreamFilter();
    if (!s->filter_->init(p.filter, p.filter_bytes, cfg.filter_cfg, &Pipeline::on_filtered, s)) return st = Status::kBadArgument, nullptr;
  }
  if (cfg.frames) {
    if (budget.output_frames > 0 && p.frames == nullptr) return st = Status::kBadArgument, nullptr;  // lay() gave them no room
    for (std::size_t i = 0; i < budget.output_frames; ++i) p.frames[i] = Frame{p.frame_bytes + i * cfg.encoder.max_frame_bytes, 0};
    s->frames_.reset(p.frames, budget.output_frames);
    s->enc_ = new (p.enc) fr::Encoder();
    if (!s->reconfigure_encoder(cfg.encoder)) return st = Status::kBadArgument, nullptr;
  }
  if (cfg.seam && (s->seam_ = SeamStage::create(cfg.seam_cfg, p.seam, p.seam_bytes, &Pipeline::on_vertex, s, &st,
                                                seam_part)) == nullptr)
    return nullptr;
  if (cfg.transform != nullptr) {
    std::memcpy(s->xf_, cfg.transform, sizeof s->xf_);
    s->have_xf_ = true;
    s->moved_ = p.moved;
    s->moved_cap_ = budget.core.points_per_cell;
    if (s->seam_) s->seam_->set_transform(cfg.transform);
  }
  st = Status::kOk;
  return s;
}

bool Pipeline::reconfigure_encoder(const fr::EncoderConfig& ec) noexcept {
  if (enc_ == nullptr || !enc_->init(ec, &Pipeline::on_frame, this)) return false;
  enc_cfg_ = ec;
  return true;
}

// The point queue must take everything a push may emit: every live point and the points this
// push places (beyond max_scanline the core rejects them; with the filter, the line it held).
bool Pipeline::room_for(std::size_t incoming) const noexcept {
  if (points_.capacity() == 0) return true;
  const std::size_t placed = filter_ != nullptr || incoming > max_scanline_ ? max_scanline_ : incoming;
  return core_->stats().live_points + placed <= points_.capacity() - points_.size();
}

template <bool kFiltered>
Status Pipeline::push_as(const Scanline& line) noexcept {
  if (!room_for(line.count)) return Status::kOutputFull;
  line_ts_ = line.header.timestamp_ns;
  if (seam_) {  // the raw profile
    const std::uint64_t t0 = hooks_.now_ns ? hooks_.now_ns() : 0;
    (void)seam_->profile(line.points, line.count, line.header.timestamp_ns);
    if (hooks_.now_ns) st_.seam_ns += hooks_.now_ns() - t0;
  }
  core_status_ = Status::kOk;
  if constexpr (kFiltered) filter_->push(line);
  else core_push(line);
  if (enc_ && seam_) enc_->flush_seam();  // a vertex waits for nothing
  return core_status_;
}

template <bool kFiltered>
Status Pipeline::flush_as() noexcept {
  if (!room_for(0)) return Status::kOutputFull;
  core_status_ = Status::kOk;
  if constexpr (kFiltered) filter_->flush();
  const Status st = core_->flush();
  if (seam_) {
    seam_->flush();
    if (enc_) enc_->flush_seam();
  }
  if (enc_) enc_->flush();
  return core_status_ != Status::kOk ? core_status_ : st;
}

Status Pipeline::push(const Scanline& line) noexcept { return filter_ ? push_as<true>(line) : push_as<false>(line); }
Status Pipeline::flush() noexcept { return filter_ ? flush_as<true>() : flush_as<false>(); }
Status Pipeline::push_unfiltered(const Scanline& line) noexcept {
  return filter_ ? Status::kBadState : push_as<false>(line);
}
Status Pipeline::flush_unfiltered() noexcept { return filter_ ? Status::kBadState : flush_as<false>(); }

void Pipeline::core_push(const Scanline& line) noexcept {
  const Status st = core_->push(line);
  if (st != Status::kOk) core_status_ = st;
}

void Pipeline::on_filtered(void* ctx, const Scanline& line) noexcept { static_cast<Pipeline*>(ctx)->core_push(line); }

// The simplifier-to-encoder hand-off, the only one: a finished cell's points, transformed when a
// transform is set (in pieces of at most points_per_cell: a cell holds no more), to the hook, the
// point queue and the encoder.
void Pipeline::on_cell(void* ctx, const Point* pts, std::size_t n, const CellInfo& cell) noexcept {
  auto* s = static_cast<Pipeline*>(ctx);
  while (n != 0) {
    std::size_t k = n;
    const Point* p = pts;
    if (s->have_xf_) {
      k = n < s->moved_cap_ ? n : s->moved_cap_;
      const float* m = s->xf_;
      for (std::size_t i = 0; i < k; ++i) s->moved_[i] = transformed(m, pts[i]);
      p = s->moved_;
    }
    if (s->hooks_.on_points) s->hooks_.on_points(s->hooks_.ctx, p, k, cell);
    const std::uint8_t steep = cell.cls == PointClass::kSteep ? 1 : 0;
    for (std::size_t i = 0; i < k && s->points_.capacity() != 0; ++i)
      if (!s->points_.push(OutPoint{p[i], steep})) ++s->st_.points_dropped;  // push() made sure of the room
    if (s->enc_) s->enc_->add_cell(p, k, cell.cls, s->line_ts_, s->travel_axis_);
    pts += k;
    n -= k;
  }
}

void Pipeline::on_vertex(void* ctx, const seam::SeamVertex& v) noexcept {
  auto* s = static_cast<Pipeline*>(ctx);
  if (s->enc_) s->enc_->add_seam(v);
  if (s->hooks_.on_vertex) s->hooks_.on_vertex(s->hooks_.ctx, v);
}

void Pipeline::send_seam(const seam::SeamVertex& v) noexcept {
  if (enc_ == nullptr) return;
  enc_->add_seam(v);
  enc_->flush_seam();
}

void Pipeline::on_frame(void* ctx, const std::uint8_t* frame, std::size_t len) noexcept {
  auto* s = static_cast<Pipeline*>(ctx);
  if (s->hooks_.on_frame) return s->hooks_.on_frame(s->hooks_.ctx, frame, len);
  if (s->frames_.capacity() == 0 || len > s->enc_cfg_.max_frame_bytes) {
    ++s->st_.frames_dropped;
    return;
  }
  if (s->frames_.full()) {  // the oldest frame goes (counted)
    (void)s->frames_.pop();
    ++s->st_.frames_dropped;
  }
  Frame* f = s->frames_.push_slot();
  if (f == nullptr) return;  // never: a slot was just freed
  std::memcpy(f->bytes, frame, len);
  f->len = len;
  s->frames_.commit();
}

std::size_t Pipeline::poll_points(OutPoint* out, std::size_t max) noexcept {
  std::size_t n = 0;
  while (n < max && points_.pop(out + n)) ++n;
  return n;
}

Status Pipeline::poll_frame(std::uint8_t* buf, std::size_t cap, std::size_t* len) noexcept {
  const Frame* f = frames_.peek();
  if (f == nullptr) return Status::kEmpty;
  if (f->len > cap) return Status::kBufferTooSmall;
  std::memcpy(buf, f->bytes, f->len);
  *len = f->len;
  (void)frames_.pop();
  return Status::kOk;
}

const PipelineStats& Pipeline::stats() const noexcept {
  st_.points_queued = points_.size();
  st_.frames_queued = frames_.size();
  return st_;
}

}  // namespace seamstream::pipeline
