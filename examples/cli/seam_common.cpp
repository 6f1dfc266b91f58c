#include "seam_common.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/calibrate/travel_axis.hpp"
#include "seamstream/core/arena.hpp"
#include "seamstream/drivers/cloud_io.hpp"

namespace cli {

SeamStage::SeamStage(const ss::seam::JointConfig& jc, const ss::seam::TrackerConfig& tc, std::uint32_t max_points,
                     std::function<void(const ss::seam::SeamVertex&)> on_vertex)
    : out_(std::move(on_vertex)) {
  const ss::pipeline::SeamStageConfig sc{jc, tc, max_points};
  const std::size_t need = ss::pipeline::SeamStage::required_bytes(sc);
  mem_.reset(new unsigned char[need + ss::kArenaAlignment]);
  ss::Status st;
  ss::pipeline::SeamStagePart part;
  stage_ = ss::pipeline::SeamStage::create(sc, ss::align_up(mem_.get(), ss::kArenaAlignment), need, &SeamStage::on, this, &st,
                                           &part);
  if (stage_ == nullptr && part == ss::pipeline::SeamStagePart::kTracker) die("seam: --window-mm must be at least --seam-step-mm");
  if (stage_ == nullptr) die("seam: the joint options are out of range");
}

void SeamStage::on(void* ctx, const ss::seam::SeamVertex& v) { static_cast<SeamStage*>(ctx)->out_(v); }

int SeamStage::profile(const ss::Point* pts, std::size_t n, std::uint64_t timestamp_ns) {
  const auto t0 = Clock::now();
  const int k = stage_->profile(pts, n, timestamp_ns);
  extract_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  count_profile(k);
  return k;
}

int SeamStage::joints(const ss::Point* pts, std::size_t n, ss::seam::Joint* out) {
  const auto t0 = Clock::now();
  const int k = stage_->joints(pts, n, out);
  extract_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  return k;
}

void SeamStage::count_profile(int joints) {
  ++profiles;
  (joints > 0 ? with_joint : without_joint) += 1;
}

constexpr const char* kHeader =
    "side,travel_mm,timestamp_ns,x,y,z,toe_flange_x,toe_flange_y,toe_flange_z,toe_web_x,toe_web_y,toe_web_z,"
    "leg_flange_mm,leg_web_mm,root_gap_mm,dir_x,dir_y,dir_z,quality,event,tangent_x,tangent_y,tangent_z,convexity_mm,joints\n";

void write_seam_header(std::FILE* f) { std::fputs(kHeader, f); }

void write_seam_row(std::FILE* f, const ss::seam::SeamVertex& v, float from_mm) {
  char ev[64];
  ss::seam::seam_event_names(v.events, ev, sizeof ev);
  std::fprintf(f, "%d,%.4f,%llu", v.side, v.travel_mm, static_cast<unsigned long long>(v.timestamp_ns));
  if (v.joints == 0) {  // an event with no geometry (lost, a late end): 16 empty fields, the event, 4 empty
    std::fprintf(f, "%s,%s,,,,,0\n", std::string(16, ',').c_str(), ev);
    return;
  }
  auto p3 = [&](const float* p) {
    for (int i = 0; i < 3; ++i) std::fprintf(f, ",%.4f", static_cast<double>(p[i] * from_mm));
  };
  p3(v.root);
  p3(v.toe_flange);
  p3(v.toe_web);
  std::fprintf(f, ",%.4f,%.4f,", static_cast<double>(v.leg_flange_mm), static_cast<double>(v.leg_web_mm));
  if (!std::isnan(v.root_gap_mm)) std::fprintf(f, "%.4f", static_cast<double>(v.root_gap_mm));
  for (float d : v.dir) std::fprintf(f, ",%.5f", static_cast<double>(d));
  std::fprintf(f, ",%.3f,%s", static_cast<double>(v.quality), ev);
  for (float d : v.tangent) std::fprintf(f, ",%.5f", static_cast<double>(d));
  std::fprintf(f, ",%.4f,%u\n", static_cast<double>(v.convexity_mm), v.joints);
}

// A 4 x 4 rigid transform from a text file (16 numbers, row-major, '#' comments).
std::vector<float> read_transform(const std::string& path, const char* who) {
  std::ifstream f(path);
  if (!f) die(std::string(who) + ": cannot read --transform " + path, 1);
  std::vector<float> m;
  std::string line;
  while (std::getline(f, line)) {
    line = line.substr(0, line.find('#'));
    std::istringstream s(line);
    for (double v; s >> v;) m.push_back(static_cast<float>(v));
  }
  if (m.size() != 16) die(std::string(who) + ": --transform " + path + ": 16 numbers expected (a 4 x 4 row-major matrix), found " +
                          std::to_string(m.size()), 1);
  double worst = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += static_cast<double>(m[static_cast<std::size_t>(4 * k + i)]) * m[static_cast<std::size_t>(4 * k + j)];
      worst = std::max(worst, std::fabs(d - (i == j ? 1.0 : 0.0)));
    }
  if (worst > 1e-3 || m[12] != 0.0f || m[13] != 0.0f || m[14] != 0.0f || m[15] != 1.0f)
    die(std::string(who) + ": --transform " + path + " is not a rigid transform (rotation not orthonormal within 1e-3, or last row not 0 0 0 1)", 1);
  return m;
}


