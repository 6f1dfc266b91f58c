// gen_tprofile: an independent T-profile line-scanner cloud generator, written from the geometry alone
// (std only). See tests/tools/README_gen_tprofile.md for the model, the options and the truth files.
//
// Frames. Scanner frame: x = travel, y across, z up (mm). Every profile is the plane x = const; the part is
// described by its section in that plane ("local" frame, before tilt and z offsets), which is then tilted
// about the x axis (through y = z = 0) and shifted in z (warp + ramp). Both are rigid within the plane, so
// the ray parameter t is the same in both frames.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;

struct V2 {
  double y = 0, z = 0;
};
V2 operator+(V2 a, V2 b) { return {a.y + b.y, a.z + b.z}; }
V2 operator-(V2 a, V2 b) { return {a.y - b.y, a.z - b.z}; }
V2 operator*(double s, V2 a) { return {s * a.y, s * a.z}; }
double dot(V2 a, V2 b) { return a.y * b.y + a.z * b.z; }
double cross(V2 a, V2 b) { return a.y * b.z - a.z * b.y; }
double norm(V2 a) { return std::sqrt(dot(a, a)); }

enum class Bead { kConvex, kConcave, kFlat };

struct Config {
  std::string out, truth_seam, truth_surface;
  bool ascii = false, no_profile = false, self_check = false, tacks_only = false, ramp = false;
  double length = 300, line_spacing = 0.25, point_spacing = 0.2;
  int sensors = 1;
  double sensor_y = -150, sensor_z = 300;
  double noise = 0;
  std::uint64_t seed = 1;
  double flange_width = 200, flange_thickness = 10, web_thickness = 10, web_height = 80, chamfer = 0, web_y = 0;
  double leg = 6, leg_web = -1, sag = 0.8;
  Bead bead = Bead::kConvex;
  double tack_every = 0, tack_len = 8, tack_extra = 1.5;
  double tilt_deg = 0, yaw_deg = 0, warp_mm = 0, drift_mm = 0, drift_period = 100;
};

// ---------------------------------------------------------------------------------------------------------
// The part, per travel position.

// Surface labels (side -1 is y < web, +1 the other).
enum Label : int {
  kFlangeBottom = 0,
  kFlangeEdgeNeg,
  kFlangeEdgePos,
  kFlangeTopNeg,  // flange top from the -W/2 edge to the -1 toe (or root when open)
  kFlangeTopPos,
  kWebFaceNeg,
  kWebFacePos,
  kChamferNeg,
  kChamferPos,
  kWebTop,
  kBeadNeg,
  kBeadPos,
  kLabelCount
};
const char* kLabelNames[kLabelCount] = {"flange_bottom", "flange_edge-", "flange_edge+", "flange_top-",
                                        "flange_top+",   "web_face-",    "web_face+",    "chamfer-",
                                        "chamfer+",      "web_top",      "bead-",        "bead+"};

// The travel-dependent state of the section.
struct Slice {
  double x = 0;
  double yc = 0;     // web centre line in the section
  double k = 1;      // lateral stretch 1/cos(heading): the section of a web at heading theta to the travel
  double half = 0;   // half web width in the section = k T / 2
  bool bead = false; // a bead in this section
  bool tack = false;
  double lf = 0, lw = 0;  // perpendicular legs (flange, web) when bead
  double zoff = 0;        // warp + ramp
  double tilt = 0;        // rad
};

// A fillet's bead surface, in its own (a, b) frame: a = s (y - yroot) / k (along the flange away from the
// web, unstretched), b = z. Root at (0, 0), flange toe (lf, 0), web toe (0, lw).
struct Arc {
  int side = 0;
  double yroot = 0, k = 1;
  double lf = 0, lw = 0;
  bool flat = false;
  V2 c{};        // circle centre (a, b)
  double r = 0;  // radius
  double sg = 0; // signed sag (+ outwards)
  V2 m{}, n{};   // chord midpoint, outward unit normal of the chord
  V2 to_ab(V2 p) const { return {side * (p.y - yroot) / k, p.z}; }
  V2 dir_to_ab(V2 d) const { return {side * d.y / k, d.z}; }
};

struct Prim {
  Label label;
  bool is_arc = false;
  V2 p0{}, p1{};  // segment (local frame); for arcs the two toes
  Arc arc{};
};

struct Part {
  const Config& cfg;
  double tan_yaw, tilt;

  explicit Part(const Config& c) : cfg(c), tan_yaw(std::tan(c.yaw_deg * kPi / 180)), tilt(c.tilt_deg * kPi / 180) {}

