// Camera specs and opening. See camera_common.hpp.
#include "camera_common.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>

#include "cli_common.hpp"

namespace cli {

namespace dr = seamstream::drivers;

// "DIR?calib=FILE" / "DEVICE?calib=FILE&format=GREY&roi=X,Y,W,H&fps=F&exposure=N&gain=N&memory=userptr":
// the path, the calibration (default DIR/calib.yml for frames:, required for v4l2:) and, for a
// camera, what to set on it.
namespace {
std::uint32_t spec_uint(const std::string& where, const std::string& key, const std::string& v, std::uint32_t hi) {
  char* end = nullptr;
  errno = 0;
  const unsigned long x = std::strtoul(v.c_str(), &end, 10);
  if (v.empty() || v[0] == '-' || end == nullptr || *end != '\0' || errno != 0 || x > hi)
    die(where + ": " + key + " must be a whole number 0.." + std::to_string(hi) + ", not '" + v + "'");
  return static_cast<std::uint32_t>(x);
}
double spec_real(const std::string& where, const std::string& key, const std::string& v, double lo, double hi, const char* range) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end == nullptr || *end != '\0' || errno != 0 || !(x >= lo && x <= hi))
    die(where + ": " + key + " must be a number " + range + ", not '" + v + "'");
  return x;
}
const char* const kLineKeys = "method=cog|br4|gauss, min_peak=DN, k_sigma=K, threshold=F";
void camera_option(CameraSpec& c, const std::string& where, const std::string& kv, bool camera) {
  const auto eq = kv.find('=');
  const std::string key = kv.substr(0, eq), v = eq == std::string::npos ? std::string() : kv.substr(eq + 1);
  if (key == "calib") return void(c.calib = v);
  if (line_option(c.line, where, key, v)) return;
  if (!camera) die(where + ": '" + kv + "' is not calib=FILE or " + kLineKeys);
  if (key == "format") return void(c.format = v);
  if (key == "roi") {
    std::uint32_t r[4];
    std::string rest = v;
    for (int i = 0; i < 4; ++i) {
      const auto comma = rest.find(',');
      if ((i < 3) != (comma != std::string::npos)) die(where + ": roi must be X,Y,W,H in pixels, not '" + v + "'");
      r[i] = spec_uint(where, "roi", rest.substr(0, comma), 65535);
      rest = comma == std::string::npos ? std::string() : rest.substr(comma + 1);
    }
    if (r[2] == 0 || r[3] == 0) die(where + ": roi's width and height must be at least 1");
    return void(c.roi = dr::V4l2Roi{r[0], r[1], r[2], r[3]});
  }
  if (key == "fps") {
    const std::uint32_t f = spec_uint(where, "fps", v, 100000);
    if (f == 0) die(where + ": fps must be at least 1");
    return void(c.fps = f);
  }
  if (key == "exposure") return void(c.exposure = static_cast<std::int32_t>(spec_uint(where, "exposure", v, 1u << 30)));
  if (key == "gain") return void(c.gain = static_cast<std::int32_t>(spec_uint(where, "gain", v, 1u << 30)));
  if (key == "memory" && (v == "mmap" || v == "userptr")) return void(c.userptr = v == "userptr");
  die(where + ": '" + kv + "' is not calib=FILE, format=FOURCC, roi=X,Y,W,H, fps=N, exposure=N (100 us), gain=N, memory=mmap|userptr or " +
      kLineKeys);
}
}  // namespace

bool line_option(dr::LineChoice& ch, const std::string& where, const std::string& key, const std::string& v) {
  if (key == "method") {
    if (!seamstream::optics::parse_method(v.c_str(), &ch.method)) die(where + ": method must be cog, br4 or gauss, not '" + v + "'");
  } else if (key == "min_peak") {
    ch.min_peak = spec_uint(where, key, v, 65535);
    if (ch.min_peak == 0) die(where + ": min_peak must be at least 1 (DN over the background)");
  } else if (key == "k_sigma") {
    ch.k_sigma = static_cast<float>(spec_real(where, key, v, 0.0, 1000.0, "0..1000"));
  } else if (key == "threshold") {
    ch.cog_threshold = static_cast<float>(spec_real(where, key, v, 0.0, 0.49, "0..0.49 (a share of the peak's height)"));
  } else {
    return false;
  }
  return true;
}

CameraSpec camera_spec(const std::string& scheme, const std::string& spec, bool camera, bool required_calib) {
  CameraSpec c;
  const auto q = spec.find('?');
  c.path = spec.substr(0, q);
  std::string query = q == std::string::npos ? std::string() : spec.substr(q + 1);
  while (!query.empty()) {
    const auto amp = query.find('&');
    camera_option(c, "--source " + scheme + spec, query.substr(0, amp), camera);
    query = amp == std::string::npos ? std::string() : query.substr(amp + 1);
  }
  if (c.calib.empty() && !camera) c.calib = c.path + "/calib.yml";
  if (c.calib.empty() && required_calib) die("--source " + scheme + spec + ": give the camera's calibration with ?calib=FILE");
  return c;
}

std::unique_ptr<dr::V4l2Capture> open_camera(const CameraSpec& cs) {
  dr::V4l2Config vc;
  vc.device = cs.path;
  if (!cs.format.empty()) {
    const std::string f = (cs.format + "    ").substr(0, 4);
    vc.fourcc = static_cast<std::uint32_t>(f[0]) | (static_cast<std::uint32_t>(f[1]) << 8) |
                (static_cast<std::uint32_t>(f[2]) << 16) | (static_cast<std::uint32_t>(f[3]) << 24);
  }
  vc.roi = cs.roi;
  vc.fps = cs.fps;
  vc.exposure = cs.exposure;
  vc.gain = cs.gain;
  vc.userptr = cs.userptr;
  std::string err;
  auto cam = dr::V4l2Capture::open(vc, dr::real_v4l2_calls(), &err);
  if (!cam) die(err, 1);
  const dr::V4l2Setup& su = cam->setup();
  for (const std::string& n : su.notes) std::fprintf(stderr, "seamstream: warning: v4l2:%s: %s\n", cs.path.c_str(), n.c_str());
  std::fprintf(stderr, "seamstream: receiving on v4l2:%s (%ux%u %s at %u,%u, %s buffers)\n", cs.path.c_str(), cam->width(),
               cam->height(), dr::fourcc_name(cam->fourcc()).c_str(), su.origin_x, su.origin_y, su.memory.c_str());
  return cam;
}

}  // namespace cli