namespace {
constexpr std::size_t kMaxPoints = std::size_t{1} << 26;  // the file is read whole: 67 M points
constexpr double kMaxSensor = 255;  // a 'sensor' id: a whole number within 0..255 (it indexes each sensor's profiles)


unsigned axis_of(char c) { return c == 'x' ? 0u : c == 'y' ? 1u : 2u; }

// The profile plane's up direction from "--up [-]AXIS" (a cross axis).
void set_up(const std::string& up, unsigned travel, ss::seam::JointConfig& jc) {
  const unsigned ua = travel == 0 ? 1u : 0u, va = travel == 2 ? 1u : 2u;
  const bool neg = !up.empty() && up[0] == '-';
  const unsigned a = axis_of(up.back());
  if (a == travel) die("seam: --up " + up + " is the travel axis; it must be one of the other two");
  jc.up_u = a == ua ? (neg ? -1.0f : 1.0f) : 0.0f;
  jc.up_v = a == va ? (neg ? -1.0f : 1.0f) : 0.0f;
}

}  // namespace

const char* axis_name(unsigned a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }

namespace {

// One scanline of one sensor in the file: its points order[begin, end) and its travel (their mean).
struct Scanline {
  std::size_t begin, end;
  double travel;
  int sensor;
};

void set_coord(ss::Point& p, unsigned axis, float v) { (axis == 0 ? p.x_mm : axis == 1 ? p.y_mm : p.z_mm) = v; }

// A reduced cloud keeps a few of each profile's plate points (the plates are flat: 15% keeps about
// 6% of them): a profile alone is short of points for its plate lines, its bead has holes. Its joint
// comes from its sensor's neighbouring profiles pooled: each one's points moved along the seam (the
// root's slope in travel, from a first pass) into the profile's own plane, so a yawed, drifting or
// warped seam does not blur the lines, and the joint stands at the profile's own travel.
class ProfilePool {
 public:
  ProfilePool(const std::vector<ss::Point>& pts, const std::vector<std::size_t>& order, std::vector<Scanline> lines, unsigned ta)
      : pts_(pts), order_(order), lines_(std::move(lines)), ta_(ta), ua_(ta == 0 ? 1u : 0u), va_(ta == 2 ? 1u : 2u) {
    int sensors = 0;  // the ids are within 0..kMaxSensor (sensor_id)
    for (const Scanline& l : lines_) sensors = std::max(sensors, l.sensor + 1);
    by_sensor_.resize(static_cast<std::size_t>(sensors));
    for (std::size_t i = 0; i < lines_.size(); ++i) by_sensor_[static_cast<std::size_t>(lines_[i].sensor)].push_back(i);
    rank_.resize(lines_.size());
    for (auto& v : by_sensor_) {
      std::stable_sort(v.begin(), v.end(), [&](std::size_t a, std::size_t b) { return lines_[a].travel < lines_[b].travel; });
      for (std::size_t r = 0; r < v.size(); ++r) rank_[v[r]] = r;
    }
  }
  const std::vector<Scanline>& lines() const { return lines_; }