  double yc(double x) const {
    double y = cfg.web_y + x * tan_yaw;
    if (cfg.drift_mm != 0) y += cfg.drift_mm * std::sin(2 * kPi * x / cfg.drift_period);
    return y;
  }
  double yc_slope(double x) const {
    double s = tan_yaw;
    if (cfg.drift_mm != 0) s += cfg.drift_mm * 2 * kPi / cfg.drift_period * std::cos(2 * kPi * x / cfg.drift_period);
    return s;
  }
  bool in_tack(double x) const {
    if (cfg.tack_every <= 0) return false;
    // Tack j is centred at (j + 0.5) P, covering [centre - len/2, centre + len/2).
    double j = std::floor(x / cfg.tack_every);
    double centre = (j + 0.5) * cfg.tack_every;
    return x >= centre - cfg.tack_len / 2 && x < centre + cfg.tack_len / 2;
  }
  double zoff(double x) const {
    double z = 0;
    if (cfg.warp_mm != 0) z += cfg.warp_mm * std::sin(kPi * x / cfg.length);
    if (cfg.ramp) {
      double x0 = 0.4 * cfg.length;
      if (x >= x0 + 5) z += 1;
      else if (x > x0) z += (x - x0) / 5;
    }
    return z;
  }
  Slice slice(double x) const {
    Slice s;
    s.x = x;
    s.yc = yc(x);
    double slope = yc_slope(x);
    s.k = std::sqrt(1 + slope * slope);  // 1 / cos(atan(slope))
    s.half = s.k * cfg.web_thickness / 2;
    s.tack = in_tack(x);
    s.bead = s.tack || !cfg.tacks_only;
    double extra = s.tack ? cfg.tack_extra : 0;
    s.lf = cfg.leg + extra;
    s.lw = (cfg.leg_web > 0 ? cfg.leg_web : cfg.leg) + extra;
    s.zoff = zoff(x);
    s.tilt = tilt;
    return s;
  }

  // Local (section) frame <-> scanner frame.
  static V2 to_scan(const Slice& s, V2 p) {
    double c = std::cos(s.tilt), sn = std::sin(s.tilt);
    return {c * p.y - sn * p.z, sn * p.y + c * p.z + s.zoff};
  }
  static V2 to_local(const Slice& s, V2 p) {
    double c = std::cos(s.tilt), sn = std::sin(s.tilt);
    V2 q{p.y, p.z - s.zoff};
    return {c * q.y + sn * q.z, -sn * q.y + c * q.z};
  }
  static V2 dir_to_local(const Slice& s, V2 d) {
    double c = std::cos(s.tilt), sn = std::sin(s.tilt);
    return {c * d.y + sn * d.z, -sn * d.y + c * d.z};
  }

  Arc make_arc(const Slice& s, int side) const {
    Arc a;
    a.side = side;
    a.yroot = s.yc + side * s.half;
    a.k = s.k;
    a.lf = s.lf;
    a.lw = s.lw;
    a.flat = cfg.bead == Bead::kFlat;
    V2 f{s.lf, 0}, w{0, s.lw};
    double chord = norm(w - f);
    a.m = 0.5 * (f + w);
    a.n = {s.lw / chord, s.lf / chord};
    a.sg = cfg.bead == Bead::kConvex ? cfg.sag : cfg.bead == Bead::kConcave ? -cfg.sag : 0;
    if (!a.flat && a.sg != 0) {
      double sg = std::abs(a.sg);
      a.r = (chord * chord / 4 + sg * sg) / (2 * sg);
      V2 p = a.m + a.sg * a.n;
      a.c = p - (a.sg > 0 ? 1.0 : -1.0) * a.r * a.n;
    } else {
      a.flat = true;
    }
    return a;
  }

  // The section's outer boundary.
  std::vector<Prim> section(const Slice& s) const {
    std::vector<Prim> out;
    const double W2 = cfg.flange_width / 2, tf = cfg.flange_thickness, H = cfg.web_height, c = cfg.chamfer;
    auto seg = [&](Label l, V2 a, V2 b) { out.push_back(Prim{l, false, a, b, {}}); };
    seg(kFlangeBottom, {-W2, -tf}, {W2, -tf});
    seg(kFlangeEdgeNeg, {-W2, -tf}, {-W2, 0});
    seg(kFlangeEdgePos, {W2, -tf}, {W2, 0});
    for (int side : {-1, 1}) {
      double yroot = s.yc + side * s.half;
      double ytoe = s.bead ? yroot + side * s.k * s.lf : yroot;
      double ztoe = s.bead ? s.lw : 0;
      seg(side < 0 ? kFlangeTopNeg : kFlangeTopPos, {side * W2, 0}, {ytoe, 0});
      if (s.bead) {
        Prim p{side < 0 ? kBeadNeg : kBeadPos, true, {ytoe, 0}, {yroot, ztoe}, make_arc(s, side)};
        out.push_back(p);
      }
      seg(side < 0 ? kWebFaceNeg : kWebFacePos, {yroot, ztoe}, {yroot, H - c});
      if (c > 0) seg(side < 0 ? kChamferNeg : kChamferPos, {yroot, H - c}, {yroot - side * s.k * c, H});
    }
    seg(kWebTop, {s.yc - s.half + s.k * c, H}, {s.yc + s.half - s.k * c, H});
    return out;
  }
};

