// render_frames: an independent camera + line-laser frame renderer for judging laser-line extraction.
//
// Written from a physical description only (a T-joint with fillet beads, a laser sheet from above, a
// pinhole camera with Brown-Conrady distortion 30 degrees off the sheet); it shares no code with the
// project's simulator or extraction. Standard library only.
//
// Frames of reference
//   scanner frame: x = travel (the laser sheet is x = 0), y across the plate, z up, millimetres.
//   part frame (u, w): the profile's own cross-section coordinates; the part is a straight extrusion along
//     x, placed in the scanner frame by a rotation about x (--tilt-deg) and an offset (--drift-mm, a slow
//     sinusoidal lateral drift with travel; for the shadow and occlusion tests each frame's part is taken as a
//     straight extrusion with that frame's offset: the drift's change over the ~25 mm of travel a camera ray
//     spans near the part is ignored).
//   camera frame: OpenCV's (X right, Y down, Z along the optical axis); P_scanner = R X_cam + t.
//
// Truth per image column c: the lit surface curve (the part's upper boundary in the sheet) is projected with
// distortion, and every point of it whose image column is exactly c is found (dense sampling then bisection
// to |u - c| < 1e-10 px). Each such point is tested for light (segment laser origin -> point unobstructed by
// the part) and view (segment camera centre -> point unobstructed). Of the points lit and seen and on the
// image, the one nearest the camera centre (Euclidean distance) is the column's truth; every lit and seen
// point is drawn, so a column may show a second stripe the truth does not report.
//
// Rendering per column: each lit and seen point adds a Gaussian in the row direction, centred on its exact
// sub-pixel row, integrated over each pixel's row extent (erf), amplitude --peak (the continuous profile's
// value at its centre) times the fade factor. The column is evaluated at its pixel centre only (no integration
// across the column), so the per-column centroid of a noise-free stripe is the truth row.

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;

struct V2 {
  double u = 0, w = 0;
};
struct V3 {
  double x = 0, y = 0, z = 0;
};
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double norm3(V3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }

// ---------------------------------------------------------------------------------------------- options
struct Options {
  std::string out;
  int width = 800, height = 480, frames = 10, bits = 8;
  double ambient = -1, black = -1, peak = -1, read_noise = -1, shot_gain = -1;  // <0: default for the depth
  double sigma = 2.0;
  std::uint64_t seed = 1;
  double step = 0.25;
  bool fade = false;
  double tilt_deg = 0;
  bool convex = true;
  double bead_leg = 6.0, bead_sag = 1.0;
  bool chamfer = true;
  double reflection = 0, reflection_px = 6.0;
  double drift_mm = 0, drift_period = 200.0;
  double laser_y = 0, laser_z = 300;
  bool self_check = false;
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "render_frames: " << why << "\n"
            << "usage: render_frames --out DIR [--width 800] [--height 480] [--frames 10] [--bits 8|12|16]\n"
               "  [--peak DN] [--sigma-px 2] [--ambient DN] [--black-level DN] [--read-noise DN] [--shot-gain e/DN]\n"
               "  [--seed 1] [--step-mm 0.25] [--fade] [--tilt-deg 0] [--bead convex|concave] [--bead-sag-mm 1]\n"
               "  [--no-chamfer] [--reflection F] [--reflection-px 6] [--drift-mm 0] [--drift-period-mm 200]\n"
               "  [--laser-y-mm 0] [--laser-z-mm 300] [--self-check]\n";
  std::exit(2);
}

double to_double(const std::string& opt, const char* s) {
  char* end = nullptr;
  errno = 0;
  double v = std::strtod(s, &end);
  if (errno != 0 || end == s || *end != '\0' || !std::isfinite(v)) usage("bad number for " + opt + ": " + s);
  return v;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto val = [&]() -> const char* {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    auto num = [&]() { return to_double(a, val()); };
    if (a == "--out") o.out = val();
    else if (a == "--width") o.width = static_cast<int>(num());
    else if (a == "--height") o.height = static_cast<int>(num());
    else if (a == "--frames") o.frames = static_cast<int>(num());
    else if (a == "--bits") o.bits = static_cast<int>(num());
    else if (a == "--ambient") o.ambient = num();
    else if (a == "--black-level") o.black = num();
    else if (a == "--peak") o.peak = num();
    else if (a == "--sigma-px") o.sigma = num();
    else if (a == "--read-noise") o.read_noise = num();
    else if (a == "--shot-gain") o.shot_gain = num();
    else if (a == "--seed") o.seed = static_cast<std::uint64_t>(num());
    else if (a == "--step-mm") o.step = num();
    else if (a == "--fade") o.fade = true;
    else if (a == "--tilt-deg") o.tilt_deg = num();
    else if (a == "--bead") {
      std::string b = val();
      if (b == "convex") o.convex = true;
      else if (b == "concave") o.convex = false;
      else usage("--bead convex|concave");
    } else if (a == "--bead-sag-mm") o.bead_sag = num();
    else if (a == "--no-chamfer") o.chamfer = false;
    else if (a == "--reflection") o.reflection = num();
    else if (a == "--reflection-px") o.reflection_px = num();
    else if (a == "--drift-mm") o.drift_mm = num();
    else if (a == "--drift-period-mm") o.drift_period = num();
    else if (a == "--laser-y-mm") o.laser_y = num();
    else if (a == "--laser-z-mm") o.laser_z = num();
    else if (a == "--self-check") o.self_check = true;
    else if (a == "--help" || a == "-h") usage("help");
    else usage("unknown option " + a);
  }
  if (o.out.empty()) usage("--out DIR is required");
  if (o.bits != 8 && o.bits != 12 && o.bits != 16) usage("--bits 8, 12 or 16");
  if (o.width < 16 || o.height < 16 || o.frames < 1) usage("width/height >= 16, frames >= 1");
  if (o.sigma <= 0.05) usage("--sigma-px must exceed 0.05");
  if (o.bead_sag <= 0 || o.bead_sag >= 4) usage("--bead-sag-mm in (0, 4)");
  if (o.drift_period <= 0) usage("--drift-period-mm > 0");
  const double full = std::pow(2.0, o.bits) - 1;
  // Defaults are fractions of full scale, so one set suits every depth: 8-bit 200, 8, 4, 1 DN and
  // 40 e-/DN (a 10,200 e- full well).
  if (o.peak < 0) o.peak = std::round(full * 200.0 / 255.0);
  if (o.ambient < 0) o.ambient = full * 8.0 / 255.0;
  if (o.black < 0) o.black = full * 4.0 / 255.0;
  if (o.read_noise < 0) o.read_noise = full * 1.0 / 255.0;
  if (o.shot_gain < 0) o.shot_gain = 10200.0 / full;
  return o;
}

