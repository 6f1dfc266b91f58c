#include "seamstream/host/seam_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "seamstream/core/arena.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/pipeline/seam_stage.hpp"

namespace seamstream {

namespace {
// lib's seam stage (pipeline/seam_stage.hpp) in memory of its own, its vertices collected.
struct Stage {
  std::unique_ptr<unsigned char[]> mem;
  pipeline::SeamStage* stage = nullptr;
  Status status = Status::kOk;  // why the stage refused the options, when it did
  std::vector<seam::SeamVertex> out;
  double ns = 0;
  std::uint64_t profiles = 0, joints = 0;

  Stage(const SeamEvalOptions& o, std::uint32_t max_points) {
    const pipeline::SeamStageConfig sc{o.joint, o.tracker, max_points};
    const std::size_t need = pipeline::SeamStage::required_bytes(sc);
    mem.reset(new unsigned char[need + kArenaAlignment]);
    stage = pipeline::SeamStage::create(sc, align_up(mem.get(), kArenaAlignment), need, &Stage::on_vertex, this, &status);
  }
  static void on_vertex(void* ctx, const seam::SeamVertex& v) { static_cast<Stage*>(ctx)->out.push_back(v); }
  void profile(const Point* p, std::size_t n, std::uint64_t ts) {
    const auto t0 = std::chrono::steady_clock::now();
    const int k = stage->profile(p, n, ts);
    ns += std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
    ++profiles;
    joints += static_cast<std::uint64_t>(k);
  }
};
}  // namespace

namespace {
// The robot side: the kept cloud, pooled into slices along travel (the tag carries the profile's
// index, for its time stamp), through a seam stage of its own; its vertices and counts into st.
// False (r.status set when the stage refused) when it could not run.
bool run_on_kept_cloud(ProfileSim& sim, const SimConfig& sc, const SeamEvalOptions& o, Stage& st, SeamEval& r) {
  std::vector<Point> buf(sim.max_points());
  Scanline line;
  Config cfg;
  cfg.target_keep = o.target_keep;
  Budget bud;
  std::string err;
  auto h = Harness::make(cfg, bud, &err);
  if (!h) return false;
  std::vector<std::uint64_t> stamps;
  std::uint64_t in = 0;
  for (std::uint32_t idx = 0; sim.next(buf.data(), &line); ++idx) {
    for (std::size_t i = 0; i < line.count; ++i) {
      buf[i].tag = idx;
      in += is_finite(buf[i]) ? 1u : 0u;
    }
    stamps.push_back(line.header.timestamp_ns);
    (void)h->stage().push(line);
  }
  (void)h->stage().flush();
  std::vector<Point> kept = h->kept;
  r.kept_rate = in ? static_cast<double>(kept.size()) / static_cast<double>(in) : 0.0;
  const float slice = o.slice_mm > 0.0f ? o.slice_mm : sc.travel_step_mm;
  // One group a slice and sensor (as a file's 'sensor' property splits them).
  auto key = [&](const Point& p) { return 2 * static_cast<long>(std::floor(p.x_mm / slice)) + static_cast<long>(p.tag % sc.sensors); };
  std::stable_sort(kept.begin(), kept.end(), [&](const Point& a, const Point& b) { return key(a) < key(b); });
  Stage pooled(o, static_cast<std::uint32_t>(std::max<std::size_t>(kept.size(), 1)));
  if (pooled.stage == nullptr) {
    r.status = pooled.status;
    return false;
  }
  for (std::size_t i = 0; i < kept.size();) {
    std::size_t j = i;
    while (j < kept.size() && key(kept[j]) == key(kept[i])) ++j;
    pooled.profile(kept.data() + i, j - i, stamps[kept[(i + j) / 2].tag]);
    i = j;
  }
  pooled.stage->flush();
  st.out = std::move(pooled.out);
  st.profiles = pooled.profiles;
  st.joints = pooled.joints;
  st.ns = pooled.ns;
  return true;
}

// The vertices against the simulator's truth: errors, coverage, tacks, and the vertices expected.
void score(const ProfileSim& sim, const SimConfig& sc, const SeamEvalOptions& o, const std::vector<seam::SeamVertex>& out,
           SeamEval& r) {
  const unsigned ta = o.tracker.travel_axis, ua = ta == 0 ? 1u : 0u, va = ta == 2 ? 1u : 2u;
  double sr = 0, stoe = 0, sleg = 0;
  std::uint64_t n = 0;
  for (const auto& v : out) {
    if (v.events & seam::kSeamLost) ++r.lost;
    if (v.joints == 0) continue;
    ++r.vertices;
    const SimSeamTruth t = sim.seam_truth(static_cast<float>(v.travel_mm), v.side);
    const double dr = static_cast<double>(std::hypot(v.root[ua] - t.root[0], v.root[va] - t.root[1]));
    const double df = static_cast<double>(std::hypot(v.toe_flange[ua] - t.toe_flange[0], v.toe_flange[va] - t.toe_flange[1]));
    const double dw = static_cast<double>(std::hypot(v.toe_web[ua] - t.toe_web[0], v.toe_web[va] - t.toe_web[1]));
    sr += dr * dr;
    stoe += 0.5 * (df * df + dw * dw);
    sleg += 0.5 * (std::pow(v.leg_flange_mm - t.leg_mm, 2) + std::pow(v.leg_web_mm - t.leg_mm, 2));
    r.root_max_mm = std::max(r.root_max_mm, dr);
    r.toe_max_mm = std::max({r.toe_max_mm, df, dw});
    ++n;
    if (dr < 0.5) ++r.covered[v.side > 0 ? 1 : 0];
    const bool tack = (v.events & seam::kSeamTack) != 0;
    r.tack_vertices += tack;
    r.tack_true += t.tack;
    r.tack_found += tack && t.tack;
  }
  if (n) {
    r.root_rms_mm = std::sqrt(sr / static_cast<double>(n));
    r.toe_rms_mm = std::sqrt(stoe / static_cast<double>(n));
    r.leg_rms_mm = std::sqrt(sleg / static_cast<double>(n));
  }
  // A vertex every step over the scan's length, on each side a sensor looks at.
  const std::size_t steps = sim.scanlines() / std::max<std::uint32_t>(sc.sensors, 1);  // profiles a sensor makes
  const double len = static_cast<double>(steps - 1) * static_cast<double>(sc.travel_step_mm);
  const std::uint64_t per_side = static_cast<std::uint64_t>(std::floor(len / static_cast<double>(o.tracker.step_mm))) + 1;
  r.expected[1] = per_side;
  r.expected[0] = sc.sensors >= 2 ? per_side : 0;
}
}  // namespace

SeamEval evaluate_seam(const SimConfig& sc, const SeamEvalOptions& o) {
  ProfileSim sim(sc);
  SeamEval r;
  std::uint32_t max_points = static_cast<std::uint32_t>(sim.max_points());
  Stage st(o, std::max<std::uint32_t>(max_points, 1));
  if (st.stage == nullptr) {
    r.status = st.status;
    return r;
  }
  if (o.target_keep > 0.0f) {
    if (!run_on_kept_cloud(sim, sc, o, st, r)) return r;
  } else {
    std::vector<Point> buf(sim.max_points());
    Scanline line;
    while (sim.next(buf.data(), &line)) st.profile(line.points, line.count, line.header.timestamp_ns);
    st.stage->flush();
  }
  r.profiles = st.profiles;
  r.joints = st.joints;
  r.extract_ns_per_profile = st.profiles ? st.ns / static_cast<double>(st.profiles) : 0.0;
  score(sim, sc, o, st.out, r);
  r.seam = std::move(st.out);
  return r;
}

}  // namespace seamstream