  // Calls f(j) for every line j of line i's sensor within h of its travel.
  template <class F>
  void each_near(std::size_t i, double h, F f) const {
    const auto& v = by_sensor_[static_cast<std::size_t>(lines_[i].sensor)];
    const double t = lines_[i].travel;
    for (std::size_t r = rank_[i] + 1; r-- > 0 && lines_[v[r]].travel >= t - h;) f(v[r]);
    for (std::size_t r = rank_[i] + 1; r < v.size() && lines_[v[r]].travel <= t + h; ++r) f(v[r]);
  }
  // Line i's points as they lie.
  void points_of(std::size_t i, std::vector<ss::Point>& out) const {
    out.clear();
    for (std::size_t k = lines_[i].begin; k < lines_[i].end; ++k) out.push_back(pts_[order_[k]]);
  }
  // The most points a pool within h holds.
  std::size_t largest(double h) const {
    std::size_t most = 1;
    for (std::size_t i = 0; i < lines_.size(); ++i) {
      std::size_t n = 0;
      each_near(i, h, [&](std::size_t j) { n += lines_[j].end - lines_[j].begin; });
      most = std::max(most, n);
    }
    return most;
  }
  // Line i's pool within h: every point moved by (du, dv) per mm of travel from its own travel into
  // line i's plane (a slice's points lie at many).
  void pool(std::size_t i, double h, double du, double dv, std::vector<ss::Point>& out) const {
    out.clear();
    const double t = lines_[i].travel;
    each_near(i, h, [&](std::size_t j) {
      for (std::size_t k = lines_[j].begin; k < lines_[j].end; ++k) {
        ss::Point p = pts_[order_[k]];
        const double dt = t - static_cast<double>(coord(p, ta_));
        set_coord(p, ta_, static_cast<float>(t));
        set_coord(p, ua_, static_cast<float>(static_cast<double>(coord(p, ua_)) + du * dt));
        set_coord(p, va_, static_cast<float>(static_cast<double>(coord(p, va_)) + dv * dt));
        out.push_back(p);
      }
    });
  }

