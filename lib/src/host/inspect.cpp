// Inspection against the nominal T-profile. See host/inspect.hpp and docs/inspection.md.
#include "seamstream/host/inspect.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include <Eigen/Eigenvalues>

namespace seamstream::inspect {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Signed distance of p from an axis-aligned box [lo, hi] in the (y, z) plane.
double sd_box(double y, double z, double y0, double y1, double z0, double z1) {
  const double cy = 0.5 * (y0 + y1), cz = 0.5 * (z0 + z1), hy = 0.5 * (y1 - y0), hz = 0.5 * (z1 - z0);
  const double dy = std::fabs(y - cy) - hy, dz = std::fabs(z - cz) - hz;
  return std::hypot(std::max(dy, 0.0), std::max(dz, 0.0)) + std::min(std::max(dy, dz), 0.0);
}

// Signed distance from a triangle (the exact 2-D polygon form: nearest edge, sign by winding).
double sd_triangle(double py, double pz, const double a[2], const double b[2], const double c[2]) {
  const double* v[3] = {a, b, c};
  double d = std::numeric_limits<double>::max(), s = 1.0;
  for (int i = 0, j = 2; i < 3; j = i++) {
    const double ey = v[j][0] - v[i][0], ez = v[j][1] - v[i][1];
    const double wy = py - v[i][0], wz = pz - v[i][1];
    const double h = std::clamp((wy * ey + wz * ez) / (ey * ey + ez * ez), 0.0, 1.0);
    d = std::min(d, std::hypot(wy - ey * h, wz - ez * h));
    const bool c1 = pz >= v[i][1], c2 = pz < v[j][1], c3 = ey * wz > ez * wy;
    if ((c1 && c2 && c3) || (!c1 && !c2 && !c3)) s = -s;
  }
  return s * d;
}

// One bead (side +1 or -1): the fillet triangle (root, toes) with the convex cap (a circular
// segment beyond the toe chord) added, or a concave one taken away; the simulator's geometry.
double sd_bead(const TProfile& t, int side, double y, double z) {
  const double leg = t.weld_leg, htw = 0.5 * t.web_thickness, s = side;
  const double root[2] = {s * htw, 0}, tf[2] = {s * (htw + leg), 0}, tw[2] = {s * htw, leg};
  const double tri = sd_triangle(y, z, root, tf, tw);
  const double c = leg * std::sqrt(2.0);
  const double h = std::clamp(t.convexity, -0.4 * c, 0.4 * c), a = std::fabs(h);
  if (a == 0) return tri;
  const double r = (c * c / 4 + a * a) / (2 * a);
  const double ny = s / std::sqrt(2.0), nz = 1 / std::sqrt(2.0);  // the chord's outward normal
  const double my = s * (htw + 0.5 * leg), mz = 0.5 * leg;
  const double off = h > 0 ? -(r - a) : (r - a);
  const double disk = std::hypot(y - (my + ny * off), z - (mz + nz * off)) - r;
  if (h > 0) {
    const double beyond = -((y - my) * ny + (z - mz) * nz);  // < 0 on the chord's outer side
    return std::min(tri, std::max(disk, beyond));
  }
  return std::max(tri, -disk);
}

// A plane fitted to points by total least squares: centroid, unit normal.
struct Plane {
  Eigen::Vector3d c = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::UnitZ();
  std::size_t points = 0;
};
Plane fit(const std::vector<Eigen::Vector3d>& pts) {
  Plane p;
  p.points = pts.size();
  if (pts.size() < 3) return p;
  for (const auto& q : pts) p.c += q;
  p.c /= double(pts.size());
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (const auto& q : pts) m += (q - p.c) * (q - p.c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m);
  p.n = es.eigenvectors().col(0);
  return p;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size())));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}


}  // namespace

