// OpenCV-style calibration YAML. See calib_io.hpp.
#include "seamstream/drivers/calib_io.hpp"

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

namespace seamstream::drivers {

namespace {
// The numbers of KEY's `data: [ ... ]` (an !!opencv-matrix), or of a scalar `KEY: value`.
bool numbers(const std::string& text, const std::string& key, std::vector<double>* out, std::string* why) {
  out->clear();
  std::size_t at = 0;
  for (;;) {
    at = text.find(key + ":", at);
    if (at == std::string::npos) {
      *why = "no '" + key + "'";
      return false;
    }
    if (at == 0 || text[at - 1] == '\n') break;  // a top-level key, not a substring of another
    at += key.size();
  }
  const std::size_t line_end = text.find('\n', at);
  const std::string rest = text.substr(at + key.size() + 1, line_end == std::string::npos ? std::string::npos : line_end - at - key.size() - 1);
  if (rest.find("!!opencv-matrix") == std::string::npos) {
    std::istringstream s(rest);
    double v;
    if (!(s >> v)) {
      *why = "'" + key + "' is not a number";
      return false;
    }
    out->push_back(v);
    return true;
  }
  const std::size_t data = text.find("data:", at), open = text.find('[', data), close = text.find(']', open);
  if (data == std::string::npos || open == std::string::npos || close == std::string::npos) {
    *why = "'" + key + "' has no data: [ ... ]";
    return false;
  }
  std::string body = text.substr(open + 1, close - open - 1);
  for (char& ch : body)
    if (ch == ',') ch = ' ';
  std::istringstream s(body);
  for (std::string tok; s >> tok;) {
    // OpenCV writes non-finite values as YAML's .Inf, -.Inf and .Nan: read them as such (and refuse
    // them later), and anything else that is not a number now.
    std::string t = tok;
    if (t == ".Inf" || t == ".inf" || t == "+.Inf") t = "inf";
    else if (t == "-.Inf" || t == "-.inf") t = "-inf";
    else if (t == ".Nan" || t == ".NaN" || t == ".nan") t = "nan";
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0') {
      *why = "'";
      *why += key;
      *why += "': '";
      *why += tok;
      *why += "' is not a number";
      return false;
    }
    out->push_back(v);
  }
  return true;
}
}  // namespace