// ---------------------------------------------------------------------------------------------- RNG
// splitmix64 + xoshiro256**, Box-Muller, own Poisson: identical streams on every standard library.
struct Rng {
  std::uint64_t s[4];
  explicit Rng(std::uint64_t seed) {
    std::uint64_t z = seed;
    for (auto& v : s) {
      z += 0x9e3779b97f4a7c15ULL;
      std::uint64_t x = z;
      x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
      x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
      v = x ^ (x >> 31);
    }
  }
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t next() {
    std::uint64_t r = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return r;
  }
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }  // (0,1)
  double normal() { return std::sqrt(-2.0 * std::log(uniform())) * std::cos(2.0 * kPi * uniform()); }
  double poisson(double mean) {
    if (mean <= 0) return 0;
    if (mean < 30) {  // Knuth
      double l = std::exp(-mean), p = 1;
      int k = 0;
      do {
        ++k;
        p *= uniform();
      } while (p > l);
      return k - 1;
    }
    return std::max(0.0, std::round(mean + std::sqrt(mean) * normal()));  // Gaussian approximation
  }
};

// ---------------------------------------------------------------------------------------------- camera
struct Camera {
  double fx, fy, cx, cy;
  double k1, k2, p1, p2, k3;
  double R[3][3];  // camera -> scanner rotation, columns = camera axes in the scanner frame
  V3 t;            // camera centre in the scanner frame
  V3 to_camera(V3 p) const {
    V3 d = p - t;
    return {R[0][0] * d.x + R[1][0] * d.y + R[2][0] * d.z, R[0][1] * d.x + R[1][1] * d.y + R[2][1] * d.z,
            R[0][2] * d.x + R[1][2] * d.y + R[2][2] * d.z};
  }
  // OpenCV projectPoints model. Returns false behind the camera.
  bool project(V3 p, double& u, double& v) const {
    V3 c = to_camera(p);
    if (c.z <= 1e-9) return false;
    double x = c.x / c.z, y = c.y / c.z, r2 = x * x + y * y;
    double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    u = fx * xd + cx;
    v = fy * yd + cy;
    return true;
  }
};

void mat_mul(const double a[3][3], const double b[3][3], double out[3][3]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      out[i][j] = 0;
      for (int k = 0; k < 3; ++k) out[i][j] += a[i][k] * b[k][j];
    }
}

// The camera: 30 degrees between the optical axis and the laser sheet (the camera behind the sheet, x < 0,
// looking forward and down), 250 mm from an aim point above the joint; a 2 degree roll about the optical
// axis and a small pan so the pose is not axis-aligned; focal length scaled with the image width.
Camera make_camera(const Options& o) {
  Camera c{};
  const double s = o.width / 800.0;
  c.fx = 1400.0 * s;
  c.fy = 1400.0 * s * 1.0004;
  c.cx = o.width / 2.0 + 3.7 * s;
  c.cy = o.height / 2.0 - 2.3 * s;
  c.k1 = -0.08;
  c.k2 = 0.02;
  c.p1 = 0.0005;
  c.p2 = -0.0003;
  c.k3 = 0.0;
  const double tri = 30.0 * kPi / 180.0;
  const double dist = 250.0;
  const V3 aim{0.0, 0.0, 15.0};
  // Base axes (scanner coordinates): Z along (sin tri, 0, -cos tri), X = +y, Y = Z x X.
  double base[3][3] = {{0, std::cos(tri), std::sin(tri)}, {1, 0, 0}, {0, std::sin(tri), -std::cos(tri)}};
  // columns: X=(0,1,0), Y=(cos,0,sin), Z=(sin,0,-cos)
  const double roll = 2.0 * kPi / 180.0, pan = 0.8 * kPi / 180.0;
  double rz[3][3] = {{std::cos(roll), -std::sin(roll), 0}, {std::sin(roll), std::cos(roll), 0}, {0, 0, 1}};
  double ry[3][3] = {{std::cos(pan), 0, std::sin(pan)}, {0, 1, 0}, {-std::sin(pan), 0, std::cos(pan)}};
  double tmp[3][3];
  mat_mul(base, ry, tmp);
  mat_mul(tmp, rz, c.R);
  V3 zaxis{c.R[0][2], c.R[1][2], c.R[2][2]};
  c.t = {aim.x - dist * zaxis.x, aim.y - dist * zaxis.y, aim.z - dist * zaxis.z};
  return c;
}