// Ray / primitive intersection: smallest t > tmin, or +inf.
double intersect(const Prim& p, V2 o, V2 d, double tmin) {
  const double inf = std::numeric_limits<double>::infinity();
  if (!p.is_arc || p.arc.flat) {
    V2 e = p.p1 - p.p0;
    double den = cross(d, e);
    if (std::abs(den) < 1e-300) return inf;
    V2 w = p.p0 - o;
    double t = cross(w, e) / den;
    double u = cross(w, d) / den;
    if (t > tmin && u >= -1e-12 && u <= 1 + 1e-12) return t;
    return inf;
  }
  const Arc& a = p.arc;
  V2 oa = a.to_ab(o), da = a.dir_to_ab(d);
  V2 q = oa - a.c;
  double A = dot(da, da), B = 2 * dot(q, da), C = dot(q, q) - a.r * a.r;
  double disc = B * B - 4 * A * C;
  if (disc < 0) return inf;
  double sq = std::sqrt(disc);
  // Numerically stable roots.
  double qq = -0.5 * (B + (B >= 0 ? sq : -sq));
  std::array<double, 2> ts{qq / A, qq != 0 ? C / qq : inf};
  std::sort(ts.begin(), ts.end());
  for (double t : ts) {
    if (!(t > tmin) || !std::isfinite(t)) continue;
    V2 h = oa + t * da;
    if (dot(h - a.m, a.n) * a.sg >= -1e-12) return t;  // on the bulge side of the chord: the minor arc
  }
  return inf;
}

// Distance (upper bound, exact for segments) from a local-frame point to a primitive.
double distance(const Prim& p, V2 x) {
  if (!p.is_arc || p.arc.flat) {
    V2 e = p.p1 - p.p0;
    double u = std::clamp(dot(x - p.p0, e) / dot(e, e), 0.0, 1.0);
    return norm(x - (p.p0 + u * e));
  }
  const Arc& a = p.arc;
  V2 xa = a.to_ab(x);
  double dend = std::min(norm(x - p.p0), norm(x - p.p1));
  V2 q = xa - a.c;
  double rq = norm(q);
  if (rq > 0) {
    V2 foot = a.c + (a.r / rq) * q;  // nearest circle point in (a, b)
    if (dot(foot - a.m, a.n) * a.sg >= 0) {
      // In (a, b) the lateral axis is compressed by 1/k <= 1: the physical distance is at most k times it.
      return std::min(dend, a.k * std::abs(rq - a.r));
    }
  }
  return dend;
}

// Independent membership test of the part's section (local frame), for the occlusion check.
bool inside(const Part& part, const Slice& s, V2 p) {
  const Config& c = part.cfg;
  const double e = 1e-9;
  if (std::abs(p.y) <= c.flange_width / 2 + e && p.z >= -c.flange_thickness - e && p.z <= e) return true;
  double off = std::abs(p.y - s.yc) / s.k;  // perpendicular offset from the web centre
  if (off <= c.web_thickness / 2 + e && p.z >= -e && p.z <= c.web_height + e &&
      p.z <= c.web_height - c.chamfer + (c.web_thickness / 2 - off) + e)
    return true;
  if (!s.bead) return false;
  for (int side : {-1, 1}) {
    Arc a = part.make_arc(s, side);
    V2 q = a.to_ab(p);
    if (q.y < -e || q.z < -e) continue;
    bool tri = q.y / a.lf + q.z / a.lw <= 1 + e;
    if (a.flat) {
      if (tri) return true;
      continue;
    }
    bool in_circle = norm(q - a.c) <= a.r + e;
    if (a.sg > 0 ? (tri || in_circle) : (tri && norm(q - a.c) >= a.r - e)) return true;
  }
  return false;
}

// Deterministic noise: splitmix64 + Box-Muller (no std distribution, whose output differs by library).
struct Rng {
  std::uint64_t s;
  explicit Rng(std::uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ULL + 0x1234567ULL) {}
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
  bool have = false;
  double spare = 0;
  double gauss() {
    if (have) {
      have = false;
      return spare;
    }
    double u1 = uniform(), u2 = uniform();
    double r = std::sqrt(-2 * std::log(u1));
    spare = r * std::sin(2 * kPi * u2);
    have = true;
    return r * std::cos(2 * kPi * u2);
  }
};

struct Point {
  double x, y, z;     // measured (with noise), scanner frame
  double ty, tz;      // noiseless, scanner frame (x is exact)
  std::uint32_t profile;
  std::uint8_t sensor;
  std::uint8_t label;
};

struct TruthRow {
  double travel;
  int side;
  V2 root, toe_f, toe_w;  // scanner frame
  bool tack;
};

struct Scan {
  std::vector<Point> pts;
  std::vector<TruthRow> truth;
  std::uint32_t profiles = 0;
  std::vector<V2> origins;
  double dalpha = 0;
};

std::vector<V2> sensor_origins(const Config& c) {
  std::vector<V2> o{{c.sensor_y, c.sensor_z}};
  if (c.sensors == 2) o.push_back({-c.sensor_y, c.sensor_z});
  return o;
}