 private:
  const std::vector<ss::Point>& pts_;
  const std::vector<std::size_t>& order_;
  std::vector<Scanline> lines_;
  std::vector<std::vector<std::size_t>> by_sensor_;  // line indices of each sensor, by travel
  std::vector<std::size_t> rank_;                    // a line's place in its sensor's list
  unsigned ta_, ua_, va_;
};

// A first pass's joints of each line.
struct LineJoints {
  ss::seam::Joint j[ss::seam::JointExtractor::kMaxJoints];
  int n = 0;
};

constexpr double kSlopeReachMm = 5.0;  // the seam's track at a profile: a line through the roots within this
constexpr double kMaxSlope = 0.577;    // tan 30 degrees: a steeper track is no seam (two clusters of roots)
constexpr double kGateMm = 1.0;        // a joint this far off the track is not the seam's

// The first pass's seam near line i, per side: a line in travel through the usable roots of the
// same sensor within kSlopeReachMm. Robust as the tracker is: the roots beyond max(0.25 mm, 3 MAD)
// of their median dropped first (a bead's steep flank taken for the web gives a second cluster;
// a median stays in the larger), then those beyond it from the line, and the line refitted.
struct Track {
  bool ok[2] = {false, false};
  double u[2] = {0, 0}, v[2] = {0, 0};  // the root at line i's travel
  double du = 0, dv = 0;                // the motion per mm of travel (the sides' slopes by their roots)
};

struct Roots {
  std::vector<std::array<double, 3>> r;  // dt, u, v
  std::vector<char> use;
  double au = 0, av = 0, bu = 0, bv = 0;
  double dist(std::size_t k, bool line) const {
    const auto& x = r[k];
    return std::hypot(x[1] - au - (line ? bu * x[0] : 0.0), x[2] - av - (line ? bv * x[0] : 0.0));
  }
  std::size_t drop(bool line) {
    std::vector<double> res;
    for (std::size_t k = 0; k < r.size(); ++k)
      if (use[k]) res.push_back(dist(k, line));
    if (res.empty()) return 0;
    std::nth_element(res.begin(), res.begin() + static_cast<std::ptrdiff_t>(res.size() / 2), res.end());
    const double lim = std::max(0.25, 3 * 1.4826 * res[res.size() / 2]);
    std::size_t kept = 0;
    for (std::size_t k = 0; k < r.size(); ++k) kept += (use[k] = use[k] && dist(k, line) <= lim) ? 1u : 0u;
    return kept;
  }
  bool fit() {
    double s = 0, st = 0, stt = 0, su = 0, stu = 0, sv = 0, stv = 0;
    for (std::size_t k = 0; k < r.size(); ++k) {
      if (!use[k]) continue;
      const auto& x = r[k];
      s += 1, st += x[0], stt += x[0] * x[0], su += x[1], stu += x[0] * x[1], sv += x[2], stv += x[0] * x[2];
    }
    const double den = s * stt - st * st;
    if (s < 3 || !(den > 1e-9 * s * s)) return false;
    bu = (s * stu - st * su) / den, bv = (s * stv - st * sv) / den;
    au = (su - bu * st) / s, av = (sv - bv * st) / s;
    return true;
  }
};

Track seam_track(const ProfilePool& pool, const std::vector<LineJoints>& first, std::size_t i, float min_quality) {
  Track tr;
  double wsum = 0, su = 0, sv = 0;
  for (int si = 0; si < 2; ++si) {
    Roots ro;
    pool.each_near(i, kSlopeReachMm, [&](std::size_t k) {
      for (int q = 0; q < first[k].n; ++q) {
        const ss::seam::Joint& j = first[k].j[q];
        if ((j.side > 0) == (si == 1) && j.quality >= min_quality)
          ro.r.push_back({pool.lines()[k].travel - pool.lines()[i].travel, static_cast<double>(j.root[0]), static_cast<double>(j.root[1])});
      }
    });
    if (ro.r.size() < 3) continue;
    ro.use.assign(ro.r.size(), 1);
    std::vector<double> cu, cv;
    for (const auto& x : ro.r) cu.push_back(x[1]), cv.push_back(x[2]);
    std::nth_element(cu.begin(), cu.begin() + static_cast<std::ptrdiff_t>(cu.size() / 2), cu.end());
    std::nth_element(cv.begin(), cv.begin() + static_cast<std::ptrdiff_t>(cv.size() / 2), cv.end());
    ro.au = cu[cu.size() / 2], ro.av = cv[cv.size() / 2];
    if (ro.drop(false) < 3 || !ro.fit() || ro.drop(true) < 3 || !ro.fit()) continue;
    if (std::hypot(ro.bu, ro.bv) > kMaxSlope) continue;
    tr.ok[si] = true;
    tr.u[si] = ro.au, tr.v[si] = ro.av;
    std::size_t kept = 0;
    for (char c : ro.use) kept += c ? 1u : 0u;
    const double w = static_cast<double>(kept);
    wsum += w, su += w * ro.bu, sv += w * ro.bv;
  }
  if (wsum > 0) tr.du = su / wsum, tr.dv = sv / wsum;
  return tr;
}

// Drops the joints more than kGateMm off the first pass's track of their side (where it has one).
int gate(const Track& tr, ss::seam::Joint* j, int n) {
  int m = 0;
  for (int k = 0; k < n; ++k) {
    const int si = j[k].side > 0 ? 1 : 0;
    if (tr.ok[si] && std::hypot(static_cast<double>(j[k].root[0]) - tr.u[si], static_cast<double>(j[k].root[1]) - tr.v[si]) > kGateMm)
      continue;
    j[m++] = j[k];
  }
  return m;
}

// A joint short of plate points or with holes in its bead: a wider pool may do better.
bool wants_more(const ss::seam::Joint* j, int n) {
  if (n == 0) return true;
  for (int q = 0; q < n; ++q)
    if (j[q].reasons & (ss::seam::kReasonFewPoints | ss::seam::kReasonOcclusion)) return true;
  return false;
}

// The seam of a reduced cloud's profiles: a first pass of every line pooled within h0 as it lies,
// then each line's joints from its pool moved along the seam, widened by h0 at a time up to hmax
// while a joint is short of points or has holes: the first clean candidate (every joint without
// kReasonFewPoints or kReasonOcclusion), else the best total quality of all tried; a joint more
// than kGateMm off the first pass's track of its side is not the seam's. The chosen candidate's
// joints go to the tracker in the lines' order, and the line is counted from it: a profile with or
// without a joint (stage), its joints (*joints), those the gate dropped from it (*off_track), and
// whether a window wider than h0 was tried (*wider). Returns the widest window a chosen one used.
double seam_of_pools(const ProfilePool& pool, double h0, double hmax, float min_quality, SeamStage& stage, std::uint64_t* joints,
                     std::uint64_t* wider, std::uint64_t* off_track) {
  const auto& lines = pool.lines();
  std::vector<LineJoints> first(lines.size());
  std::vector<ss::Point> group;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    pool.pool(i, h0, 0.0, 0.0, group);
    first[i].n = stage.joints(group.data(), group.size(), first[i].j);
  }
  double widest = h0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const Track tr = seam_track(pool, first, i, min_quality);
    const double du = tr.du, dv = tr.dv;
    LineJoints best, cand;
    double best_q = -1, best_h = h0;
    int best_off = 0;
    bool widened = false;
    for (double h = h0; h <= hmax + 1e-9; h += h0) {
      widened = widened || h > h0;
      pool.pool(i, h, du, dv, group);
      const int found = stage.joints(group.data(), group.size(), cand.j);
      cand.n = gate(tr, cand.j, found);
      const bool clean = !wants_more(cand.j, cand.n);
      double q = 0;
      for (int k = 0; k < cand.n; ++k) q += static_cast<double>(cand.j[k].quality);
      if (clean || q > best_q) best = cand, best_q = q, best_h = h, best_off = found - cand.n;
      if (clean) break;
    }
    widest = std::max(widest, best_h);
    for (int k = 0; k < best.n; ++k) stage.track(best.j[k]);
    stage.count_profile(best.n);
    *joints += static_cast<std::uint64_t>(best.n);
    *off_track += static_cast<std::uint64_t>(best_off);
    *wider += widened ? 1u : 0u;
  }
  return widest;
}