// ---------------------------------------------------------------------------------------------- part
struct Piece {
  bool arc = false;
  V2 a, b;                      // line ends
  V2 c;                         // arc centre
  double r = 0, a0 = 0, da = 0;  // arc radius, start angle, signed sweep
  int kind = 0;                 // 0 flange top, 1 flange end face, 2 bead, 3 web, 4 flange bottom
  V2 at(double s) const {
    if (!arc) return {a.u + s * (b.u - a.u), a.w + s * (b.w - a.w)};
    double ang = a0 + s * da;
    return {c.u + r * std::cos(ang), c.w + r * std::sin(ang)};
  }
  double length() const { return arc ? std::fabs(da) * r : std::hypot(b.u - a.u, b.w - a.w); }
};

struct Part {
  double half_flange = 60, flange_t = 10, web_half = 5, web_h = 40, chamfer = 1, leg = 6, sag = 1;
  bool convex = true;
  double R = 0;   // bead arc radius
  V2 oc;          // right bead arc centre (the left one mirrored)
  std::vector<Piece> top;   // upper boundary, left to right: the lit curve
  std::vector<Piece> all;   // closed boundary (top + flange bottom)

  explicit Part(const Options& o) {
    convex = o.convex;
    sag = o.bead_sag;
    leg = o.bead_leg;
    chamfer = o.chamfer ? 1.0 : 0.0;
    const double toe = web_half + leg;  // 11
    const double chord = leg * std::sqrt(2.0);
    R = (chord * chord / 4 + sag * sag) / (2 * sag);
    const V2 m{(web_half + toe) / 2, leg / 2};
    const double on = 1 / std::sqrt(2.0);  // outward normal of the right bead: (1,1)/sqrt2
    const double k = convex ? -(R - sag) : (R - sag);
    oc = {m.u + k * on, m.w + k * on};
    auto line = [](V2 a, V2 b, int kind) {
      Piece p;
      p.a = a;
      p.b = b;
      p.kind = kind;
      return p;
    };
    auto arc = [&](V2 a, V2 b, V2 c) {
      Piece p;
      p.arc = true;
      p.a = a;
      p.b = b;
      p.c = c;
      p.r = R;
      p.kind = 2;
      p.a0 = std::atan2(a.w - c.w, a.u - c.u);
      double a1 = std::atan2(b.w - c.w, b.u - c.u);
      double d = a1 - p.a0;
      while (d > kPi) d -= 2 * kPi;
      while (d <= -kPi) d += 2 * kPi;
      p.da = d;  // the short arc: the sag is below half the chord
      return p;
    };
    const double H = half_flange, T = flange_t, wh = web_half, top_w = web_h, ch = chamfer;
    top.push_back(line({-H, -T}, {-H, 0}, 1));
    top.push_back(line({-H, 0}, {-toe, 0}, 0));
    top.push_back(arc({-toe, 0}, {-wh, leg}, {-oc.u, oc.w}));
    top.push_back(line({-wh, leg}, {-wh, top_w - ch}, 3));
    if (ch > 0) top.push_back(line({-wh, top_w - ch}, {-wh + ch, top_w}, 3));
    top.push_back(line({-wh + ch, top_w}, {wh - ch, top_w}, 3));
    if (ch > 0) top.push_back(line({wh - ch, top_w}, {wh, top_w - ch}, 3));
    top.push_back(line({wh, top_w - ch}, {wh, leg}, 3));
    top.push_back(arc({wh, leg}, {toe, 0}, oc));
    top.push_back(line({toe, 0}, {H, 0}, 0));
    top.push_back(line({H, 0}, {H, -T}, 1));
    all = top;
    all.push_back(line({H, -T}, {-H, -T}, 4));
  }

  bool inside(V2 p) const {
    const double a = std::fabs(p.u), w = p.w;
    if (a <= half_flange && w >= -flange_t && w <= 0) return true;
    if (a <= web_half && w >= 0 && w <= web_h && (a - (web_half - chamfer)) <= (web_h - w)) return true;
    const double toe = web_half + leg;
    const bool tri = a >= web_half && w >= 0 && a + w <= toe;
    const double d2 = (a - oc.u) * (a - oc.u) + (w - oc.w) * (w - oc.w);
    if (convex) return tri || (a + w > toe && d2 <= R * R && a >= web_half && w >= 0);
    return tri && !(a + w < toe && d2 < R * R);
  }