bool parse_tprofile(const std::string& spec, TProfile* t, std::string* err) {
  std::size_t at = 0;
  while (at < spec.size()) {
    const std::size_t comma = std::min(spec.find(',', at), spec.size());
    const std::string item = spec.substr(at, comma - at);
    at = comma + 1;
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    const std::string key = item.substr(0, eq);
    char* end = nullptr;
    const double v = eq == std::string::npos ? std::nan("") : std::strtod(item.c_str() + eq + 1, &end);
    if (eq == std::string::npos || end == item.c_str() + eq + 1 || *end != '\0' || !std::isfinite(v)) {
      *err = "'" + item + "' is not KEY=NUMBER";
      return false;
    }
    double* slot = key == "length"             ? &t->length
                   : key == "flange_width"     ? &t->flange_width
                   : key == "flange_thickness" ? &t->flange_thickness
                   : key == "web_height"       ? &t->web_height
                   : key == "web_thickness"    ? &t->web_thickness
                   : key == "weld_leg"         ? &t->weld_leg
                   : key == "convexity"        ? &t->convexity
                                               : nullptr;
    if (!slot) {
      *err = "unknown key '" + key +
             "' (length, flange_width, flange_thickness, web_height, web_thickness, weld_leg, convexity; millimetres)";
      return false;
    }
    *slot = v;
  }
  if (!(t->length > 0 && t->flange_width > t->web_thickness && t->flange_thickness > 0 && t->web_height > 0 && t->web_thickness > 0 &&
        t->weld_leg >= 0 && t->flange_width > t->web_thickness + 2 * t->weld_leg)) {
    *err = "the T-profile's sizes must be positive and its flange wider than the web and both welds";
    return false;
  }
  return true;
}

double signed_distance(const TProfile& t, double y, double z) {
  // Inside or out: the union of the flange, the web and the beads (each test exact).
  const double hw = 0.5 * t.flange_width, htw = 0.5 * t.web_thickness, leg = t.weld_leg, tf = t.flange_thickness;
  double in = std::min(sd_box(y, z, -hw, hw, -tf, 0), sd_box(y, z, -htw, htw, 0, t.web_height));
  if (leg > 0) in = std::min({in, sd_bead(t, 1, y, z), sd_bead(t, -1, y, z)});
  // How far: to the section's outline (a min of the parts' own distances would be wrong inside,
  // where one part's face is buried in another: under a bead, under the web).
  auto seg = [&](double y0, double z0, double y1, double z1) {
    const double ey = y1 - y0, ez = z1 - z0, wy = y - y0, wz = z - z0;
    const double h = std::clamp((wy * ey + wz * ez) / (ey * ey + ez * ez), 0.0, 1.0);
    return std::hypot(wy - ey * h, wz - ez * h);
  };
  double d = std::min({seg(-hw, -tf, hw, -tf), seg(-htw, t.web_height, htw, t.web_height)});
  for (int side : {1, -1}) {
    const double s = side;
    d = std::min({d, seg(s * hw, -tf, s * hw, 0), seg(s * hw, 0, s * (htw + leg), 0), seg(s * htw, leg, s * htw, t.web_height)});
    if (leg <= 0) continue;
    const double c = leg * std::sqrt(2.0), h = std::clamp(t.convexity, -0.4 * c, 0.4 * c), a = std::fabs(h);
    const double tfy = s * (htw + leg), twy = s * htw;
    if (a == 0) {
      d = std::min(d, seg(tfy, 0, twy, leg));
      continue;
    }
    const double r = (c * c / 4 + a * a) / (2 * a);
    const double ny = s / std::sqrt(2.0), nz = 1 / std::sqrt(2.0);
    const double my = s * (htw + 0.5 * leg), mz = 0.5 * leg;
    const double off = h > 0 ? -(r - a) : (r - a);
    const double cy = my + ny * off, cz = mz + nz * off;
    const double dc = std::hypot(y - cy, z - cz);
    // The nearest point of the whole circle is on the bead's arc when it lies on the apex's side
    // of the toe chord; else the nearest point of the arc is a toe.
    const double qy = dc > 0 ? cy + r * (y - cy) / dc : my, qz = dc > 0 ? cz + r * (z - cz) / dc : mz;
    const bool on_arc = ((qy - my) * ny + (qz - mz) * nz) * (h > 0 ? 1.0 : -1.0) >= 0;
    d = std::min(d, on_arc ? std::fabs(dc - r) : std::min(std::hypot(y - tfy, z), std::hypot(y - twy, z - leg)));
  }
  return in <= 0 ? -d : d;  // on a buried face (the bead's chord) the point is inside
}