// The seam stage over the groups: a reduced cloud's profiles pooled, slices alone moved and gated
// (seam_of_pools), raw profiles as they lie; the vertices and counts into run.
void run_stage(const SeamFileOptions& o, const ProfilePool& pool, const ss::seam::JointConfig& jc, const ss::seam::TrackerConfig& tc,
               bool pooled, bool tracked, SeamFileRun& run) {
  // Pools: from half a seam step (the slices' thickness, centred) up to half the tracker's window.
  const double h0 = o.pool_mm > 0 ? o.pool_mm : 0.5 * static_cast<double>(tc.step_mm);
  const double hmax = o.pool_mm > 0 ? o.pool_mm : std::max(h0, 0.5 * static_cast<double>(tc.window_mm));
  std::size_t largest = 1;
  for (const Scanline& l : pool.lines()) largest = std::max(largest, l.end - l.begin);
  if (pooled) largest = pool.largest(hmax);
  SeamStage stage(jc, tc, static_cast<std::uint32_t>(largest), [&](const ss::seam::SeamVertex& v) { run.vertices.push_back(v); });
  std::vector<float> xf;
  if (!o.transform.empty()) {
    xf = read_transform(o.transform, "seam");
    stage.set_transform(xf.data());
  }
  std::uint64_t joints = 0;
  if (pooled) {
    run.pool_mm = seam_of_pools(pool, h0, hmax, tc.min_quality, stage, &joints, &run.pooled_wider, &run.off_track);
  } else if (tracked) {
    // Slices: each one alone, its points moved along the seam into its mean travel's plane, and its
    // joints gated by the first pass's track.
    std::uint64_t none = 0;
    (void)seam_of_pools(pool, 1e-6, 1e-6, tc.min_quality, stage, &joints, &none, &run.off_track);
  } else {
    std::vector<ss::Point> group;
    for (std::size_t i = 0; i < pool.lines().size(); ++i) {
      pool.points_of(i, group);
      joints += static_cast<std::uint64_t>(stage.profile(group.data(), group.size(), 0));
    }
  }
  stage.flush();
  run.profiles = stage.profiles;
  run.with_joint = stage.with_joint;
  run.without_joint = stage.without_joint;
  run.joints = joints;
  run.stats = stage.stats();
  run.extract_seconds = stage.extract_seconds;
}