bool read_calibration(const std::string& path, Calibration* c, std::string* err) {
  std::ifstream in(path);
  if (!in) {
    *err = path + ": cannot open the calibration";
    return false;
  }
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  std::vector<double> k, d, plane, pose, w, h;
  std::string why;
  if (!numbers(text, "camera_matrix", &k, &why) || k.size() != 9 || !numbers(text, "distortion_coefficients", &d, &why) ||
      d.size() < 4 || !numbers(text, "laser_plane", &plane, &why) || plane.size() != 4 ||
      !numbers(text, "camera_to_scanner", &pose, &why) || pose.size() != 16) {
    *err = path + ": " + (why.empty() ? std::string("a matrix has the wrong number of values") : why);
    return false;
  }
  for (const std::vector<double>* v : {&k, &d, &plane, &pose})
    for (double x : *v)
      if (!std::isfinite(x)) {
        *err = path + ": a calibration value is not finite (nan or inf)";
        return false;
      }
  optics::LaserGeometry& g = c->geometry;
  g.camera.fx = k[0];
  g.camera.cx = k[2];
  g.camera.fy = k[4];
  g.camera.cy = k[5];
  g.camera.k1 = d[0];
  g.camera.k2 = d[1];
  g.camera.p1 = d[2];
  g.camera.p2 = d[3];
  g.camera.k3 = d.size() > 4 ? d[4] : 0.0;
  const double n = std::sqrt(plane[0] * plane[0] + plane[1] * plane[1] + plane[2] * plane[2]);
  if (!(n > 0) || !(k[0] > 0) || !(k[4] > 0)) {
    *err = path + ": the laser plane's normal or the focal length is zero";
    return false;
  }
  for (int i = 0; i < 4; ++i) g.plane[i] = plane[static_cast<std::size_t>(i)] / n;
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t col = 0; col < 3; ++col) g.R[3 * r + col] = pose[4 * r + col];
    g.t[r] = pose[4 * r + 3];
  }
  // The travel: one way of the three.
  auto scalar = [&](const char* key) {
    std::vector<double> v;
    std::string ignored;
    return numbers(text, key, &v, &ignored) && !v.empty() ? v[0] : 0.0;
  };
  c->travel_mm_per_frame = scalar("travel_mm_per_frame");
  c->travel_speed_mm_s = scalar("travel_speed_mm_s");
  c->encoder_mm_per_count = scalar("encoder_mm_per_count");
  c->encoder_counts_per_frame = scalar("encoder_counts_per_frame");
  for (double v : {c->travel_mm_per_frame, c->travel_speed_mm_s, c->encoder_mm_per_count, c->encoder_counts_per_frame})
    if (!std::isfinite(v)) {
      *err = path + ": a travel value is not finite (nan or inf)";
      return false;
    }
  const bool by_encoder = c->encoder_mm_per_count != 0 || c->encoder_counts_per_frame != 0;
  if (by_encoder && (c->encoder_mm_per_count == 0 || c->encoder_counts_per_frame == 0)) {
    *err = path + ": encoder_mm_per_count and encoder_counts_per_frame go together";
    return false;
  }
  if ((c->travel_mm_per_frame != 0) + (c->travel_speed_mm_s != 0) + by_encoder > 1) {
    *err = path + ": give the travel one way: travel_mm_per_frame, the encoder's two keys, or travel_speed_mm_s";
    return false;
  }
  if (by_encoder) c->travel_mm_per_frame = c->encoder_mm_per_count * c->encoder_counts_per_frame;
  c->image_width = numbers(text, "image_width", &w, &why) && !w.empty() ? static_cast<int>(w[0]) : 0;
  c->image_height = numbers(text, "image_height", &h, &why) && !h.empty() ? static_cast<int>(h[0]) : 0;
  return true;
}

bool write_calibration(const std::string& path, const Calibration& c, std::string* err) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    *err = path + ": cannot create";
    return false;
  }
  const optics::LaserGeometry& g = c.geometry;
  auto matrix = [&](const char* key, int rows, int cols, const double* v) {
    std::fprintf(f, "%s: !!opencv-matrix\n   rows: %d\n   cols: %d\n   dt: d\n   data: [", key, rows, cols);
    for (int i = 0; i < rows * cols; ++i) std::fprintf(f, "%s %.17g", i ? "," : "", v[i]);
    std::fprintf(f, " ]\n");
  };
  std::fprintf(f, "%%YAML:1.0\n---\nimage_width: %d\nimage_height: %d\n", c.image_width, c.image_height);
  const double k[9] = {g.camera.fx, 0, g.camera.cx, 0, g.camera.fy, g.camera.cy, 0, 0, 1};
  const double d[5] = {g.camera.k1, g.camera.k2, g.camera.p1, g.camera.p2, g.camera.k3};
  const double pose[16] = {g.R[0], g.R[1], g.R[2], g.t[0], g.R[3], g.R[4], g.R[5], g.t[1],
                           g.R[6], g.R[7], g.R[8], g.t[2], 0, 0, 0, 1};
  matrix("camera_matrix", 3, 3, k);
  matrix("distortion_coefficients", 1, 5, d);
  matrix("laser_plane", 1, 4, g.plane);
  matrix("camera_to_scanner", 4, 4, pose);
  if (c.encoder_counts_per_frame != 0) {
    std::fprintf(f, "encoder_mm_per_count: %.17g\n", c.encoder_mm_per_count);
    std::fprintf(f, "encoder_counts_per_frame: %.17g\n", c.encoder_counts_per_frame);
  } else if (c.travel_speed_mm_s != 0) {
    std::fprintf(f, "travel_speed_mm_s: %.17g\n", c.travel_speed_mm_s);
  } else {
    std::fprintf(f, "travel_mm_per_frame: %.17g\n", c.travel_mm_per_frame);
  }
  if (std::fclose(f) != 0) {
    *err = path + ": write failed";
    return false;
  }
  return true;
}

}  // namespace seamstream::drivers
