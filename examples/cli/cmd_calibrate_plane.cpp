// seamstream calibrate-plane --calib CAM.yml --target DIR:HEIGHT ...: the laser plane from frames of a
// flat target at three or more known heights. Each frame's stripe pixels are intersected with the
// target's plane (z = HEIGHT in the scanner frame, through the calibration's camera-to-scanner pose);
// the points of all heights lie on the laser plane, which a least-squares fit recovers.
#include <algorithm>
#include <cmath>

#include "pgm.hpp"
#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/optics/camera.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace cli {
namespace {
namespace op = seamstream::optics;

struct PlaneOptions {
  std::string calib, out;
  std::vector<std::string> targets;
};

int calibrate_plane(const PlaneOptions& o) {
  std::string err;
  ss::drivers::Calibration cal;
  if (!ss::drivers::read_calibration(o.calib, &cal, &err)) die(err, 1);
  if (o.targets.size() < 3) die("calibrate-plane needs three or more --target DIR:HEIGHT_MM (a plane needs more than one line)");
  const op::LaserGeometry& g = cal.geometry;
  op::PlaneFit fit;
  nlohmann::json per;
  std::vector<unsigned char> mem;
  op::LineExtractor* x = nullptr;
  std::uint32_t width = 0;
  std::vector<op::LinePoint> line;
  for (const std::string& t : o.targets) {
    const auto colon = t.rfind(':');
    char* end = nullptr;
    const double hgt = colon == std::string::npos ? std::nan("") : std::strtod(t.c_str() + colon + 1, &end);
    if (colon == std::string::npos || end == t.c_str() + colon + 1 || *end != '\0' || !std::isfinite(hgt))
      die("--target: '" + t + "' is not DIR:HEIGHT_MM");
    const std::string dir = t.substr(0, colon);
    // The target z = hgt in the camera frame: n = R^T e_z (the pose's third row), d = t_z - hgt.
    const double n[3] = {g.R[6], g.R[7], g.R[8]}, d = g.t[2] - hgt;
    std::uint64_t points = 0;
    for (const std::string& f : pgm_files(dir)) {
      const Pgm pgm = read_pgm(f);
      if (x == nullptr || pgm.width != width) {  // one extractor while the frame width stays
        width = pgm.width;
        mem.assign(op::LineExtractor::required_bytes(width) + 16, 0);
        x = op::LineExtractor::create(width, ss::align_up(mem.data(), 16), mem.size() - 16);
        line.resize(width);
      }
      const op::LineConfig lc = op::line_config_for(pgm.maxval);
      const std::uint8_t bpp = pgm.maxval > 255 ? 2 : 1;
      if (!x || !x->extract(op::Image{pgm.data.data(), pgm.width, pgm.height, std::size_t{pgm.width} * bpp, bpp, 1}, lc, line.data()))
        die(f + ": not an image the extractor takes", 1);
      for (std::uint32_t c = 0; c < pgm.width; ++c) {
        double r[3];
        if (!line[c].valid || !g.camera.unproject(c, line[c].row, r)) continue;
        const double nr = n[0] * r[0] + n[1] * r[1] + n[2] * r[2];
        if (std::fabs(nr) < 1e-12) continue;
        const double s = -d / nr;
        if (!(s > 0)) continue;
        const double X[3] = {s * r[0], s * r[1], s * r[2]};
        fit.add(X);
        ++points;
      }
    }
    if (points == 0) die(dir + ": no stripe found in its frames", 1);
    per.push_back({{"target", dir}, {"height_mm", hgt}, {"points", points}});
  }
  double plane[4], rms = 0;
  if (!fit.solve(plane, &rms)) die("the stripe points do not span a plane (are the heights different?)", 1);
  const double* old = g.plane;
  const double dotp = std::clamp(plane[0] * old[0] + plane[1] * old[1] + plane[2] * old[2], -1.0, 1.0);
  const nlohmann::json j = {{"laser_plane", {plane[0], plane[1], plane[2], plane[3]}}, {"points", fit.count()},
                            {"rms_mm", rms}, {"targets", per},
                            {"change_from_calib", {{"angle_deg", std::acos(std::fabs(dotp)) * 180.0 / M_PI},
                                                   {"offset_mm", std::fabs(plane[3] - (dotp < 0 ? -old[3] : old[3]))}}}};
  std::printf("%s\n", j.dump().c_str());
  if (!o.out.empty()) {
    for (int i = 0; i < 4; ++i) cal.geometry.plane[i] = plane[i];
    if (!ss::drivers::write_calibration(o.out, cal, &err)) die(err, 1);
  }
  return 0;
}
}  // namespace

Command add_calibrate_plane(CLI::App& app) {
  auto o = std::make_shared<PlaneOptions>();
  CLI::App* c = app.add_subcommand("calibrate-plane", "the laser plane from frames of a flat target at known heights");
  c->add_option("--calib", o->calib, "the camera's calibration (intrinsics and camera-to-scanner pose)")->required();
  c->add_option("--target", o->targets, "DIR:HEIGHT_MM: a directory of PGM frames of the target at that height (3 or more)")
      ->required();
  c->add_option("--out", o->out, "the calibration with the fitted laser plane");
  return {c, [o] { return calibrate_plane(*o); }};
}

}  // namespace cli