// The file, whole: its finite points in millimetres and their group key (profile, sensor).
struct FilePoints {
  std::vector<ss::Point> pts;
  std::vector<double> key_profile;
  std::vector<int> key_sensor;
  std::uint64_t nonfinite = 0;
  int class_prop = -1;  // a 'class' property: simplify wrote the cloud
  bool scanlines = false, organized = false;
  CloudUnits units;
};

// A point's 'sensor' value as an index: a whole number within 0..kMaxSensor, else the file is refused.
int sensor_id(const std::string& file, std::size_t row, double v) {
  if (!(v >= 0 && v <= kMaxSensor && v == std::floor(v))) {
    std::ostringstream s;
    s << v;
    die("seam: " + file + ": point " + std::to_string(row) + ": sensor " + s.str() + " is not a sensor id (a whole number within 0.." +
        std::to_string(static_cast<int>(kMaxSensor)) + ")", 1);
  }
  return static_cast<int>(v);
}

FilePoints read_points(const SeamFileOptions& o) {
  FilePoints fp;
  std::string err;
  auto reader = ss::io::CloudReader::open(o.in, &err);
  if (!reader) die(err, 1);
  const ss::io::CloudInfo& info = reader->info();
  fp.units = cloud_units(o.units, o.in, info);
  if (o.say_units) say_units(o.in, fp.units);
  const float to_mm = fp.units.to_mm;
  int sensor_prop = -1;
  for (std::size_t i = 0; i < info.extras.size(); ++i) {
    if (info.extras[i].name == "sensor") sensor_prop = static_cast<int>(i);
    if (info.extras[i].name == "class") fp.class_prop = static_cast<int>(i);
  }
  fp.scanlines = info.scan_property >= 0 || info.organized;
  fp.organized = info.organized;
  Progress progress(!o.quiet);
  std::vector<ss::Point> batch(65536);
  std::vector<unsigned char> ex(65536 * std::max<std::size_t>(info.extras_stride, 1));
  for (std::size_t row = 0;;) {
    const long got = reader->read(batch.data(), info.extras_stride ? ex.data() : nullptr, batch.size(), &err);
    if (got < 0) die(err, 1);
    if (got == 0) break;
    for (long i = 0; i < got; ++i, ++row) {
      ss::Point p = batch[static_cast<std::size_t>(i)];
      p.x_mm *= to_mm;
      p.y_mm *= to_mm;
      p.z_mm *= to_mm;
      if (!ss::is_finite(p)) {
        ++fp.nonfinite;
        continue;
      }
      const unsigned char* rec = ex.data() + static_cast<std::size_t>(i) * info.extras_stride;
      fp.pts.push_back(p);
      fp.key_profile.push_back(info.scan_property >= 0
                                   ? ss::io::extra_value(rec, info.extras[static_cast<std::size_t>(info.scan_property)])
                                   : info.organized ? static_cast<double>(row / std::max<std::size_t>(info.width, 1)) : 0.0);
      fp.key_sensor.push_back(sensor_prop >= 0 ? sensor_id(o.in, row, ss::io::extra_value(rec, info.extras[static_cast<std::size_t>(sensor_prop)])) : 0);
    }
    if (fp.pts.size() > kMaxPoints) die(o.in + ": more than " + std::to_string(kMaxPoints) + " points; seam reads the file whole", 1);
    progress.update(reader->file_size() ? static_cast<double>(reader->position()) / static_cast<double>(reader->file_size()) : 0.0,
                    fp.pts.size());
  }
  progress.done();
  return fp;
}

}  // namespace

