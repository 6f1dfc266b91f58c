// What `run` and `record` share about cameras: the --source spec of a camera or a frame directory
// (frames:DIR?calib=FILE, v4l2:DEVICE?calib=FILE&format=..&roi=..&fps=..&exposure=..&gain=..&memory=..,
// both with the laser-line choices method=cog|br4|gauss&min_peak=DN&k_sigma=K&threshold=F) and
// opening a V4L2 camera with it.
#pragma once

#include <memory>
#include <string>

#include "seamstream/drivers/frame_profiler.hpp"
#include "seamstream/drivers/v4l2_capture.hpp"

namespace cli {

struct CameraSpec {
  std::string path, calib, format;
  seamstream::drivers::V4l2Roi roi;
  double fps = 0.0;
  std::int32_t exposure = -1, gain = -1;
  bool userptr = false;
  seamstream::drivers::LineChoice line;  ///< method, min_peak, k_sigma, threshold
};

/// Parses a laser-line choice's value (method=, min_peak=, k_sigma=, threshold=) into ch; false
/// when the key is not one of them. Dies with `where` and the key named on a bad value.
bool line_option(seamstream::drivers::LineChoice& ch, const std::string& where, const std::string& key, const std::string& v);

/// Parses "PATH?key=value&..." (frames: takes calib and the laser-line choices; a camera the rest too). calib defaults to
/// PATH/calib.yml for a frame directory and is required for a camera (required_calib). Dies with
/// the option named.
CameraSpec camera_spec(const std::string& scheme, const std::string& spec, bool camera, bool required_calib = true);

/// Opens the camera of a v4l2: spec; says on stderr what it could not set and what it streams.
/// Dies (exit 1) when it cannot be opened.
std::unique_ptr<seamstream::drivers::V4l2Capture> open_camera(const CameraSpec& cs);

}  // namespace cli