// Nearest hit of a scanner-frame ray on the section; label out.
double cast(const std::vector<Prim>& sec, const Slice& s, V2 o, V2 d, int* label) {
  V2 ol = Part::to_local(s, o), dl = Part::dir_to_local(s, d);
  double best = std::numeric_limits<double>::infinity();
  for (const Prim& p : sec) {
    double t = intersect(p, ol, dl, 1e-9);
    if (t < best) {
      best = t;
      *label = p.label;
    }
  }
  return best;
}

V2 ray_dir(double alpha) { return {std::sin(alpha), -std::cos(alpha)}; }

std::uint32_t profile_count(const Config& c) {
  return static_cast<std::uint32_t>(std::floor(c.length / c.line_spacing + 1e-9)) + 1;
}

Scan generate(const Config& cfg, const Part& part) {
  Scan scan;
  scan.origins = sensor_origins(cfg);
  // Angular step: point_spacing at the nominal standoff (sensor origin to the scanner-frame origin).
  scan.dalpha = cfg.point_spacing / norm(scan.origins[0]);
  scan.profiles = profile_count(cfg);
  Rng rng(cfg.seed);
  for (std::uint32_t i = 0; i < scan.profiles; ++i) {
    double x = i * cfg.line_spacing;
    Slice s = part.slice(x);
    std::vector<Prim> sec = part.section(s);
    for (std::size_t si = 0; si < scan.origins.size(); ++si) {
      V2 o = scan.origins[si];
      // Fan over the section's vertices (scanner frame) with a margin, on a fixed angular grid.
      double amin = 1e9, amax = -1e9;
      for (const Prim& p : sec)
        for (V2 v : {p.p0, p.p1}) {
          V2 w = Part::to_scan(s, v) - o;
          double a = std::atan2(w.y, -w.z);
          amin = std::min(amin, a);
          amax = std::max(amax, a);
        }
      long j0 = static_cast<long>(std::floor(amin / scan.dalpha)) - 2;
      long j1 = static_cast<long>(std::ceil(amax / scan.dalpha)) + 2;
      for (long j = j0; j <= j1; ++j) {
        V2 d = ray_dir(static_cast<double>(j) * scan.dalpha);
        int label = -1;
        double t = cast(sec, s, o, d, &label);
        if (!std::isfinite(t)) continue;
        V2 h = o + t * d;
        double tn = t + (cfg.noise > 0 ? cfg.noise * rng.gauss() : 0.0);
        V2 m = o + tn * d;
        scan.pts.push_back(Point{x, m.y, m.z, h.y, h.z, i, static_cast<std::uint8_t>(si),
                                 static_cast<std::uint8_t>(label)});
      }
    }
  }
  // Truth seam, every 0.5 mm of travel, side -1 then +1.
  long nrows = static_cast<long>(std::floor(cfg.length / 0.5 + 1e-9));
  for (long r = 0; r <= nrows; ++r) {
    double x = static_cast<double>(r) * 0.5;
    Slice s = part.slice(x);
    for (int side : {-1, 1}) {
      V2 root{s.yc + side * s.half, 0};
      V2 tf = root, tw = root;
      if (s.bead) {
        tf = {root.y + side * s.k * s.lf, 0};
        tw = {root.y, s.lw};
      }
      scan.truth.push_back(TruthRow{x, side, Part::to_scan(s, root), Part::to_scan(s, tf), Part::to_scan(s, tw), s.tack});
    }
  }
  return scan;
}

// ---------------------------------------------------------------------------------------------------------
// Output.

bool write_ply(const std::string& path, const Config& cfg, const std::vector<Point>& pts, bool noiseless) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return false;
  bool prof = !cfg.no_profile;
  f << "ply\nformat " << (cfg.ascii ? "ascii" : "binary_little_endian") << " 1.0\n";
  f << "comment gen_tprofile T-profile scan" << (noiseless ? " (noiseless surface)" : "") << ", mm, scanner frame x travel\n";
  f << "element vertex " << pts.size() << "\n";
  f << "property float x\nproperty float y\nproperty float z\n";
  if (prof) f << "property uint profile\nproperty uchar sensor\n";
  f << "end_header\n";
  char buf[128];
  for (const Point& p : pts) {
    float v[3] = {static_cast<float>(p.x), static_cast<float>(noiseless ? p.ty : p.y),
                  static_cast<float>(noiseless ? p.tz : p.z)};
    if (cfg.ascii) {
      int n = prof ? std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %u %u\n", v[0], v[1], v[2], p.profile,
                                   static_cast<unsigned>(p.sensor))
                   : std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g\n", v[0], v[1], v[2]);
      f.write(buf, n);
    } else {
      unsigned char b[17];
      std::memcpy(b, v, 12);  // little-endian host assumed (checked in main)
      std::memcpy(b + 12, &p.profile, 4);
      b[16] = p.sensor;
      f.write(reinterpret_cast<const char*>(b), prof ? 17 : 12);
    }
  }
  return static_cast<bool>(f);
}

