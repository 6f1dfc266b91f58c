#include "seamstream/host/sim.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>

namespace seamstream {

const char* sim_label_name(SimLabel l) noexcept {
  switch (l) {
    case SimLabel::kNone: return "none";
    case SimLabel::kFlange: return "flange";
    case SimLabel::kWeb: return "web";
    case SimLabel::kWeld: return "weld";
    case SimLabel::kOutlier: return "outlier";
  }
  return "unknown";
}

namespace {
constexpr float kPi = 3.14159265358979f;
constexpr float kInf = std::numeric_limits<float>::infinity();

// Ray (sy, sz) + t (dy, dz) against segment p0-p1; returns t or inf.
float hit_segment(float sy, float sz, float dy, float dz, float y0, float z0, float y1, float z1) {
  const float ey = y1 - y0, ez = z1 - z0;
  const float det = dy * (-ez) - dz * (-ey);
  if (std::fabs(det) < 1e-12f) return kInf;
  const float ry = y0 - sy, rz = z0 - sz;
  const float t = (ry * (-ez) - rz * (-ey)) / det;
  const float s = (dy * rz - dz * ry) / det;
  if (t <= 0.0f || s < 0.0f || s > 1.0f) return kInf;
  return t;
}
}  // namespace

ProfileSim::ProfileSim(const SimConfig& cfg) noexcept : cfg_(cfg), rng_(cfg.seed) {
  if (cfg_.sensors < 1) cfg_.sensors = 1;
  if (cfg_.sensors > 2) cfg_.sensors = 2;
  if (!(cfg_.travel_step_mm > 0.0f)) cfg_.travel_step_mm = 0.25f;
  steps_ = static_cast<std::size_t>(std::floor(cfg_.length_mm / cfg_.travel_step_mm)) + 1;
  // Spatter: its own generator, so a scan without it is the same scan as before it existed.
  if (cfg_.spatter_per_m > 0.0f) {
    Rng r(cfg_.seed ^ 0x5BA77E5ull);
    const double want = static_cast<double>(cfg_.spatter_per_m) * static_cast<double>(cfg_.length_mm) / 1000.0 * 2.0;
    ndrops_ = static_cast<std::uint32_t>(std::min<double>(want, kMaxDroplets));
    const float half_tw = 0.5f * cfg_.web_thickness_mm;
    for (std::uint32_t i = 0; i < ndrops_; ++i) {
      Droplet& d = drops_[i];
      d.x = r.uniform() * cfg_.length_mm;
      d.sgn = r.uniform() < 0.5f ? -1.0f : 1.0f;
      d.y = half_tw + std::max(cfg_.weld_leg_mm, cfg_.tack_leg_mm) + 1.0f + 10.0f * r.uniform();
      d.r = 0.3f + 0.5f * r.uniform();
    }
  }
}

void ProfileSim::reset() noexcept {
  line_ = 0;
  rng_ = Rng(cfg_.seed);
}

bool ProfileSim::in_tack(float x) const noexcept {
  if (!(cfg_.tack_every_mm > 0.0f)) return false;
  const float phase = std::fmod(x, cfg_.tack_every_mm) - 0.5f * cfg_.tack_every_mm;
  return std::fabs(phase) < 0.5f * cfg_.tack_length_mm;
}

// The bead at x: the weld's, or a tack's where it is larger. The arc is a circle through both toes
// bulging h outward (h > 0) or inward (h < 0) at the chord's middle.
ProfileSim::Bead ProfileSim::bead_at(float x) const noexcept {
  Bead b;
  b.leg = cfg_.weld_leg_mm;
  b.h = cfg_.weld_convexity_mm;
  if (in_tack(x) && cfg_.tack_leg_mm > b.leg) {
    if (!(b.leg > 0.0f)) b.h = 0.0f;
    b.leg = cfg_.tack_leg_mm;
  }
  if (!(b.leg > 0.0f)) return Bead{};
  const float half_tw = 0.5f * cfg_.web_thickness_mm;
  const float c = b.leg * std::sqrt(2.0f);
  b.h = std::clamp(b.h, -0.4f * c, 0.4f * c);
  const float a = std::fabs(b.h);
  if (a > 0.0f) {
    b.r = (c * c / 4.0f + a * a) / (2.0f * a);
    const float my = half_tw + 0.5f * b.leg, mz = 0.5f * b.leg;
    const float n = 1.0f / std::sqrt(2.0f);
    const float off = b.h > 0.0f ? -(b.r - a) : (b.r - a);  // centre toward the root (convex) or away
    b.cy = my + n * off;
    b.cz = mz + n * off;
    b.lim = b.r - a;
  }
  return b;
}

bool ProfileSim::near_toe(float y, float z, float leg) const noexcept {
  const float ay = std::fabs(y);
  const float half_tw = 0.5f * cfg_.web_thickness_mm;
  const float m = cfg_.weld_zone_margin_mm;
  if (std::fabs(z) < 1e-3f && ay < half_tw + leg + m && ay >= half_tw) return true;  // flange near toe
  if (std::fabs(ay - half_tw) < 1e-3f && z < leg + m && z >= 0.0f) return true;     // web near toe
  return false;
}

ProfileSim::Hit ProfileSim::cast(float sy, float sz, float dy, float dz, const Bead& bd, float x) const noexcept {
  Hit best{kInf, 0, 0, SimLabel::kNone};
  const float half_w = 0.5f * cfg_.flange_width_mm, half_tw = 0.5f * cfg_.web_thickness_mm;
  const float tf = cfg_.flange_thickness_mm, hw = cfg_.web_height_mm, leg = bd.leg;
  const float gap = std::max(0.0f, cfg_.root_gap_mm);
  for (int side = 0; side < 2; ++side) {
    // Cast against the right half; the left half is the mirror image.
    const float my = side == 0 ? sy : -sy, mdy = side == 0 ? dy : -dy;
    auto consider = [&](float t, SimLabel l) {
      if (t < best.t) {
        best.t = t;
        const float py = my + t * mdy;
        best.y = side == 0 ? py : -py;
        best.z = sz + t * dz;
        best.label = l;
      }
    };
    consider(hit_segment(my, sz, mdy, dz, half_tw + leg, 0, half_w, 0), SimLabel::kFlange);
    consider(hit_segment(my, sz, mdy, dz, half_w, 0, half_w, -tf), SimLabel::kFlange);
    consider(hit_segment(my, sz, mdy, dz, half_tw, std::max(leg, gap), half_tw, hw), SimLabel::kWeb);
    consider(hit_segment(my, sz, mdy, dz, 0, hw, half_tw, hw), SimLabel::kWeb);
    if (gap > 0.0f && !(leg > 0.0f)) {  // an open joint with a gap: the flange under the web, its bottom face
      consider(hit_segment(my, sz, mdy, dz, 0, 0, half_tw, 0), SimLabel::kFlange);
      consider(hit_segment(my, sz, mdy, dz, 0, gap, half_tw, gap), SimLabel::kWeb);
    }
    if (bd.r > 0.0f) {
      // Ray against the bead circle; the first root on the bead's arc (the outer arc of a convex
      // bead, the inner one of a concave bead).
      const float oy = my - bd.cy, oz = sz - bd.cz;
      const float b = oy * mdy + oz * dz;
      const float c = oy * oy + oz * oz - bd.r * bd.r;
      const float disc = b * b - c;
      if (disc >= 0.0f) {
        const float sq = std::sqrt(disc);
        for (float t : {-b - sq, -b + sq}) {
          if (t <= 0.0f) continue;
          const float py = my + t * mdy - bd.cy, pz = sz + t * dz - bd.cz;
          const float along = (py + pz) / std::sqrt(2.0f);
          if (bd.h > 0.0f ? along >= bd.lim : along <= -bd.lim) {
            consider(t, SimLabel::kWeld);
            break;
          }
        }
      }
    } else if (leg > 0.0f) {
      consider(hit_segment(my, sz, mdy, dz, half_tw, leg, half_tw + leg, 0), SimLabel::kWeld);
    }
    // Spatter droplets on this half's flange: spheres cut by the profile's plane.
    const float want = side == 0 ? 1.0f : -1.0f;
    for (std::uint32_t i = 0; i < ndrops_; ++i) {
      const Droplet& d = drops_[i];
      const float dx = x - d.x;
      if (d.sgn != want || std::fabs(dx) >= d.r) continue;
      const float rc2 = d.r * d.r - dx * dx;
      const float oy = my - d.y, oz = sz;
      const float b = oy * mdy + oz * dz;
      const float disc = b * b - (oy * oy + oz * oz - rc2);
      if (disc < 0.0f) continue;
      const float t = -b - std::sqrt(disc);
      if (t > 0.0f && sz + t * dz >= 0.0f) consider(t, SimLabel::kFlange);
    }
  }
  return best;
}

SimSeamTruth ProfileSim::seam_truth(float x, int side) const noexcept {
  const Bead b = bead_at(x);
  const float half_tw = 0.5f * cfg_.web_thickness_mm;
  const float s = side < 0 ? -1.0f : 1.0f;
  const float roll = cfg_.tilt_deg * kPi / 180.0f;
  const float cr = std::cos(roll), sr = std::sin(roll);
  auto pose = [&](float y, float z, float* out) {  // the plate's roll, then its warp (as next() does)
    out[0] = cr * y - sr * z;
    out[1] = sr * y + cr * z + cfg_.warp_mm * std::sin(kPi * x / cfg_.length_mm) * std::cos(kPi * y / cfg_.flange_width_mm);
  };
  SimSeamTruth t{};
  pose(s * half_tw, 0.0f, t.root);
  pose(s * (half_tw + b.leg), 0.0f, t.toe_flange);
  pose(s * half_tw, b.leg, t.toe_web);
  t.leg_mm = b.leg;
  t.convexity_mm = b.leg > 0.0f ? b.h : 0.0f;
  t.root_gap_mm = std::max(0.0f, cfg_.root_gap_mm);
  t.tack = in_tack(x) && cfg_.tack_leg_mm > cfg_.weld_leg_mm;
  return t;
}

bool ProfileSim::next(Point* buf, Scanline* out) noexcept {
  if (line_ >= scanlines()) return false;
  const std::size_t step = line_ / cfg_.sensors;
  const std::uint32_t sensor = static_cast<std::uint32_t>(line_ % cfg_.sensors);
  ++line_;
  const float x = static_cast<float>(step) * cfg_.travel_step_mm;
  // Sensor pose: aimed at its weld's centre, tilted from vertical toward the web.
  const float half_tw = 0.5f * cfg_.web_thickness_mm;
  const float side = (cfg_.sensors == 2 && sensor == 0) ? -1.0f : 1.0f;
  const float aim_y = side * (half_tw + 0.5f * cfg_.weld_leg_mm), aim_z = 0.5f * cfg_.weld_leg_mm;
  const float tilt = cfg_.sensor_tilt_deg * kPi / 180.0f;
  const float sy = aim_y + side * cfg_.standoff_mm * std::sin(tilt);
  const float sz = aim_z + cfg_.standoff_mm * std::cos(tilt);
  const float centre = std::atan2(aim_z - sz, aim_y - sy);
  const float fan = cfg_.fan_deg * kPi / 180.0f;
  const float roll = cfg_.tilt_deg * kPi / 180.0f;
  const float cr = std::cos(roll), sr = std::sin(roll);
  const std::uint32_t n = cfg_.points_per_profile;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Bead bead = bead_at(x);
  for (std::uint32_t i = 0; i < n; ++i) {
    const float a = centre - 0.5f * fan + fan * (static_cast<float>(i) + 0.5f) / static_cast<float>(n);
    const float dy = std::cos(a), dz = std::sin(a);
    Hit h = cast(sy, sz, dy, dz, bead, x);
    Point& p = buf[i];
    p.x_mm = x;
    p.intensity = 0.0f;
    SimLabel label = h.label;
    if (label == SimLabel::kFlange || label == SimLabel::kWeb) {
      if (near_toe(h.y, h.z, bead.leg)) label = SimLabel::kWeld;
    }
    const bool dropped = rng_.uniform() < cfg_.dropout;
    const bool outlier = rng_.uniform() < cfg_.outlier;
    float t = h.t;
    if (outlier && std::isfinite(t)) {
      t *= 0.3f + 0.9f * rng_.uniform();
      label = SimLabel::kOutlier;
    }
    if (dropped || !std::isfinite(t)) {
      p.y_mm = p.z_mm = nan;
      p.tag = static_cast<std::uint32_t>(SimLabel::kNone) | (sensor << 4);
      continue;
    }
    t += static_cast<float>(rng_.normal()) * cfg_.range_noise_mm;
    float y = sy + t * dy, z = sz + t * dz;
    // A reflection off the web: near the joint, the spot seen in the web's mirror (behind its face).
    // Its own draw only when on, so a scan without reflections is the scan it always was.
    if (cfg_.reflection > 0.0f && label != SimLabel::kOutlier && std::fabs(y) >= half_tw &&
        std::fabs(y) - half_tw + z < 12.0f && rng_.uniform() < cfg_.reflection) {
      y = (y < 0.0f ? -1.0f : 1.0f) * (2.0f * half_tw - std::fabs(y));
      label = SimLabel::kOutlier;
    }
    // Plate pose: roll about the travel axis, then a smooth warp.
    float yy = cr * y - sr * z;
    float zz = sr * y + cr * z;
    zz += cfg_.warp_mm * std::sin(kPi * x / cfg_.length_mm) * std::cos(kPi * y / cfg_.flange_width_mm);
    p.y_mm = yy;
    p.z_mm = zz;
    p.intensity = label == SimLabel::kWeld ? 180.0f : 120.0f;
    p.tag = static_cast<std::uint32_t>(label) | (sensor << 4);
  }
  out->header.sensor_id = sensor;
  out->header.sequence = static_cast<std::uint32_t>(line_ - 1);
  out->header.timestamp_ns = static_cast<std::uint64_t>(step) * 100000ull;  // 10 kHz profile rate
  out->header.travel_mm = static_cast<double>(x);
  out->header.flags = 0;
  out->points = buf;
  out->count = n;
  return true;
}

}  // namespace seamstream
