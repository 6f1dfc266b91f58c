// Laser-line profiler simulator over a T-profile plate with fillet welds.
//
// The plate's cross-section lies in the y-z plane (flange top at z = 0, web standing on it at
// y = 0), the scanner travels along x. Each sensor fans a laser line over one weld; every ray is
// cast against the flange, the web and the two convex weld beads, the nearest hit wins (so
// occlusion is real). Range noise acts along the ray; dropouts come out as NaN points, as a
// profiler's 'no data'; outliers land at a random range on their ray. The plate is tilted and
// warped. Every point carries its ground truth in the tag (see sim_label()).
//
// Generation is streaming: one profile at a time into the caller's buffer, no allocation.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/rng.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream {

enum class SimLabel : std::uint8_t { kNone = 0, kFlange = 1, kWeb = 2, kWeld = 3, kOutlier = 4 };

inline SimLabel sim_label(std::uint32_t tag) noexcept { return static_cast<SimLabel>(tag & 0xFu); }
inline std::uint32_t sim_sensor(std::uint32_t tag) noexcept { return (tag >> 4) & 0xFu; }
const char* sim_label_name(SimLabel l) noexcept;

struct SimConfig {
  float length_mm = 500.0f;            ///< plate length along the travel axis
  float flange_width_mm = 200.0f;
  float flange_thickness_mm = 12.0f;
  float web_height_mm = 80.0f;
  float web_thickness_mm = 10.0f;
  float weld_leg_mm = 6.0f;            ///< fillet leg on both plates
  float weld_convexity_mm = 1.0f;      ///< bead bulge over the 45-degree chord (0: flat fillet, < 0: concave)
  float weld_zone_margin_mm = 1.0f;    ///< plate points this close to a weld toe are weld zone too
  float travel_step_mm = 0.25f;        ///< profile spacing along travel
  std::uint32_t points_per_profile = 800;  ///< per sensor
  std::uint32_t sensors = 2;           ///< 1: right weld only; 2: one sensor per weld
  float fan_deg = 40.0f;               ///< full opening of the laser fan
  float standoff_mm = 180.0f;          ///< sensor to weld distance
  float sensor_tilt_deg = 45.0f;       ///< view direction from vertical
  float range_noise_mm = 0.02f;        ///< 1-sigma, along the ray
  float dropout = 0.01f;               ///< probability a ray gives no data (NaN point)
  float outlier = 0.001f;              ///< probability of a spurious return
  float tilt_deg = 0.5f;               ///< plate roll about the travel axis
  float warp_mm = 0.4f;                ///< amplitude of a smooth plate warp
  float root_gap_mm = 0.0f;            ///< the web stands this far above the flange (under the bead)
  float tack_every_mm = 0.0f;          ///< tack welds this far apart along travel (0: none)
  float tack_length_mm = 8.0f;         ///< length of a tack weld
  float tack_leg_mm = 4.0f;            ///< a tack's leg: the bead there is the larger of it and weld_leg_mm
  float spatter_per_m = 0.0f;          ///< weld spatter droplets on the flange per metre and side
  float reflection = 0.0f;             ///< probability that a ray near the joint returns the web's mirror image
  std::uint64_t seed = 7;
};

/// The true seam of one side at a travel position, in the scan's (y, z) after the plate's roll
/// and warp: what seamstream seam is measured against.
struct SimSeamTruth {
  float root[2];        ///< the web face's line meets the flange's
  float toe_flange[2];  ///< where the bead leaves the flange
  float toe_web[2];     ///< where the bead leaves the web
  float leg_mm;         ///< both legs (0: an open joint)
  float convexity_mm;
  float root_gap_mm;
  bool tack;            ///< inside a tack weld
};

class ProfileSim {
 public:
  explicit ProfileSim(const SimConfig& cfg) noexcept;

  /// Scanlines the scan will produce in all (travel steps x sensors).
  std::size_t scanlines() const noexcept { return steps_ * cfg_.sensors; }
  std::size_t max_points() const noexcept { return cfg_.points_per_profile; }

  /// Writes the next scanline into buf (at least max_points() entries); false at the end.
  bool next(Point* buf, Scanline* out) noexcept;

  /// Starts over with the same seed (the same scan again).
  void reset() noexcept;

  /// The true seam at travel position x on side +1 (y > 0, the one sensor's side) or -1.
  SimSeamTruth seam_truth(float x, int side) const noexcept;
  const SimConfig& config() const noexcept { return cfg_; }

 private:
  struct Hit {
    float t, y, z;
    SimLabel label;
  };
  struct Bead {
    float leg = 0, h = 0;                       // leg and convexity
    float cy = 0, cz = 0, r = 0, lim = 0;       // the arc (h != 0): centre, radius, chord offset
  };
  struct Droplet {
    float x, y, r;  // on the flange at |y| (the side's sign in sgn), radius r
    float sgn;
  };
  static constexpr std::uint32_t kMaxDroplets = 256;
  Bead bead_at(float x) const noexcept;
  bool in_tack(float x) const noexcept;
  Hit cast(float sy, float sz, float dy, float dz, const Bead& b, float x) const noexcept;
  bool near_toe(float y, float z, float leg) const noexcept;

  SimConfig cfg_;
  std::size_t steps_ = 0;
  std::size_t line_ = 0;
  Rng rng_;
  Droplet drops_[kMaxDroplets] = {};
  std::uint32_t ndrops_ = 0;
};

}  // namespace seamstream