  // Is the open segment p -> q (part frame) free of the part's interior? q is normally on the boundary.
  bool clear(V2 p, V2 q) const {
    std::vector<double> ts{0.0, 1.0};
    const double dx = q.u - p.u, dy = q.w - p.w;
    for (const Piece& pc : all) {
      if (!pc.arc) {
        const double ex = pc.b.u - pc.a.u, ey = pc.b.w - pc.a.w;
        const double den = dx * ey - dy * ex;
        if (std::fabs(den) < 1e-15) continue;
        const double fx = pc.a.u - p.u, fy = pc.a.w - p.w;
        const double t = (fx * ey - fy * ex) / den, s = (fx * dy - fy * dx) / den;
        if (s >= -1e-12 && s <= 1 + 1e-12 && t > 0 && t < 1) ts.push_back(t);
      } else {
        const double fx = p.u - pc.c.u, fy = p.w - pc.c.w;
        const double A = dx * dx + dy * dy, B = 2 * (fx * dx + fy * dy), C = fx * fx + fy * fy - pc.r * pc.r;
        const double disc = B * B - 4 * A * C;
        if (disc < 0) continue;
        for (double sg : {-1.0, 1.0}) {
          const double t = (-B + sg * std::sqrt(disc)) / (2 * A);
          if (!(t > 0 && t < 1)) continue;
          const double ang = std::atan2(fy + t * dy, fx + t * dx);
          double rel = ang - pc.a0;
          // position along the sweep in [0, 1]
          if (pc.da > 0) {
            while (rel < 0) rel += 2 * kPi;
            while (rel >= 2 * kPi) rel -= 2 * kPi;
            if (rel <= pc.da + 1e-12) ts.push_back(t);
          } else {
            while (rel > 0) rel -= 2 * kPi;
            while (rel <= -2 * kPi) rel += 2 * kPi;
            if (rel >= pc.da - 1e-12) ts.push_back(t);
          }
        }
      }
    }
    std::sort(ts.begin(), ts.end());
    for (std::size_t i = 0; i + 1 < ts.size(); ++i) {
      const double t0 = ts[i], t1 = ts[i + 1];
      if (t1 - t0 < 1e-13) continue;
      for (double f : {0.25, 0.5, 0.75}) {
        const double t = t0 + f * (t1 - t0);
        if (t >= 1 - 1e-12) continue;
        if (inside({p.u + t * dx, p.w + t * dy})) return false;
      }
    }
    return true;
  }
};

// The part's placement at one frame: scanner (y, z) = Rot(tilt) (u, w) + (y0, 0).
struct Pose {
  double c = 1, s = 0, y0 = 0;
  V2 to_scanner(V2 p) const { return {c * p.u - s * p.w + y0, s * p.u + c * p.w}; }
  V2 to_part(double y, double z) const {
    const double a = y - y0;
    return {c * a + s * z, -s * a + c * z};
  }
};

Pose pose_at(const Options& o, int frame) {
  Pose p;
  const double th = o.tilt_deg * kPi / 180.0;
  p.c = std::cos(th);
  p.s = std::sin(th);
  p.y0 = o.drift_mm * std::sin(2 * kPi * frame * o.step / o.drift_period);
  return p;
}

// ---------------------------------------------------------------------------------------------- truth
enum class Reason { ok, shadow, occluded, off_image, faded, none };
const char* reason_name(Reason r) {
  switch (r) {
    case Reason::ok: return "ok";
    case Reason::shadow: return "shadow";
    case Reason::occluded: return "occluded";
    case Reason::off_image: return "off_image";
    case Reason::faded: return "faded";
    case Reason::none: return "none";
  }
  return "none";
}

struct Hit {
  double row = 0;
  V3 p;              // scanner frame, x = 0 (the sheet)
  bool lit = false, seen = false;
  double fade = 1;   // amplitude factor
  double dist = 0;   // to the camera centre
  bool on_flange = false;
};

struct Column {
  std::vector<Hit> hits;  // every crossing of the projected curve with this column
  Reason reason = Reason::none;
  int chosen = -1;
};

double fade_factor(const Options& o, const Part& part, const Piece& pc, V2 q) {
  if (!o.fade) return 1.0;
  const double d = part.half_flange - std::fabs(q.u);  // distance from the flange's end
  if (pc.kind == 1) return 0.0;                          // the end faces sit at the very end
  const double ramp = 15.0;
  if (pc.kind != 0 || d >= ramp) return 1.0;
  const double t = std::clamp(d / ramp, 0.0, 1.0);
  return t * t * (3 - 2 * t);  // smoothstep: 0 at the end, 1 at 15 mm in
}

constexpr double kFadedBelow = 0.20;  // a stripe whose peak is below 20% of --peak is "faded"