bool write_truth(const std::string& path, const std::vector<TruthRow>& rows) {
  std::ofstream f(path);
  if (!f) return false;
  f << "travel_mm,side,root_x,root_y,root_z,toe_flange_x,toe_flange_y,toe_flange_z,toe_web_x,toe_web_y,toe_web_z,tack\n";
  char buf[512];
  for (const TruthRow& r : rows) {
    std::snprintf(buf, sizeof buf, "%.3f,%d,%.3f,%.9f,%.9f,%.3f,%.9f,%.9f,%.3f,%.9f,%.9f,%d\n", r.travel, r.side,
                  r.travel, r.root.y, r.root.z, r.travel, r.toe_f.y, r.toe_f.z, r.travel, r.toe_w.y, r.toe_w.z,
                  r.tack ? 1 : 0);
    f << buf;
  }
  return static_cast<bool>(f);
}

// Reads back a PLY this program wrote: per vertex (x, y, z, profile, sensor).
struct ReadPt {
  float x, y, z;
  std::uint32_t profile;
  unsigned sensor;
};
std::optional<std::vector<ReadPt>> read_ply(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return std::nullopt;
  std::string line;
  bool ascii = false, prof = false;
  std::size_t n = 0;
  while (std::getline(f, line)) {
    if (line.rfind("format ascii", 0) == 0) ascii = true;
    if (line.rfind("element vertex ", 0) == 0) n = std::stoull(line.substr(15));
    if (line == "property uint profile") prof = true;
    if (line == "end_header") break;
  }
  std::vector<ReadPt> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    ReadPt& p = v[i];
    p.profile = 0;
    p.sensor = 0;
    if (ascii) {
      if (!(f >> p.x >> p.y >> p.z)) return std::nullopt;
      if (prof && !(f >> p.profile >> p.sensor)) return std::nullopt;
    } else {
      unsigned char b[17];
      if (!f.read(reinterpret_cast<char*>(b), prof ? 17 : 12)) return std::nullopt;
      std::memcpy(&p.x, b, 4);
      std::memcpy(&p.y, b + 4, 4);
      std::memcpy(&p.z, b + 8, 4);
      if (prof) {
        std::memcpy(&p.profile, b + 12, 4);
        p.sensor = b[16];
      }
    }
  }
  return v;
}

// ---------------------------------------------------------------------------------------------------------
// Self-check.

