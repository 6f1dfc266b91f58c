// The calibration of a camera + line-laser profiler in the YAML that OpenCV's calibration writes
// (cv::FileStorage: camera_matrix and distortion_coefficients as !!opencv-matrix), with three keys
// of seamstream's beside them: laser_plane (1 x 4: nx ny nz d, camera frame, n . X + d = 0),
// camera_to_scanner (4 x 4, row major) and the travel along the scan, one of: travel_mm_per_frame
// (a constant step), encoder_counts_per_frame with encoder_mm_per_count (a trigger divider on an
// encoder: their product is the step), or travel_speed_mm_s (a constant speed, with the frames'
// timestamps). One of them is required (travel_mm_per_frame: 0 for a scanner that does not move).
// Lengths are mm; the first frame is at travel 0. Every matrix's rows x cols must match its data and
// its key's shape, every value be finite, the pose a rotation; a failure names the key.
#pragma once

#include <cstdint>
#include <string>

#include "seamstream/optics/camera.hpp"

namespace seamstream::drivers {

struct Calibration {
  optics::LaserGeometry geometry;
  double travel_mm_per_frame = 0;  ///< the step per frame (from the encoder keys when they are given)
  double travel_speed_mm_s = 0;    ///< or a constant speed
  double encoder_mm_per_count = 0, encoder_counts_per_frame = 0;
  int image_width = 0, image_height = 0;  ///< 0: not given (frames are then not checked against it)
  std::string warning;  ///< set when the pose does not map the laser plane to the scanner's x = 0 (the figures)
};

/// Reads FILE; false with *err naming the missing or malformed key.
bool read_calibration(const std::string& path, Calibration* out, std::string* err);
/// Whether a frame of width x height px whose first pixel is the sensor's (origin_x, origin_y) fits
/// the calibration's image_width x image_height (true when they are not given); false with *err.
bool check_frame_size(const Calibration& c, std::uint32_t width, std::uint32_t height, std::uint32_t origin_x,
                      std::uint32_t origin_y, std::string* err);
/// Writes FILE in the same format (what `seamstream sim --frames` leaves beside its frames).
bool write_calibration(const std::string& path, const Calibration& c, std::string* err);

}  // namespace seamstream::drivers