std::vector<Column> trace(const Options& o, const Camera& cam, const Part& part, const Pose& pose) {
  std::vector<Column> cols(static_cast<std::size_t>(o.width));
  const V2 laser_part = pose.to_part(o.laser_y, o.laser_z);
  const V2 cam_part = pose.to_part(cam.t.y, cam.t.z);  // the extrusion: the camera ray's shadow in (y, z)
  // Dense samples over the whole upper boundary; a sample at a joint belongs to the piece that starts there.
  struct Sample {
    int piece;
    double s, u, v;
    bool ok;
  };
  std::vector<Sample> smp;
  for (int k = 0; k < static_cast<int>(part.top.size()); ++k) {
    const Piece& pc = part.top[static_cast<std::size_t>(k)];
    const int n = std::max(64, static_cast<int>(std::ceil(pc.length() / 0.005)));
    for (int i = (k == 0 ? 0 : 1); i <= n; ++i) {
      const double s = static_cast<double>(i) / n;
      Sample sm{k, s, 0, 0, false};
      const V2 q = pose.to_scanner(pc.at(s));
      sm.ok = cam.project({0, q.u, q.w}, sm.u, sm.v);
      smp.push_back(sm);
    }
  }
  auto eval = [&](int k, double s, double& u, double& v) {
    const V2 q = pose.to_scanner(part.top[static_cast<std::size_t>(k)].at(s));
    cam.project({0, q.u, q.w}, u, v);
  };
  for (std::size_t i = 0; i + 1 < smp.size(); ++i) {
    const Sample& s0 = smp[i];
    const Sample& s1 = smp[i + 1];
    if (!s0.ok || !s1.ok) continue;
    const int k = s1.piece;
    const double sa = (s0.piece == k) ? s0.s : 0.0, sb = s1.s;
    const double lo = std::min(s0.u, s1.u), hi = std::max(s0.u, s1.u);
    // columns c with s0.u <= c < s1.u or s1.u <= c < s0.u (half open: a joint is counted once)
    int c0 = static_cast<int>(std::ceil(lo)), c1 = static_cast<int>(std::ceil(hi)) - 1;
    if (hi == lo) continue;
    c0 = std::max(c0, 0);
    c1 = std::min(c1, o.width - 1);
    for (int c = c0; c <= c1; ++c) {
      // bisection on s in [sa, sb] for u(s) = c
      double a = sa, b = sb, ua = s0.u - c;
      double s = 0.5 * (a + b), u = 0, v = 0;
      for (int it = 0; it < 200; ++it) {
        s = 0.5 * (a + b);
        eval(k, s, u, v);
        const double f = u - c;
        if (std::fabs(f) < 1e-10 || b - a < 1e-16) break;
        if ((f < 0) == (ua < 0)) {
          a = s;
          ua = f;
        } else {
          b = s;
        }
      }
      const Piece& pc = part.top[static_cast<std::size_t>(k)];
      const V2 qp = pc.at(s);
      const V2 q = pose.to_scanner(qp);
      Hit h;
      h.row = v;
      h.p = {0, q.u, q.w};
      h.lit = part.clear(laser_part, qp);
      h.seen = part.clear(cam_part, qp);
      h.fade = fade_factor(o, part, pc, qp);
      h.dist = norm3(h.p - cam.t);
      h.on_flange = pc.kind == 0;
      cols[static_cast<std::size_t>(c)].hits.push_back(h);
    }
  }
  // The column's truth, in this order: the nearest lit, seen, on-image point (ok, or faded); else a lit and
  // seen point off the image (off_image); else the nearest seen point, unlit (shadow); else the nearest lit
  // point, unseen (occluded); else the nearest point (shadow: neither lit nor seen); no crossing: none.
  const double rmax = o.height - 1;
  for (Column& col : cols) {
    auto pick = [&](auto pred) {
      int best = -1;
      for (int i = 0; i < static_cast<int>(col.hits.size()); ++i) {
        const Hit& h = col.hits[static_cast<std::size_t>(i)];
        if (pred(h) && (best < 0 || h.dist < col.hits[static_cast<std::size_t>(best)].dist)) best = i;
      }
      return best;
    };
    if (col.hits.empty()) continue;
    int b;
    if ((b = pick([&](const Hit& h) { return h.lit && h.seen && h.row >= 0 && h.row <= rmax; })) >= 0)
      col.reason = col.hits[static_cast<std::size_t>(b)].fade < kFadedBelow ? Reason::faded : Reason::ok;
    else if ((b = pick([&](const Hit& h) { return h.lit && h.seen; })) >= 0) col.reason = Reason::off_image;
    else if ((b = pick([&](const Hit& h) { return h.seen; })) >= 0) col.reason = Reason::shadow;
    else if ((b = pick([&](const Hit& h) { return h.lit; })) >= 0) col.reason = Reason::occluded;
    else { b = pick([&](const Hit&) { return true; }); col.reason = Reason::shadow; }
    col.chosen = b;
  }
  return cols;
}

// ---------------------------------------------------------------------------------------------- image
// Row direction, in the image, from a flange point toward the web (for the reflection's offset).
double web_side_sign(const Camera& cam) {
  double u0, v0, u1, v1;
  cam.project({0, 20, 0}, u0, v0);
  cam.project({0, 20, 10}, u1, v1);
  return v1 > v0 ? 1.0 : -1.0;
}