int self_check(const Config& cfg, const Part& part, const Scan& scan) {
  int failures = 0;
  auto fail = [&](const std::string& msg) {
    if (failures < 20) std::cerr << "self-check FAIL: " << msg << "\n";
    ++failures;
  };
  const double tol = 1e-6;

  // (1) every noiseless point on the surface: nearest primitive within 1e-6, and it is the labelled one;
  // (3) one sensor: nothing on the hidden side's web face, bead, or flange within the legs of the root;
  // (5) true occlusion: sampled rays are outside the part up to their hit, and misses never enter it.
  std::size_t idx = 0;
  double worst = 0;
  std::size_t hidden_seen = 0, occl_bad = 0, occl_tested = 0;
  for (std::uint32_t i = 0; i < scan.profiles; ++i) {
    double x = i * cfg.line_spacing;
    Slice s = part.slice(x);
    std::vector<Prim> sec = part.section(s);
    std::size_t start = idx;
    while (idx < scan.pts.size() && scan.pts[idx].profile == i) ++idx;
    int hidden = 0;
    if (cfg.sensors == 1) {
      V2 ol = Part::to_local(s, scan.origins[0]);
      hidden = ol.y < s.yc ? +1 : -1;
    }
    for (std::size_t k = start; k < idx; ++k) {
      const Point& p = scan.pts[k];
      if (p.x != x) fail("point x differs from its profile's travel");
      V2 l = Part::to_local(s, {p.ty, p.tz});
      double dmin = std::numeric_limits<double>::infinity();
      int lab = -1;
      for (const Prim& q : sec) {
        double dd = distance(q, l);
        if (dd < dmin) {
          dmin = dd;
          lab = q.label;
        }
      }
      worst = std::max(worst, dmin);
      if (dmin > tol) {
        std::ostringstream m;
        m << "point " << k << " (profile " << i << ") is " << dmin << " mm off the surface";
        fail(m.str());
      }
      // The labelled primitive must also be within tolerance (the hit is on what it says).
      for (const Prim& q : sec)
        if (q.label == p.label && distance(q, l) > tol) fail("point off its own primitive");
      if (hidden != 0) {
        bool bad = lab == (hidden > 0 ? kWebFacePos : kWebFaceNeg) || lab == (hidden > 0 ? kBeadPos : kBeadNeg) ||
                   p.label == (hidden > 0 ? kWebFacePos : kWebFaceNeg) ||
                   p.label == (hidden > 0 ? kBeadPos : kBeadNeg);
        double yroot = s.yc + hidden * s.half;
        double a = hidden * (l.y - yroot);
        if (std::abs(l.z) < 1e-6 && a >= -1e-9 && a <= s.k * s.lf) bad = true;
        if (bad) ++hidden_seen;
      }
    }
    // Occlusion, on a subsample of rays of this profile (every 7th ray of every 4th profile).
    if (i % 4 == 0) {
      for (std::size_t si = 0; si < scan.origins.size(); ++si) {
        V2 o = scan.origins[si];
        for (long j = -2000; j <= 2000; j += 7) {
          V2 d = ray_dir(static_cast<double>(j) * scan.dalpha);
          int label = -1;
          double t = cast(sec, s, o, d, &label);
          // The part lies within this radius of the scanner-frame origin: march from where the ray may reach it.
          double reach = cfg.flange_width / 2 + cfg.web_height + cfg.flange_thickness + std::abs(s.zoff) + 1;
          double tend = std::isfinite(t) ? t - 1e-3 : norm(o) + reach;
          ++occl_tested;
          for (double u = std::max(1.0, norm(o) - reach); u < tend; u += 0.05) {
            if (inside(part, s, Part::to_local(s, o + u * d))) {
              ++occl_bad;
              break;
            }
          }
          // The hit itself is at the boundary: just beyond it (along the ray) the part, unless grazing.
          if (std::isfinite(t) && !inside(part, s, Part::to_local(s, o + t * d))) {
            ++occl_bad;
          }
        }
      }
    }
  }
  std::cerr << "self-check: " << scan.pts.size() << " points, worst surface distance " << worst << " mm\n";
  if (hidden_seen) fail(std::to_string(hidden_seen) + " points seen on the hidden side of the web");
  if (occl_bad) fail(std::to_string(occl_bad) + " of " + std::to_string(occl_tested) + " sampled rays pass through the part before their hit");
  std::cerr << "self-check: occlusion sampled on " << occl_tested << " rays\n";

  // (2) truth root and toes on the surfaces they claim.
  for (const TruthRow& r : scan.truth) {
    Slice s = part.slice(r.travel);
    std::vector<Prim> sec = part.section(s);
    auto on = [&](V2 scanp, Label l) {
      V2 p = Part::to_local(s, scanp);
      for (const Prim& q : sec)
        if (q.label == l) return distance(q, p) <= tol;
      return false;
    };
    Label face = r.side < 0 ? kWebFaceNeg : kWebFacePos, top = r.side < 0 ? kFlangeTopNeg : kFlangeTopPos,
          bead = r.side < 0 ? kBeadNeg : kBeadPos;
    // The root is where the web face's plane meets the flange top's (both extended under the bead).
    V2 rl = Part::to_local(s, r.root);
    if (std::abs(rl.z) > tol || std::abs(std::abs(rl.y - s.yc) - s.half) > tol || (rl.y - s.yc) * r.side < 0)
      fail("truth root not at the web face / flange top corner at travel " + std::to_string(r.travel));
    if (s.bead) {
      if (!on(r.toe_f, top) || !on(r.toe_f, bead)) fail("flange toe not on flange top and bead at " + std::to_string(r.travel));
      if (!on(r.toe_w, face) || !on(r.toe_w, bead)) fail("web toe not on web face and bead at " + std::to_string(r.travel));
    } else {
      if (!on(r.root, face) || !on(r.root, top)) fail("open root not on web face and flange top at " + std::to_string(r.travel));
      if (norm(r.toe_f - r.root) > 0 || norm(r.toe_w - r.root) > 0) fail("open joint toes differ from root");
    }
    if (r.tack != part.in_tack(r.travel)) fail("tack flag");
  }
  std::cerr << "self-check: " << scan.truth.size() << " truth rows\n";

  // (4) profile indices in the written file strictly increase by one (from 0 to the last profile), and
  // the file holds the points as generated.
  {
    auto rb = read_ply(cfg.out);
    if (!rb || rb->size() != scan.pts.size()) {
      fail("read-back of " + cfg.out + " failed or has a different count");
    } else {
      std::uint32_t prev = 0;
      for (std::size_t k = 0; k < rb->size(); ++k) {
        ReadPt q = (*rb)[k];
        if (cfg.no_profile) {  // no indices in the file: the generated ones stand in for them
          q.profile = scan.pts[k].profile;
          q.sensor = scan.pts[k].sensor;
        }
        if (k == 0 && q.profile != 0) fail("first profile is not 0");
        if (k > 0 && q.profile != prev && q.profile != prev + 1) fail("profile index jumps at point " + std::to_string(k));
        prev = q.profile;
        const Point& p = scan.pts[k];
        if (q.x != static_cast<float>(p.x) || q.y != static_cast<float>(p.y) || q.z != static_cast<float>(p.z) ||
            q.sensor != p.sensor || q.profile != p.profile)
          fail("read-back point " + std::to_string(k) + " differs");
      }
      if (!rb->empty() && prev + 1 != scan.profiles) fail("last profile index is not profiles - 1");
      // Within a profile: sensor 0's points, then sensor 1's.
      for (std::size_t k = 1; k < rb->size(); ++k)
        if ((*rb)[k].profile == (*rb)[k - 1].profile && (*rb)[k].sensor < (*rb)[k - 1].sensor) {
          fail("sensor order within a profile");
          break;
        }
    }
  }
  if (!cfg.truth_surface.empty()) {
    auto rb = read_ply(cfg.truth_surface);
    bool ok = rb && rb->size() == scan.pts.size();
    for (std::size_t k = 0; ok && k < scan.pts.size(); ++k)
      ok = (*rb)[k].x == static_cast<float>(scan.pts[k].x) && (*rb)[k].y == static_cast<float>(scan.pts[k].ty) &&
           (*rb)[k].z == static_cast<float>(scan.pts[k].tz) && (cfg.no_profile || (*rb)[k].profile == scan.pts[k].profile);
    if (!ok) fail("read-back of the truth surface differs");
  }
  // Noise: along the ray (the measured point, the noiseless one and the sensor are collinear), zero mean,
  // standard deviation --noise; and deterministic for the seed (a second run gives the same points).
  {
    double sum = 0, sum2 = 0, worst_perp = 0;
    for (const Point& p : scan.pts) {
      V2 o = scan.origins[p.sensor];
      V2 h{p.ty, p.tz}, m{p.y, p.z};
      V2 d = (1.0 / norm(h - o)) * (h - o);
      double along = dot(m - h, d);
      worst_perp = std::max(worst_perp, std::abs(cross(d, m - h)));
      sum += along;
      sum2 += along * along;
    }
    double n = static_cast<double>(scan.pts.size());
    double mean = sum / n, sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
    std::cerr << "self-check: range noise mean " << mean << " sd " << sd << " (asked " << cfg.noise << ")\n";
    if (worst_perp > 1e-9) fail("noise not along the ray");
    if (cfg.noise == 0 && sd != 0) fail("noise without --noise");
    if (cfg.noise > 0 && (std::abs(sd / cfg.noise - 1) > 0.05 || std::abs(mean) > 5 * cfg.noise / std::sqrt(n)))
      fail("noise statistics off");
    Scan again = generate(cfg, part);
    bool same = again.pts.size() == scan.pts.size();
    for (std::size_t k = 0; same && k < scan.pts.size(); ++k)
      same = again.pts[k].y == scan.pts[k].y && again.pts[k].z == scan.pts[k].z;
    if (!same) fail("a second run with the same seed differs");
  }
  // Every profile has points.
  {
    std::vector<std::size_t> count(scan.profiles, 0);
    for (const Point& p : scan.pts) ++count[p.profile];
    for (std::uint32_t i = 0; i < scan.profiles; ++i)
      if (count[i] == 0) fail("profile " + std::to_string(i) + " is empty");
  }
  if (failures) {
    std::cerr << "self-check: " << failures << " failure(s)\n";
    return 1;
  }
  std::cerr << "self-check: OK\n";
  return 0;
}

