// OpenCV-style calibration YAML. See calib_io.hpp.
#include "seamstream/drivers/calib_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

namespace seamstream::drivers {

namespace {
// The numbers of KEY's `data: [ ... ]` (an !!opencv-matrix, its rows and cols into *rows, *cols,
// and their product checked against the data), or of a scalar `KEY: value` (*rows = *cols = 0).
bool numbers(const std::string& text, const std::string& key, std::vector<double>* out, std::string* why, int* rows = nullptr,
             int* cols = nullptr) {
  out->clear();
  if (rows != nullptr) *rows = 0;
  if (cols != nullptr) *cols = 0;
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
  // rows: and cols: between the key and its data (OpenCV writes both).
  int dim[2] = {-1, -1};
  const char* names[2] = {"rows:", "cols:"};
  for (int i = 0; i < 2; ++i) {
    const std::size_t f = text.find(names[i], at);
    if (f != std::string::npos && f < data) dim[i] = std::atoi(text.c_str() + f + 5);
  }
  if (dim[0] < 1 || dim[1] < 1) {
    *why = "'" + key + "' has no rows: and cols: (an !!opencv-matrix gives both)";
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
  if (out->size() != static_cast<std::size_t>(dim[0]) * static_cast<std::size_t>(dim[1])) {
    *why = "'" + key + "' says rows " + std::to_string(dim[0]) + " x cols " + std::to_string(dim[1]) + " but its data has " +
           std::to_string(out->size()) + " values";
    return false;
  }
  for (std::size_t i = 0; i < out->size(); ++i)
    if (!std::isfinite((*out)[i])) {
      *why = "'" + key + "': value " + std::to_string(i + 1) + " of " + std::to_string(out->size()) + " is not finite (nan or inf)";
      return false;
    }
  if (rows != nullptr) *rows = dim[0];
  if (cols != nullptr) *cols = dim[1];
  return true;
}

// KEY, an !!opencv-matrix of `rows x cols` (either way round when one of them is 1: OpenCV writes
// vectors as 1 x N or N x 1); for the distortion any of OpenCV's lengths (4, 5, 8, 12, 14).
bool matrix(const std::string& text, const char* key, int rows, int cols, std::vector<double>* out, std::string* why) {
  int r = 0, c = 0;
  if (!numbers(text, key, out, why, &r, &c)) return false;
  const bool vector = rows == 1 || cols == 1;
  const int n = r * c;
  bool ok;
  if (rows == 1 && cols == 0) ok = (r == 1 || c == 1) && (n == 4 || n == 5 || n == 8 || n == 12 || n == 14);
  else ok = (r == rows && c == cols) || (vector && (r == 1 || c == 1) && n == rows * cols);
  if (!ok) {
    *why = "'" + std::string(key) + "' is " + std::to_string(r) + " x " + std::to_string(c) + ", not " +
           (cols == 0 ? std::string("1 x 4, 5, 8, 12 or 14") : std::to_string(rows) + " x " + std::to_string(cols));
    return false;
  }
  return true;
}

// Where the pose puts the laser plane: it must be the scanner's x = 0 (each frame's travel is added
// to x). Empty when it is (within 0.01 degrees and 0.001 mm), else the figures.
std::string plane_in_scanner(const optics::LaserGeometry& g) {
  double ns[3];
  for (std::size_t r = 0; r < 3; ++r) ns[r] = g.R[3 * r] * g.plane[0] + g.R[3 * r + 1] * g.plane[1] + g.R[3 * r + 2] * g.plane[2];
  const double off = g.plane[3] - (ns[0] * g.t[0] + ns[1] * g.t[1] + ns[2] * g.t[2]);  // n_s . P + off = 0
  const double tilt = std::acos(std::min(1.0, std::fabs(ns[0]))) * 180.0 / 3.14159265358979323846;
  const double at = ns[0] != 0 ? -off / ns[0] : INFINITY;  // where the plane crosses the x axis
  if (tilt <= 0.01 && std::fabs(at) <= 0.001) return {};
  char b[200];
  std::snprintf(b, sizeof b, "the pose puts the laser plane %.3g degrees off the scanner's x = 0 and at x = %.4g mm (each point's x is its travel plus that)",
                tilt, at);
  return b;
}

// The pose's rotation must be one (orthonormal, det +1) and its last row 0 0 0 1.
bool pose_ok(const std::vector<double>& p, std::string* why) {
  double worst = std::fabs(p[12]) + std::fabs(p[13]) + std::fabs(p[14]) + std::fabs(p[15] - 1.0);
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) {
      double d = 0;
      for (std::size_t k = 0; k < 3; ++k) d += p[4 * i + k] * p[4 * j + k];
      worst = std::max(worst, std::fabs(d - (i == j ? 1.0 : 0.0)));
    }
  const double det = p[0] * (p[5] * p[10] - p[6] * p[9]) - p[1] * (p[4] * p[10] - p[6] * p[8]) + p[2] * (p[4] * p[9] - p[5] * p[8]);
  if (worst > 1e-6 || det < 0) {
    *why = "'camera_to_scanner' is not a rotation and translation (R R^T off I by " + std::to_string(worst) + ", det " +
           std::to_string(det) + "; last row 0 0 0 1)";
    return false;
  }
  return true;
}

// A scalar key: absent (*v 0), or a finite number; anything else refused with its name.
bool scalar(const std::string& text, const char* key, double* v, std::string* why) {
  std::vector<double> x;
  std::string w2;
  *v = 0.0;
  if (text.find(std::string(key) + ":") == std::string::npos) return true;
  if (!numbers(text, key, &x, &w2) || x.size() != 1 || !std::isfinite(x[0])) {
    *why = w2.empty() || w2.rfind("no '", 0) == 0 ? "'" + std::string(key) + "' is not a finite number" : w2;
    return false;
  }
  *v = x[0];
  return true;
}

// The camera, its distortion, the laser plane and the camera's pose in the scanner, into g.
bool read_geometry(const std::string& text, optics::LaserGeometry* g, std::string* why) {
  std::vector<double> k, d, plane, pose;
  if (!matrix(text, "camera_matrix", 3, 3, &k, why) || !matrix(text, "distortion_coefficients", 1, 0, &d, why) ||
      !matrix(text, "laser_plane", 1, 4, &plane, why) || !matrix(text, "camera_to_scanner", 4, 4, &pose, why) ||
      !pose_ok(pose, why))
    return false;
  g->camera.fx = k[0];
  g->camera.cx = k[2];
  g->camera.fy = k[4];
  g->camera.cy = k[5];
  g->camera.k1 = d[0];
  g->camera.k2 = d[1];
  g->camera.p1 = d[2];
  g->camera.p2 = d[3];
  g->camera.k3 = d.size() > 4 ? d[4] : 0.0;
  const double n = std::sqrt(plane[0] * plane[0] + plane[1] * plane[1] + plane[2] * plane[2]);
  if (!(n > 0) || !(k[0] > 0) || !(k[4] > 0)) {
    *why = "the laser plane's normal or the focal length is zero";
    return false;
  }
  for (int i = 0; i < 4; ++i) g->plane[i] = plane[static_cast<std::size_t>(i)] / n;
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t col = 0; col < 3; ++col) g->R[3 * r + col] = pose[4 * r + col];
    g->t[r] = pose[4 * r + 3];
  }
  return true;
}