void add_stripe(std::vector<double>& img, int W, int H, int c, double row, double amp, double sigma) {
  const double k = sigma * std::sqrt(kPi / 2.0), inv = 1.0 / (sigma * std::sqrt(2.0));
  const int r0 = std::max(0, static_cast<int>(std::floor(row - 8 * sigma)));
  const int r1 = std::min(H - 1, static_cast<int>(std::ceil(row + 8 * sigma)));
  for (int r = r0; r <= r1; ++r) {
    // the continuous profile amp * exp(-(y-row)^2 / (2 sigma^2)) integrated over [r - 0.5, r + 0.5]
    const double val = amp * k * (std::erf((r + 0.5 - row) * inv) - std::erf((r - 0.5 - row) * inv));
    img[static_cast<std::size_t>(r) * static_cast<std::size_t>(W) + static_cast<std::size_t>(c)] += val;
  }
}

// The noise-free stripe signal (no ambient, no black level), in DN.
std::vector<double> stripes(const Options& o, const Camera& cam, const std::vector<Column>& cols) {
  std::vector<double> img(static_cast<std::size_t>(o.width) * static_cast<std::size_t>(o.height), 0.0);
  const double side = web_side_sign(cam);
  for (int c = 0; c < o.width; ++c) {
    for (const Hit& h : cols[static_cast<std::size_t>(c)].hits) {
      if (!h.lit || !h.seen) continue;
      add_stripe(img, o.width, o.height, c, h.row, o.peak * h.fade, o.sigma);
      // the web's light mirrored in the flange: a weaker second stripe a few rows toward the web
      if (o.reflection > 0 && h.on_flange)
        add_stripe(img, o.width, o.height, c, h.row + side * o.reflection_px, o.reflection * o.peak * h.fade,
                   o.sigma);
    }
  }
  return img;
}

std::vector<std::uint16_t> expose(const Options& o, const std::vector<double>& signal, int frame) {
  const int W = o.width, H = o.height;
  const double full = std::pow(2.0, o.bits) - 1;
  Rng rng(o.seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(frame) * 0xD1B54A32D192ED03ULL + 1);
  std::vector<std::uint16_t> px(signal.size());
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * static_cast<std::size_t>(W) + static_cast<std::size_t>(c);
      // ambient: +-20% across the columns and +-10% across the rows (+-30% corner to corner)
      const double gx = 2.0 * c / (W - 1) - 1.0, gy = 2.0 * r / (H - 1) - 1.0;
      double s = signal[i] + o.ambient * (1.0 + 0.2 * gx + 0.1 * gy);
      if (o.shot_gain > 0) s = rng.poisson(s * o.shot_gain) / o.shot_gain;
      if (o.read_noise > 0) s += o.read_noise * rng.normal();
      s += o.black;
      px[i] = static_cast<std::uint16_t>(std::clamp(std::round(s), 0.0, full));
    }
  return px;
}

bool write_pgm(const std::string& path, int W, int H, int bits, const std::vector<std::uint16_t>& px) {
  std::ofstream f(path, std::ios::binary);
  const int maxval = (1 << bits) - 1;
  f << "P5\n" << W << " " << H << "\n" << maxval << "\n";
  if (bits == 8) {
    std::vector<unsigned char> b(px.size());
    for (std::size_t i = 0; i < px.size(); ++i) b[i] = static_cast<unsigned char>(px[i]);
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  } else {
    std::vector<unsigned char> b(px.size() * 2);
    for (std::size_t i = 0; i < px.size(); ++i) {
      b[2 * i] = static_cast<unsigned char>(px[i] >> 8);
      b[2 * i + 1] = static_cast<unsigned char>(px[i] & 0xff);
    }
    f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  }
  return static_cast<bool>(f);
}

bool read_pgm(const std::string& path, int& W, int& H, std::vector<double>& px) {
  std::ifstream f(path, std::ios::binary);
  std::string magic;
  int maxval = 0;
  f >> magic >> W >> H >> maxval;
  f.get();
  if (!f || magic != "P5") return false;
  const std::size_t n = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  px.assign(n, 0);
  std::vector<unsigned char> b(n * (maxval > 255 ? 2 : 1));
  f.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(b.size()));
  if (!f) return false;
  for (std::size_t i = 0; i < n; ++i) px[i] = maxval > 255 ? (b[2 * i] << 8 | b[2 * i + 1]) : b[i];
  return true;
}

std::string g17(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

void write_calib(const std::string& path, const Options& o, const Camera& c) {
  std::ofstream f(path);
  auto mat = [&](const char* key, int rows, int cols, const std::vector<double>& d) {
    f << key << ": !!opencv-matrix\n   rows: " << rows << "\n   cols: " << cols << "\n   dt: d\n   data: [ ";
    for (std::size_t i = 0; i < d.size(); ++i) f << (i ? ", " : "") << g17(d[i]);
    f << " ]\n";
  };
  f << "%YAML:1.0\n---\n";
  f << "image_width: " << o.width << "\nimage_height: " << o.height << "\n";
  mat("camera_matrix", 3, 3, {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1});
  mat("distortion_coefficients", 1, 5, {c.k1, c.k2, c.p1, c.p2, c.k3});
  // the sheet x = 0 in the camera frame: n = R^T (1,0,0) (R's first row), d = t.x
  mat("laser_plane", 1, 4, {c.R[0][0], c.R[0][1], c.R[0][2], c.t.x});
  mat("camera_to_scanner", 4, 4,
      {c.R[0][0], c.R[0][1], c.R[0][2], c.t.x, c.R[1][0], c.R[1][1], c.R[1][2], c.t.y, c.R[2][0], c.R[2][1],
       c.R[2][2], c.t.z, 0, 0, 0, 1});
  f << "travel_mm_per_frame: " << g17(o.step) << "\n";
}

// ---------------------------------------------------------------------------------------------- self-check
// Reads calib.yml back as text (the numbers after "data: [" per key) and projects with a separate few lines.
bool read_calib(const std::string& path, std::vector<double>& K, std::vector<double>& D, std::vector<double>& M) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string txt = ss.str();
  auto data = [&](const std::string& key, std::size_t n, std::vector<double>& out) {
    std::size_t k = txt.find(key + ":");
    if (k == std::string::npos) return false;
    std::size_t a = txt.find('[', k), b = txt.find(']', a);
    std::string body = txt.substr(a + 1, b - a - 1);
    std::replace(body.begin(), body.end(), ',', ' ');
    std::istringstream is(body);
    out.clear();
    double v;
    while (is >> v) out.push_back(v);
    return out.size() == n;
  };
  return data("camera_matrix", 9, K) && data("distortion_coefficients", 5, D) && data("camera_to_scanner", 16, M);
}