SeamFileRun seam_of_file(const SeamFileOptions& o) {
  SeamFileRun run;
  FilePoints fp = read_points(o);
  std::vector<ss::Point>& pts = fp.pts;
  std::vector<double>& key_profile = fp.key_profile;
  const std::vector<int>& key_sensor = fp.key_sensor;
  const std::uint64_t nonfinite = fp.nonfinite;
  const int class_prop = fp.class_prop;
  const std::uint64_t points_in = pts.size() + nonfinite;

  const bool scanlines = fp.scanlines;
  // Groups in the order of their key (profile or slice, then sensor).
  std::vector<std::size_t> order(pts.size());
  auto sort_groups = [&] {
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return key_profile[a] != key_profile[b] ? key_profile[a] < key_profile[b] : key_sensor[a] < key_sensor[b];
    });
  };
  auto group_end = [&](std::size_t i) {
    std::size_t j = i;
    while (j < order.size() && key_profile[order[j]] == key_profile[order[i]] && key_sensor[order[j]] == key_sensor[order[i]]) ++j;
    return j;
  };
  sort_groups();

  // The travel axis: given; else the way the first profiles' centroids advance; else the axis the
  // cloud extends furthest along (a seam runs the length of the plate).
  unsigned ta = 0;
  std::string axis_source = "given";
  if (!o.travel_axis.empty()) {
    ta = axis_of(o.travel_axis[0]);
  } else {
    ss::calibrate::TravelAxisDetector det;
    std::vector<ss::Point> g;
    for (std::size_t i = 0; scanlines && i < order.size() && !det.full();) {
      const std::size_t j = group_end(i);
      g.clear();
      for (std::size_t k = i; k < j; ++k) g.push_back(pts[order[k]]);
      det.add(g.data(), g.size());
      i = j;
    }
    const auto v = det.verdict();
    if (scanlines && v.decided && v.advances) {
      ta = v.axis;
      axis_source = "detected";
    } else if (!pts.empty()) {
      float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
      for (const auto& p : pts)
        for (unsigned a = 0; a < 3; ++a) lo[a] = std::min(lo[a], coord(p, a)), hi[a] = std::max(hi[a], coord(p, a));
      for (unsigned a = 1; a < 3; ++a) ta = hi[a] - lo[a] > hi[ta] - lo[ta] ? a : ta;
      axis_source = "longest";
    }
  }
  const bool slices = o.slice_mm > 0 || !scanlines;
  const double slice = o.slice_mm > 0 ? o.slice_mm : static_cast<double>(o.tc.step_mm);  // mm, as the points
  if (slices) {
    for (std::size_t i = 0; i < pts.size(); ++i) key_profile[i] = std::floor(static_cast<double>(coord(pts[i], ta)) / slice);
    sort_groups();
  }
  const bool pooled = !slices && class_prop >= 0;  // a reduced cloud with profiles
  const bool tracked = pooled || slices;            // not the raw profiles: their joints stand alone
  ss::seam::JointConfig jc = o.jc;
  jc.travel_axis = static_cast<std::uint8_t>(ta);
  if (!o.up.empty()) {
    set_up(o.up, ta, jc);
  } else {
    jc.up_u = 0.0f;  // the second cross axis: z, unless z is the travel axis (then y)
    jc.up_v = 1.0f;
  }
  ss::seam::TrackerConfig tc = o.tc;
  tc.travel_axis = static_cast<std::uint8_t>(ta);
  // The groups: one a profile (or slice), or a reduced cloud's profiles to pool.
  std::vector<Scanline> lines;
  for (std::size_t i = 0; i < order.size();) {
    const std::size_t j = group_end(i);
    double t = 0;
    for (std::size_t k = i; k < j; ++k) t += static_cast<double>(coord(pts[order[k]], ta));
    lines.push_back({i, j, t / static_cast<double>(j - i), key_sensor[order[i]]});
    i = j;
  }
  const ProfilePool pool(pts, order, std::move(lines), ta);
  run_stage(o, pool, jc, tc, pooled, tracked, run);
  run.pooled = pooled;
  run.gated = tracked;
  run.points = std::move(pts);
  run.points_in = points_in;
  run.nonfinite = nonfinite;
  run.slices = slices;
  run.organized = fp.organized;
  run.slice = slice;
  run.travel_axis = ta;
  run.axis_source = axis_source;
  run.units = fp.units;
  run.tc = tc;
  return run;
}

}  // namespace cli