std::vector<Point> nominal_cloud(const TProfile& t, double spacing, double x0, double x1) {
  // The section's outline as (y, z) points, spacing apart, then one copy a step along x.
  std::vector<std::pair<double, double>> sec;
  auto segment = [&](double y0, double z0, double y1, double z1) {
    const double len = std::hypot(y1 - y0, z1 - z0);
    const int n = std::max(1, int(std::ceil(len / spacing)));
    for (int i = 0; i < n; ++i) sec.push_back({y0 + (y1 - y0) * i / n, z0 + (z1 - z0) * i / n});
  };
  const double hw = 0.5 * t.flange_width, htw = 0.5 * t.web_thickness, leg = t.weld_leg;
  for (int s : {1, -1}) {
    segment(s * hw, -t.flange_thickness, s * hw, 0);       // the flange's edge face
    segment(s * hw, 0, s * (htw + leg), 0);                // its top, to the toe
    segment(s * htw, std::max(leg, 0.0), s * htw, t.web_height);  // a web face
    if (leg > 0) {
      // The bead, from toe to toe: points on the chord pushed out onto the surface by bisection
      // along the chord's normal (the signed distance is zero there).
      const int n = std::max(2, int(std::ceil(leg * std::sqrt(2.0) / spacing)));
      for (int i = 0; i <= n; ++i) {
        const double f = double(i) / n;
        const double cy = s * (htw + leg * (1 - f)), cz = leg * f;
        const double ny = s / std::sqrt(2.0), nz = 1 / std::sqrt(2.0);
        double lo = -0.5 * leg, hi = 0.5 * leg;
        for (int it = 0; it < 50; ++it) {
          const double m = 0.5 * (lo + hi);
          (signed_distance(t, cy + m * ny, cz + m * nz) < 0 ? lo : hi) = m;
        }
        sec.push_back({cy + lo * ny, cz + lo * nz});
      }
    }
  }
  segment(-htw, t.web_height, htw, t.web_height);  // the web's top
  std::vector<Point> out;
  const int steps = std::max(1, int(std::floor((x1 - x0) / spacing)));
  out.reserve(sec.size() * std::size_t(steps + 1));
  for (int k = 0; k <= steps; ++k)
    for (const auto& [y, z] : sec) out.push_back({float(x0 + k * spacing), float(y), float(z), 0, 0});
  return out;
}

Deviations summarise(const std::vector<float>& dev) {
  Deviations d;
  std::vector<double> a;
  a.reserve(dev.size());
  double sum = 0, sq = 0, sq1 = 0;
  std::size_t within = 0;
  for (float f : dev) {
    if (!std::isfinite(f)) continue;
    const double v = static_cast<double>(f);
    sum += v;
    sq += v * v;
    a.push_back(std::fabs(v));
    within += std::fabs(v) <= 0.3;
    if (std::fabs(v) > 1.0) ++d.beyond_1;
    else sq1 += v * v;
  }
  d.points = a.size();
  if (a.empty()) return d;
  const double n = double(a.size());
  d.mean = sum / n;
  d.rms = std::sqrt(sq / n);
  d.max_abs = *std::max_element(a.begin(), a.end());
  d.p95_abs = quantile(a, 0.95);
  d.within_0_3 = double(within) / n;
  d.rms_within_1 = d.points > d.beyond_1 ? std::sqrt(sq1 / double(d.points - d.beyond_1)) : 0.0;
  return d;
}

Deviations deviations(const std::vector<Point>& reg, const TProfile& t, std::vector<float>* dev) {
  dev->assign(reg.size(), std::nanf(""));
  for (std::size_t i = 0; i < reg.size(); ++i)
    if (is_finite(reg[i])) (*dev)[i] = float(signed_distance(t, static_cast<double>(reg[i].y_mm), static_cast<double>(reg[i].z_mm)));
  return summarise(*dev);
}