struct TruthRow {
  int frame, col, valid;
  double row, x, y, z;
  std::string reason;
};

std::vector<TruthRow> read_truth(const std::string& path) {
  std::vector<TruthRow> out;
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  while (std::getline(f, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream is(line);
    TruthRow t;
    std::string row, x, y, z;
    is >> t.frame >> t.col >> t.valid >> row >> x >> y >> z >> t.reason;
    t.row = std::strtod(row.c_str(), nullptr);
    t.x = std::strtod(x.c_str(), nullptr);
    t.y = std::strtod(y.c_str(), nullptr);
    t.z = std::strtod(z.c_str(), nullptr);
    out.push_back(t);
  }
  return out;
}

// Centre of gravity of the contiguous run around the column's maximum of pixels above frac * maximum.
// plain: weights = pixel values; else weights = value - threshold.
bool column_cog(const std::vector<double>& img, int W, int H, int c, double frac, bool plain, double& cog) {
  int rm = 0;
  double mx = -1;
  for (int r = 0; r < H; ++r) {
    const double v = img[static_cast<std::size_t>(r) * static_cast<std::size_t>(W) + static_cast<std::size_t>(c)];
    if (v > mx) mx = v, rm = r;
  }
  if (mx <= 0) return false;
  const double th = frac * mx;
  auto at = [&](int r) { return img[static_cast<std::size_t>(r) * static_cast<std::size_t>(W) + static_cast<std::size_t>(c)]; };
  int a = rm, b = rm;
  while (a > 0 && at(a - 1) > th) --a;
  while (b < H - 1 && at(b + 1) > th) ++b;
  double sw = 0, swr = 0;
  for (int r = a; r <= b; ++r) {
    const double w = plain ? at(r) : at(r) - th;
    sw += w;
    swr += w * r;
  }
  cog = swr / sw;
  return true;
}

int self_check(const Options& o, const Camera& cam, const Part& part) {
  int failures = 0;
  // (1) truth -> calib.yml -> image
  std::vector<double> K, D, M;
  if (!read_calib(o.out + "/calib.yml", K, D, M)) {
    std::cerr << "self-check: calib.yml unreadable\n";
    return 1;
  }
  const auto truth = read_truth(o.out + "/truth.csv");
  if (truth.size() != static_cast<std::size_t>(o.frames) * static_cast<std::size_t>(o.width)) {
    std::cerr << "self-check: truth.csv has " << truth.size() << " rows\n";
    return 1;
  }
  double worst_row = 0, worst_col = 0, worst_plane = 0;
  std::size_t checked = 0, valid = 0;
  for (const TruthRow& t : truth) {
    if (!std::isfinite(t.row)) continue;
    // the scanner point without the travel, into the camera: X = R^T (P - t)
    const double px = t.x - t.frame * o.step - M[3], py = t.y - M[7], pz = t.z - M[11];
    const double X = M[0] * px + M[4] * py + M[8] * pz, Y = M[1] * px + M[5] * py + M[9] * pz,
                 Z = M[2] * px + M[6] * py + M[10] * pz;
    const double xn = X / Z, yn = Y / Z, r2 = xn * xn + yn * yn;
    const double rad = 1 + D[0] * r2 + D[1] * r2 * r2 + D[4] * r2 * r2 * r2;
    const double xd = xn * rad + 2 * D[2] * xn * yn + D[3] * (r2 + 2 * xn * xn);
    const double yd = yn * rad + D[2] * (r2 + 2 * yn * yn) + 2 * D[3] * xn * yn;
    const double u = K[0] * xd + K[1] * yd + K[2], v = K[4] * yd + K[5];
    worst_row = std::max(worst_row, std::fabs(v - t.row));
    worst_col = std::max(worst_col, std::fabs(u - t.col));
    worst_plane = std::max(worst_plane, std::fabs(t.x - t.frame * o.step));
    ++checked;
    valid += static_cast<std::size_t>(t.valid);
  }
  std::printf("self-check 1: %zu truth points (%zu valid) reprojected through calib.yml: max |row| error %.3g px, "
              "max |col| error %.3g px, max off-sheet %.3g mm\n",
              checked, valid, worst_row, worst_col, worst_plane);
  if (!(worst_row <= 1e-6 && worst_col <= 1e-6 && worst_plane <= 1e-9) || valid == 0) {
    std::cerr << "self-check 1 FAILED\n";
    ++failures;
  }
  // (2) stripe centre of gravity against truth, noise-free. The frames on disk are used when they were
  // rendered without noise, ambient, black level or reflection; else the same frames are rendered again in
  // memory without them (double precision, no quantisation).
  const bool clean_run = o.ambient == 0 && o.black == 0 && o.read_noise == 0 && o.shot_gain == 0 && o.reflection == 0;
  double worst_wide = 0, worst_half = 0, worst_half_thr = 0;
  std::size_t cols_checked = 0;
  const double margin = 4 * o.sigma + 2;
  for (int f = 0; f < o.frames; ++f) {
    const Pose pose = pose_at(o, f);
    const auto cols = trace(o, cam, part, pose);
    std::vector<double> img;
    int W = o.width, H = o.height;
    if (clean_run) {
      char name[64];
      std::snprintf(name, sizeof name, "/frame_%05d.pgm", f);
      if (!read_pgm(o.out + name, W, H, img)) {
        std::cerr << "self-check: cannot read " << name << "\n";
        return 1;
      }
    } else {
      Options quiet = o;
      quiet.reflection = 0;
      img = stripes(quiet, cam, cols);
    }
    for (int c = 0; c < W; ++c) {
      const TruthRow& t = truth[static_cast<std::size_t>(f) * static_cast<std::size_t>(W) + static_cast<std::size_t>(c)];
      if (!t.valid || t.row < margin || t.row > H - 1 - margin) continue;
      // one stripe in the column only (a second lit, seen point would merge with it)
      int drawn = 0;
      for (const Hit& h : cols[static_cast<std::size_t>(c)].hits) drawn += (h.lit && h.seen) ? 1 : 0;
      if (drawn != 1) continue;
      double cg;
      if (column_cog(img, W, H, c, clean_run ? 0.0 : 1e-6, true, cg)) worst_wide = std::max(worst_wide, std::fabs(cg - t.row));
      if (column_cog(img, W, H, c, 0.5, true, cg)) worst_half = std::max(worst_half, std::fabs(cg - t.row));
      if (column_cog(img, W, H, c, 0.5, false, cg)) worst_half_thr = std::max(worst_half_thr, std::fabs(cg - t.row));
      ++cols_checked;
    }
  }
  std::printf("self-check 2 (%s): %zu columns: centre of gravity over the stripe (pixels > 1e-6 of the column's peak, or > 0 DN on disk) "
              "max |error| %.3g px (gate 0.05)\n",
              clean_run ? "frames on disk" : "frames re-rendered without noise, ambient or reflection", cols_checked, worst_wide);
  std::printf("  for information, pixels > 50%% of the peak: plain weights %.3g px, weights less the threshold %.3g px "
              "(the window's truncation bias of the estimator, not the renderer's)\n",
              worst_half, worst_half_thr);
  if (!(worst_wide <= 0.05) || cols_checked == 0) {
    std::cerr << "self-check 2 FAILED\n";
    ++failures;
  }
  return failures ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) {
    std::cerr << "render_frames: cannot create " << o.out << ": " << ec.message() << "\n";
    return 1;
  }
  const Camera cam = make_camera(o);
  const Part part(o);
  write_calib(o.out + "/calib.yml", o, cam);
  std::ofstream truth(o.out + "/truth.csv");
  truth << "frame,col,valid,row,x,y,z,reason\n";
  std::array<std::size_t, 6> counts{};
  for (int f = 0; f < o.frames; ++f) {
    const Pose pose = pose_at(o, f);
    const auto cols = trace(o, cam, part, pose);
    const auto px = expose(o, stripes(o, cam, cols), f);
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%05d.pgm", f);
    if (!write_pgm(o.out + name, o.width, o.height, o.bits, px)) {
      std::cerr << "render_frames: cannot write " << o.out << name << "\n";
      return 1;
    }
    for (int c = 0; c < o.width; ++c) {
      const Column& col = cols[static_cast<std::size_t>(c)];
      ++counts[static_cast<std::size_t>(col.reason)];
      truth << f << "," << c << "," << (col.reason == Reason::ok ? 1 : 0) << ",";
      if (col.chosen < 0) {
        truth << "nan,nan,nan,nan," << reason_name(col.reason) << "\n";
        continue;
      }
      const Hit& h = col.hits[static_cast<std::size_t>(col.chosen)];
      truth << g17(h.row) << "," << g17(f * o.step + h.p.x) << "," << g17(h.p.y) << "," << g17(h.p.z) << ","
            << reason_name(col.reason) << "\n";
    }
  }
  truth.close();
  std::printf("render_frames: %d frames %dx%d %d-bit in %s; columns: ok %zu, shadow %zu, occluded %zu, off_image %zu, "
              "faded %zu, none %zu\n",
              o.frames, o.width, o.height, o.bits, o.out.c_str(), counts[0], counts[1], counts[2], counts[3], counts[4],
              counts[5]);
  if (o.self_check) return self_check(o, cam, part);
  return 0;
}