// ---------------------------------------------------------------------------------------------------------

void usage() {
  std::cerr <<
      "usage: gen_tprofile --out FILE.ply [options]\n"
      "  output : --ascii --no-profile --truth-seam F.csv --truth-surface F.ply --self-check\n"
      "  part   : --flange-width 200 --flange-thickness 10 --web-thickness 10 --web-height 80 --chamfer 0\n"
      "           --web-y 0 --leg 6 --leg-web (=leg) --bead convex|concave|flat --sag 0.8\n"
      "           --tack-every-mm 0(off) --tack-len-mm 8 --tack-extra-leg-mm 1.5 --tacks-only\n"
      "  scanner: --length 300 --line-spacing 0.25 --point-spacing 0.2 --sensors 1|2 --sensor-y -150\n"
      "           --sensor-z 300 --noise 0 --seed 1\n"
      "  disturb: --tilt-deg 0 --yaw-deg 0 --warp-mm 0 --ramp --drift-mm 0 --drift-period-mm 100\n";
}

std::optional<Config> parse(int argc, char** argv) {
  Config c;
  std::map<std::string, double*> num{
      {"--length", &c.length},          {"--line-spacing", &c.line_spacing},
      {"--point-spacing", &c.point_spacing}, {"--sensor-y", &c.sensor_y},
      {"--sensor-z", &c.sensor_z},      {"--noise", &c.noise},
      {"--flange-width", &c.flange_width}, {"--flange-thickness", &c.flange_thickness},
      {"--web-thickness", &c.web_thickness}, {"--web-height", &c.web_height},
      {"--chamfer", &c.chamfer},        {"--web-y", &c.web_y},
      {"--leg", &c.leg},                {"--leg-web", &c.leg_web},
      {"--sag", &c.sag},                {"--tack-every-mm", &c.tack_every},
      {"--tack-len-mm", &c.tack_len},   {"--tack-extra-leg-mm", &c.tack_extra},
      {"--tilt-deg", &c.tilt_deg},      {"--yaw-deg", &c.yaw_deg},
      {"--warp-mm", &c.warp_mm},        {"--drift-mm", &c.drift_mm},
      {"--drift-period-mm", &c.drift_period}};
  std::map<std::string, bool*> flags{{"--ascii", &c.ascii},         {"--no-profile", &c.no_profile},
                                     {"--self-check", &c.self_check}, {"--tacks-only", &c.tacks_only},
                                     {"--ramp", &c.ramp}};
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-h" || a == "--help") return std::nullopt;
    if (flags.count(a)) {
      *flags[a] = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::cerr << "missing value for " << a << "\n";
      return std::nullopt;
    }
    std::string v = argv[++i];
    try {
      std::size_t used = 0;
      if (num.count(a)) {
        *num[a] = std::stod(v, &used);
        if (used != v.size()) throw std::invalid_argument(v);
      } else if (a == "--out") c.out = v;
      else if (a == "--truth-seam") c.truth_seam = v;
      else if (a == "--truth-surface") c.truth_surface = v;
      else if (a == "--sensors") c.sensors = std::stoi(v);
      else if (a == "--seed") c.seed = std::stoull(v);
      else if (a == "--bead") {
        if (v == "convex") c.bead = Bead::kConvex;
        else if (v == "concave") c.bead = Bead::kConcave;
        else if (v == "flat") c.bead = Bead::kFlat;
        else throw std::invalid_argument(v);
      } else {
        std::cerr << "unknown option " << a << "\n";
        return std::nullopt;
      }
    } catch (const std::exception&) {
      std::cerr << "bad value for " << a << ": " << v << "\n";
      return std::nullopt;
    }
  }
  return c;
}

