// seamstream sim --frames DIR: camera frames of the simulated scan as a camera + line-laser
// profiler sees them (one 8-bit PGM a travel step), with the calibration that made them and the
// truth: per frame and column the stripe's exact row and the 3-D point it shows.
//
// The laser plane is the profile plane of the simulator (x = travel); the camera sits 90 mm back
// along the travel and looks at the fillet at about 24 degrees to the plane, an OpenCV-style
// pinhole with Brown-Conrady distortion. Each column's stripe is a Gaussian across the rows
// (sigma 1.3 px) centred on the projected profile, its pixels scattered by laser speckle (a
// multiplicative factor of the given contrast), as bright as --stripe-peak of full scale (above 1 it
// clips), plus the web's stripe reflected in the flange (a ghost of --reflection of its brightness:
// the web's profile mirrored in the flange's top plane, the classic second line on a fillet), on
// ambient light with pixel noise; 8-, 12- or 16-bit (--frame-bits). Dropouts are the profile's own
// (its NaN points leave gaps in the stripe). The truth is the direct stripe's.
#include <sys/stat.h>

#include <cmath>

#include "pgm.hpp"
#include "seamstream/drivers/calib_io.hpp"

namespace cli {
namespace {

struct Vec {
  double x, y, z;
};
Vec sub(Vec a, Vec b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double dot(Vec a, Vec b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec cross(Vec a, Vec b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
Vec unit(Vec a) {
  const double n = std::sqrt(dot(a, a));
  return {a.x / n, a.y / n, a.z / n};
}

// Camera pose, laser plane and intrinsics; the focal length frames the profile's projection.
ss::drivers::Calibration make_camera(const std::vector<ss::Point>& profile, std::uint32_t w, std::uint32_t h, double step) {
  const Vec c{-90.0, 60.0, 220.0}, target{0.0, 35.0, 20.0};
  const Vec zc = unit(sub(target, c));
  const Vec ey{0, 1, 0};
  const Vec xc = unit(sub(ey, {zc.x * dot(ey, zc), zc.y * dot(ey, zc), zc.z * dot(ey, zc)}));
  const Vec yc = cross(zc, xc);
  ss::drivers::Calibration cal;
  auto& g = cal.geometry;
  const double R[9] = {xc.x, yc.x, zc.x, xc.y, yc.y, zc.y, xc.z, yc.z, zc.z};  // columns: the camera axes
  for (int i = 0; i < 9; ++i) g.R[i] = R[i];
  g.t[0] = c.x;
  g.t[1] = c.y;
  g.t[2] = c.z;
  // Scanner plane x = 0 in camera coordinates: normal R^T e_x, through X0 = -R^T c.
  const Vec n{R[0], R[1], R[2]};
  const Vec x0{-(R[0] * c.x + R[3] * c.y + R[6] * c.z), -(R[1] * c.x + R[4] * c.y + R[7] * c.z),
               -(R[2] * c.x + R[5] * c.y + R[8] * c.z)};
  g.plane[0] = n.x;
  g.plane[1] = n.y;
  g.plane[2] = n.z;
  g.plane[3] = -dot(n, x0);
  // Frame the profile: normalised coordinates of its points, 90% of the width.
  double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
  for (const ss::Point& p : profile) {
    if (!std::isfinite(p.x_mm)) continue;
    const Vec d = sub({0.0, p.y_mm, p.z_mm}, c);
    const double X = dot(d, xc), Y = dot(d, yc), Z = dot(d, zc);
    lo[0] = std::min(lo[0], X / Z);
    hi[0] = std::max(hi[0], X / Z);
    lo[1] = std::min(lo[1], Y / Z);
    hi[1] = std::max(hi[1], Y / Z);
  }
  const double f = std::min(0.9 * w / (hi[0] - lo[0]), 0.9 * h / (hi[1] - lo[1]));
  g.camera.fx = g.camera.fy = f;
  g.camera.cx = 0.5 * w - f * 0.5 * (lo[0] + hi[0]);
  g.camera.cy = 0.5 * h - f * 0.5 * (lo[1] + hi[1]);
  g.camera.k1 = -0.08;
  g.camera.k2 = 0.02;
  g.camera.p1 = 0.0005;
  g.camera.p2 = -0.0003;
  cal.travel_mm_per_frame = step;
  cal.image_width = static_cast<int>(w);
  cal.image_height = static_cast<int>(h);
  return cal;
}

// One frame: the profile's segments projected; per column the stripe row (interpolated along the
// segment that crosses it), drawn as a Gaussian; the truth row and 3-D point per column.
struct Truth {
  double row = -1;
  ss::Point p{};
  int crossings = 0;
};
void render(const ss::drivers::Calibration& cal, const std::vector<ss::Point>& prof, double travel, std::uint32_t w,
            std::uint32_t h, const FrameLook& look, ss::Rng& rng, std::vector<float>& img, std::vector<Truth>& truth) {
  const auto& g = cal.geometry;
  img.assign(std::size_t{w} * h, 0.0f);
  truth.assign(w, Truth{});
  auto project = [&](const ss::Point& p, double* u, double* v) {
    const double d[3] = {p.x_mm - travel - g.t[0], p.y_mm - g.t[1], p.z_mm - g.t[2]};
    const double X[3] = {g.R[0] * d[0] + g.R[3] * d[1] + g.R[6] * d[2], g.R[1] * d[0] + g.R[4] * d[1] + g.R[7] * d[2],
                         g.R[2] * d[0] + g.R[5] * d[1] + g.R[8] * d[2]};
    return g.camera.project(X, u, v);
  };
  const double full = look.full(), amp = look.peak * full;
  // The reflection is light of its own, added to the direct stripe's (each drawn as the brightest
  // of the segments that cross a pixel: a surface, not a sum of its segments).
  std::vector<float> glow(look.reflection > 0.0 ? img.size() : 0, 0.0f);
  // One segment a to b of the profile drawn as a stripe of that amplitude; the direct one (ghost
  // false) also leaves the truth.
  auto segment = [&](const ss::Point& a, const ss::Point& b, double amplitude, bool ghost) {
    double ua, va, ub, vb;
    if (!project(a, &ua, &va) || !project(b, &ub, &vb)) return;
    if (std::fabs(ub - ua) > 8.0 || std::fabs(vb - va) > 8.0) return;  // a jump: not one surface
    const double u0 = std::min(ua, ub), u1 = std::max(ua, ub);
    for (auto c = static_cast<long>(std::ceil(u0)); c <= static_cast<long>(std::floor(u1)) && c < static_cast<long>(w); ++c) {
      if (c < 0 || u1 == u0) continue;
      const double s = (static_cast<double>(c) - ua) / (ub - ua);
      const double v = va + s * (vb - va);
      if (!ghost) {
        Truth& t = truth[static_cast<std::size_t>(c)];
        if (t.crossings == 0 || std::fabs(v - t.row) > 3.0) ++t.crossings;
        t.row = v;
        t.p = ss::Point{static_cast<float>(a.x_mm + s * (b.x_mm - a.x_mm) - travel), static_cast<float>(a.y_mm + s * (b.y_mm - a.y_mm)),
                        static_cast<float>(a.z_mm + s * (b.z_mm - a.z_mm)), 0.0f, 0};
      }
      for (long r = static_cast<long>(v) - 6; r <= static_cast<long>(v) + 6; ++r) {
        if (r < 0 || r >= static_cast<long>(h)) continue;
        const double dv = (static_cast<double>(r) - v) / 1.3;
        float& px = (ghost ? glow : img)[static_cast<std::size_t>(r) * w + static_cast<std::size_t>(c)];
        const double speckle = look.speckle > 0.0 ? std::max(0.0, 1.0 + look.speckle * rng.normal()) : 1.0;
        px = std::max(px, static_cast<float>(amplitude * speckle * std::exp(-0.5 * dv * dv)));
      }
    }
  };
  auto usable = [](const ss::Point& p) { return std::isfinite(p.x_mm) && ss::sim_label(p.tag) != ss::SimLabel::kOutlier; };
  for (std::size_t i = 0; i + 1 < prof.size(); ++i)
    if (usable(prof[i]) && usable(prof[i + 1])) segment(prof[i], prof[i + 1], amp, false);
  if (look.reflection > 0.0) {  // the web's stripe mirrored in the flange's top plane
    double zf = -1e30;
    for (const ss::Point& p : prof)
      if (usable(p) && ss::sim_label(p.tag) == ss::SimLabel::kFlange) zf = std::max(zf, static_cast<double>(p.z_mm));
    auto mirror = [&](ss::Point p) {
      p.z_mm = static_cast<float>(2.0 * zf - p.z_mm);
      return p;
    };
    for (std::size_t i = 0; zf > -1e29 && i + 1 < prof.size(); ++i)
      if (usable(prof[i]) && usable(prof[i + 1]) && ss::sim_label(prof[i].tag) == ss::SimLabel::kWeb &&
          ss::sim_label(prof[i + 1].tag) == ss::SimLabel::kWeb)
        segment(mirror(prof[i]), mirror(prof[i + 1]), amp * look.reflection, true);
    for (std::size_t i = 0; i < img.size(); ++i) img[i] += glow[i];
  }
  const double ambient = 12.0 / 255.0 * full, noise = 2.0 / 255.0 * full;
  for (float& px : img) px = static_cast<float>(std::clamp(px + ambient + noise * rng.normal(), 0.0, full));
}

// The rendered frame at its bit depth: 8-bit PGM, or 16-bit (maxval 4095 or 65535).
bool write_simulated_frame(const std::string& path, std::uint32_t w, std::uint32_t h, const FrameLook& look, const std::vector<float>& img,
                 std::vector<std::uint8_t>& px) {
  const std::size_t bpp = look.bits == 8 ? 1 : 2;
  px.resize(bpp * img.size());
  for (std::size_t i = 0; i < img.size(); ++i) {
    const auto v = static_cast<std::uint16_t>(std::lround(img[i]));
    px[bpp * i] = static_cast<std::uint8_t>(v & 0xFF);
    if (bpp == 2) px[2 * i + 1] = static_cast<std::uint8_t>(v >> 8);
  }
  std::string err;
  return ss::drivers::write_pgm(path, w, h, static_cast<std::uint32_t>(look.full()), px.data(), &err);
}
}  // namespace

// Frames of a flat calibration target at height z = flat_mm (scanner frame) under the camera the scan's
// frames use: the stripe runs straight across the target.
int sim_flat_frames(const std::string& dir, const ss::SimConfig& sc, std::uint32_t w, std::uint32_t h, double flat_mm,
                    const FrameLook& look, const ss::drivers::Calibration& cal) {
  std::vector<ss::Point> prof;
  for (int i = 0; i <= 1200; ++i) prof.push_back(ss::Point{0.0f, static_cast<float>(-10.0 + 0.1 * i), static_cast<float>(flat_mm), 0.0f, 1});
  std::vector<float> img;
  std::vector<std::uint8_t> px(std::size_t{w} * h);
  std::vector<Truth> truth;
  ss::Rng rng(sc.seed ^ 0x5EEDF1A7ull);
  for (std::uint32_t k = 0; k < 5; ++k) {
    render(cal, prof, 0.0, w, h, look, rng, img, truth);
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%05u.pgm", k);
    if (!write_simulated_frame(dir + name, w, h, look, img, px)) die(dir + name + ": write failed", 1);
  }
  std::string err;
  if (!ss::drivers::write_calibration(dir + "/calib.yml", cal, &err)) die(err, 1);
  std::fprintf(stderr, "seamstream: wrote 5 frames of a flat target at z = %g mm, and calib.yml, to %s\n", flat_mm, dir.c_str());
  return 0;
}

int sim_frames(const std::string& dir, const ss::SimConfig& base, std::uint32_t w, std::uint32_t h, double flat_mm,
               const FrameLook& look) {
  ss::SimConfig sc = base;
  sc.sensors = 1;
  ::mkdir(dir.c_str(), 0755);
  if (std::isfinite(flat_mm)) {  // the camera the scan's frames would use, framed on its first profile
    ss::ProfileSim first(sc);
    std::vector<ss::Point> b(first.max_points());
    ss::Scanline fl;
    if (!first.next(b.data(), &fl)) die("the simulator gave no profile", 3);
    return sim_flat_frames(dir, sc, w, h, flat_mm, look, make_camera(std::vector<ss::Point>(fl.points, fl.points + fl.count), w, h, 0.0));
  }
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  ss::Scanline l;
  std::vector<float> img;
  std::vector<std::uint8_t> px(std::size_t{w} * h);
  std::vector<Truth> truth;
  ss::Rng rng(sc.seed ^ 0xF4A3E5ull);
  ss::drivers::Calibration cal;
  std::FILE* tf = std::fopen((dir + "/truth.csv").c_str(), "w");
  if (!tf) die(dir + "/truth.csv: cannot create", 1);
  std::fprintf(tf, "frame,col,row,x,y,z,crossings\n");
  std::uint32_t k = 0;
  Progress progress(true);
  while (sim.next(buf.data(), &l)) {
    const std::vector<ss::Point> prof(l.points, l.points + l.count);
    if (k == 0) cal = make_camera(prof, w, h, sc.travel_step_mm);
    render(cal, prof, l.header.travel_mm, w, h, look, rng, img, truth);
    char name[32];
    std::snprintf(name, sizeof name, "/frame_%05u.pgm", k);
    if (!write_simulated_frame(dir + name, w, h, look, img, px)) die(dir + name + ": write failed", 1);
    for (std::uint32_t c = 0; c < w; ++c)
      if (truth[c].crossings > 0)
        std::fprintf(tf, "%u,%u,%.4f,%.4f,%.4f,%.4f,%d\n", k, c, truth[c].row, static_cast<double>(truth[c].p.x_mm),
                     static_cast<double>(truth[c].p.y_mm), static_cast<double>(truth[c].p.z_mm), truth[c].crossings);
    ++k;
    progress.update(static_cast<double>(k) / static_cast<double>(sim.scanlines()), k);
  }
  progress.done();
  std::fclose(tf);
  std::string err;
  if (!ss::drivers::write_calibration(dir + "/calib.yml", cal, &err)) die(err, 1);
  std::fprintf(stderr, "seamstream: wrote %u frames of %ux%u, calib.yml and truth.csv to %s\n", k, w, h, dir.c_str());
  return 0;
}

}  // namespace cli