// The travel: one way of the three (a step a frame, an encoder's two keys, or a speed).
bool read_travel(const std::string& text, Calibration* c, std::string* why) {
  const bool has_step = text.find("travel_mm_per_frame:") != std::string::npos,
             has_speed = text.find("travel_speed_mm_s:") != std::string::npos;
  if (!scalar(text, "travel_mm_per_frame", &c->travel_mm_per_frame, why) ||
      !scalar(text, "travel_speed_mm_s", &c->travel_speed_mm_s, why) ||
      !scalar(text, "encoder_mm_per_count", &c->encoder_mm_per_count, why) ||
      !scalar(text, "encoder_counts_per_frame", &c->encoder_counts_per_frame, why))
    return false;
  const bool by_encoder = c->encoder_mm_per_count != 0 || c->encoder_counts_per_frame != 0;
  if (by_encoder && (c->encoder_mm_per_count == 0 || c->encoder_counts_per_frame == 0)) {
    *why = "encoder_mm_per_count and encoder_counts_per_frame go together";
    return false;
  }
  if ((c->travel_mm_per_frame != 0) + (c->travel_speed_mm_s != 0) + by_encoder > 1) {
    *why = "give the travel one way: travel_mm_per_frame, the encoder's two keys, or travel_speed_mm_s";
    return false;
  }
  if (!has_step && !has_speed && !by_encoder) {
    *why = "no travel: give travel_mm_per_frame (mm, negative for a scan that runs backwards, 0 for a scanner that "
           "does not move), the encoder's encoder_mm_per_count and encoder_counts_per_frame, or travel_speed_mm_s";
    return false;
  }
  if (by_encoder) c->travel_mm_per_frame = c->encoder_mm_per_count * c->encoder_counts_per_frame;
  return true;
}

// The image size the calibration was made at (0 x 0: not given).
bool read_image_size(const std::string& text, Calibration* c, std::string* why) {
  double iw = 0, ih = 0;
  if (!scalar(text, "image_width", &iw, why) || !scalar(text, "image_height", &ih, why)) return false;
  if (iw < 0 || ih < 0 || iw > 65536 || ih > 65536 || iw != std::floor(iw) || ih != std::floor(ih)) {
    *why = "image_width and image_height must be whole numbers of pixels 0..65536";
    return false;
  }
  c->image_width = static_cast<int>(iw);
  c->image_height = static_cast<int>(ih);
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
  std::string why;
  if (!read_geometry(text, &c->geometry, &why) || !read_travel(text, c, &why) || !read_image_size(text, c, &why)) {
    *err = path + ": " + why;
    return false;
  }
  c->warning = plane_in_scanner(c->geometry);
  return true;
}

bool check_frame_size(const Calibration& c, std::uint32_t width, std::uint32_t height, std::uint32_t origin_x,
                      std::uint32_t origin_y, std::string* err) {
  if (c.image_width <= 0 || c.image_height <= 0) return true;  // not given: nothing to check
  const auto w = static_cast<std::uint64_t>(c.image_width), h = static_cast<std::uint64_t>(c.image_height);
  if (std::uint64_t{width} + origin_x > w || std::uint64_t{height} + origin_y > h) {
    *err = "a frame of " + std::to_string(width) + " x " + std::to_string(height) + " px" +
           (origin_x || origin_y ? " at " + std::to_string(origin_x) + "," + std::to_string(origin_y) : std::string()) +
           " does not fit the calibration's image_width x image_height, " + std::to_string(w) + " x " + std::to_string(h) +
           ": the calibration is of another camera or mode";
    return false;
  }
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