std::string validate(const Config& c) {
  if (c.out.empty()) return "--out is required";
  if (c.sensors != 1 && c.sensors != 2) return "--sensors must be 1 or 2";
  if (!(c.length > 0) || !(c.line_spacing > 0) || !(c.point_spacing > 0)) return "length and spacings must be > 0";
  if (c.noise < 0) return "--noise must be >= 0";
  double lw = c.leg_web > 0 ? c.leg_web : c.leg;
  double extra = c.tack_every > 0 ? c.tack_extra : 0;
  if (!(c.leg > 0) || !(lw > 0)) return "legs must be > 0";
  if (c.chamfer < 0 || c.chamfer >= c.web_thickness / 2) return "--chamfer must be in [0, T/2)";
  if (lw + extra >= c.web_height - c.chamfer) return "the web leg reaches the chamfer";
  if (c.tacks_only && c.tack_every <= 0) return "--tacks-only needs --tack-every-mm";
  if (c.tack_every > 0 && (c.tack_len <= 0 || c.tack_len > c.tack_every)) return "--tack-len-mm must be in (0, P]";
  if (c.tack_extra < 0) return "--tack-extra-leg-mm must be >= 0";
  if (c.bead != Bead::kFlat) {
    // The arc must stay a graph over both plates: sag below chord/2 tan(22.5 deg) for the smallest chord.
    double chord = std::hypot(c.leg, lw);
    if (c.sag < 0 || c.sag >= 0.5 * chord * std::tan(kPi / 8)) return "--sag too large for the legs";
  }
  if (c.drift_mm != 0 && !(c.drift_period > 0)) return "--drift-period-mm must be > 0";
  if (std::abs(c.yaw_deg) >= 45) return "--yaw-deg must be within +-45";
  if (c.sensor_z <= c.web_height + 10) return "--sensor-z must be well above the web";
  // The web with its beads must stay on the flange over the whole travel.
  for (double x = 0; x <= c.length; x += 0.5) {
    double yc = c.web_y + x * std::tan(c.yaw_deg * kPi / 180) +
                (c.drift_mm != 0 ? c.drift_mm * std::sin(2 * kPi * x / c.drift_period) : 0);
    if (std::abs(yc) + c.web_thickness / 2 * 1.5 + (c.leg + extra) * 1.5 >= c.flange_width / 2)
      return "the web and beads leave the flange";
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  {
    std::uint32_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    if (b != 1) {
      std::cerr << "gen_tprofile: big-endian host not supported\n";
      return 2;
    }
  }
  auto cfg = parse(argc, argv);
  if (!cfg) {
    usage();
    return 2;
  }
  if (std::string e = validate(*cfg); !e.empty()) {
    std::cerr << "gen_tprofile: " << e << "\n";
    return 2;
  }
  Part part(*cfg);
  Scan scan = generate(*cfg, part);
  if (!write_ply(cfg->out, *cfg, scan.pts, false)) {
    std::cerr << "gen_tprofile: cannot write " << cfg->out << "\n";
    return 1;
  }
  if (!cfg->truth_surface.empty() && !write_ply(cfg->truth_surface, *cfg, scan.pts, true)) {
    std::cerr << "gen_tprofile: cannot write " << cfg->truth_surface << "\n";
    return 1;
  }
  if (!cfg->truth_seam.empty() && !write_truth(cfg->truth_seam, scan.truth)) {
    std::cerr << "gen_tprofile: cannot write " << cfg->truth_seam << "\n";
    return 1;
  }
  std::cerr << "gen_tprofile: " << scan.pts.size() << " points in " << scan.profiles << " profiles -> " << cfg->out << "\n";
  if (cfg->self_check) return self_check(*cfg, part, scan);
  return 0;
}
