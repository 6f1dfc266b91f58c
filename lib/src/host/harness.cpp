#include "seamstream/host/harness.hpp"

#include <chrono>

namespace seamstream {

std::unique_ptr<Harness> Harness::make(const Config& cfg, const Budget& budget, std::string* err, EmitFn emit,
                                       void* emit_ctx) {
  const std::size_t need = Simplifier::required_bytes(cfg, budget);
  if (need == 0) {
    if (err) *err = "invalid budget (zero capacity, travel_slabs not a power of two, or points_per_cell > window_points)";
    return nullptr;
  }
  auto h = std::unique_ptr<Harness>(new Harness());
  h->raw_.reset(new unsigned char[need + kArenaAlignment]);
  void* arena = align_up(h->raw_.get(), kArenaAlignment);
  Status st = Status::kOk;
  h->stage_ = emit ? Simplifier::create(cfg, budget, arena, need, emit, emit_ctx, &st)
                   : Simplifier::create(cfg, budget, arena, need, &Harness::on_emit, h.get(), &st);
  if (h->stage_ == nullptr) {
    if (err) *err = std::string("configuration rejected: ") + status_name(st);
    return nullptr;
  }
  return h;
}

void Harness::on_emit(void* ctx, const Point* pts, std::size_t n, const CellInfo& cell) {
  auto* h = static_cast<Harness*>(ctx);
  h->emitted += n;
  for (std::size_t i = 0; i < n; ++i) h->emitted_weld += sim_label(pts[i].tag) == SimLabel::kWeld;
  if (!h->collect) return;
  h->kept.insert(h->kept.end(), pts, pts + n);
  h->kept_class.insert(h->kept_class.end(), n, static_cast<std::uint8_t>(cell.cls));
}

Budget budget_for_sim(const SimConfig& sim) {
  Budget b;
  const std::size_t per_line = sim.points_per_profile;
  b.max_scanline = static_cast<std::uint32_t>(per_line < 1024 ? 1024 : per_line);
  return b;
}

MethodResult run_method_on_sim(const SimConfig& sc, Mode mode, float target_keep, bool with_error,
                               std::uint64_t seed) {
  Config cfg;
  cfg.mode = mode;
  cfg.target_keep = target_keep;
  cfg.seed = seed;
  return run_config_on_sim(sc, cfg, with_error);
}

MethodResult run_config_on_sim(const SimConfig& sc, const Config& cfg, bool with_error) {
  MethodResult r;
  r.mode = cfg.mode;
  std::string err;
  auto h = Harness::make(cfg, budget_for_sim(sc), &err);
  if (!h) return r;
  ProfileSim sim(sc);
  // Generate first so the timing is the pipeline alone.
  std::vector<Point> all;
  std::vector<Scanline> lines;
  all.resize(sim.scanlines() * sim.max_points());
  lines.reserve(sim.scanlines());
  std::size_t off = 0;
  Scanline l;
  while (sim.next(all.data() + off, &l)) {
    lines.push_back(l);
    off += l.count;
  }
  all.resize(off);
  h->kept.reserve(off / 4);
  h->kept_class.reserve(off / 4);
  const auto t0 = std::chrono::steady_clock::now();
  for (const Scanline& s : lines) (void)h->stage().push(s);
  (void)h->stage().flush();
  const auto t1 = std::chrono::steady_clock::now();
  r.seconds = std::chrono::duration<double>(t1 - t0).count();
  r.stats = h->stage().stats();
  r.derived = h->stage().derived();
  // The paper's total is measured points: 'no data' slots (NaN) are not points.
  r.slots = off;
  r.points_in = off - static_cast<std::size_t>(r.stats.rejected_nonfinite);
  r.points_out = h->kept.size();
  r.reduction_rate = r.points_in ? static_cast<double>(r.points_out) / static_cast<double>(r.points_in) : 0.0;
  for (const Point& p : all)
    if (sim_label(p.tag) == SimLabel::kWeld) ++r.weld.in;
  for (const Point& p : h->kept)
    if (sim_label(p.tag) == SimLabel::kWeld) ++r.weld.kept;
  if (with_error) {
    r.error = geometric_error(all, h->kept);
    std::vector<Point> surface;
    surface.reserve(all.size());
    for (const Point& p : all)
      if (sim_label(p.tag) != SimLabel::kOutlier) surface.push_back(p);
    r.error_surface = geometric_error(surface, h->kept);
  }
  return r;
}

}  // namespace seamstream