std::vector<Dimension> dimensions(const std::vector<Point>& reg, const TProfile& t) {
  const double gate = 2.0, margin = 2.0;
  const double hw = 0.5 * t.flange_width, htw = 0.5 * t.web_thickness, leg = t.weld_leg;
  std::vector<Eigen::Vector3d> top, face[2], web_top, edge[2];
  for (const Point& p : reg) {
    if (!is_finite(p)) continue;
    const double y = static_cast<double>(p.y_mm), z = static_cast<double>(p.z_mm), ay = std::fabs(y);
    const Eigen::Vector3d q(static_cast<double>(p.x_mm), y, z);
    const int s = y > 0 ? 1 : 0;
    // The flange top near the web (a warped plate bends away from it): the 40 mm beyond the toe.
    if (std::fabs(z) < gate && ay > htw + leg + margin && ay < std::min(hw - margin, htw + leg + margin + 40)) top.push_back(q);
    if (std::fabs(ay - htw) < gate && z > leg + margin && z < t.web_height - margin) face[s].push_back(q);
    if (std::fabs(z - t.web_height) < gate && ay < htw - 1.0) web_top.push_back(q);
    if (std::fabs(ay - hw) < gate && z < -1.0 && z > -t.flange_thickness - gate) edge[s].push_back(q);
  }
  std::vector<Dimension> out;
  auto add = [&](const std::string& name, double nominal, bool ok, double measured, std::size_t pts, const std::string& why) {
    Dimension d;
    d.name = name;
    d.nominal = nominal;
    d.ok = ok;
    d.measured = ok ? measured : 0;
    d.points = pts;
    d.why = ok ? "" : why;
    out.push_back(d);
  };
  const Plane f = fit(top);
  const bool have_top = top.size() >= 50;
  Eigen::Vector3d up = f.n.z() < 0 ? Eigen::Vector3d(-f.n) : f.n;
  // Web height: from the flange top plane to the centroid of the web's top, along the flange's normal.
  {
    const Plane w = fit(web_top);
    const bool ok = have_top && web_top.size() >= 20;
    add("web_height", t.web_height, ok, up.dot(w.c - f.c), web_top.size(),
        !have_top ? "too few flange top points near the web" : "too few points on the web's top");
  }
  // Web thickness: between the two face planes, along their mean normal; perpendicularity: each
  // face's normal against the flange plane's.
  const Plane fl = fit(face[0]), fr = fit(face[1]);
  const bool both = face[0].size() >= 50 && face[1].size() >= 50;
  {
    Eigen::Vector3d n = fr.n.dot(fl.n) < 0 ? Eigen::Vector3d(fl.n - fr.n) : Eigen::Vector3d(fl.n + fr.n);
    n.normalize();
    add("web_thickness", t.web_thickness, both, std::fabs(n.dot(fr.c - fl.c)), face[0].size() + face[1].size(),
        "the scan does not see both faces of the web");
  }
  for (int s = 0; s < 2; ++s) {
    const Plane& p = s ? fr : fl;
    const bool ok = have_top && face[s].size() >= 50;
    const double ang = std::acos(std::clamp(std::fabs(p.n.dot(up)), 0.0, 1.0)) * 180.0 / kPi;  // 90 when square
    add(s ? "web_perpendicularity_right" : "web_perpendicularity_left", 0.0, ok, 90.0 - ang, face[s].size(),
        "too few points on that web face or the flange");
  }
  // Flange width and thickness, where the scan reaches both edges (or one, for the thickness).
  {
    const Plane el = fit(edge[0]), er = fit(edge[1]);
    const bool ok = edge[0].size() >= 20 && edge[1].size() >= 20;
    Eigen::Vector3d n = er.n.dot(el.n) < 0 ? Eigen::Vector3d(el.n - er.n) : Eigen::Vector3d(el.n + er.n);
    n.normalize();
    add("flange_width", t.flange_width, ok, std::fabs(n.dot(er.c - el.c)), edge[0].size() + edge[1].size(),
        "the scan does not reach both edges of the flange");
    std::vector<double> depth;
    for (int s = 0; s < 2; ++s)
      for (const auto& q : edge[s]) depth.push_back(up.dot(f.c - q));
    const bool ok_t = have_top && depth.size() >= 20;
    // The edge face's lowest points seen (its 99.5% quantile below the top plane: a stray point
    // does not count): the bottom edge itself only when the fan reaches it, so a lower bound.
    add("flange_thickness", t.flange_thickness, ok_t, quantile(depth, 0.995), depth.size(),
        "the scan does not reach an edge of the flange");
    out.back().lower_bound = true;
  }
  return out;
}

}  // namespace seamstream::inspect
