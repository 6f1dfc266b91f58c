// The seam vertex between the C ABI (ss_seam_vertex) and the core (seam::SeamVertex): the one place
// their fields are copied, for the seam stage, ss_send_seam and the robot-side receiver.
#pragma once

#include <cstring>

#include "seamstream/seam/vertex.hpp"
#include "seamstream/seamstream_seam.h"

namespace seamstream::cabi {

inline ss_seam_vertex to_c(const seam::SeamVertex& v) noexcept {
  ss_seam_vertex o;
  o.side = v.side;
  o.events = v.events;
  o.joints = v.joints;
  o.travel_mm = v.travel_mm;
  o.timestamp_ns = v.timestamp_ns;
  std::memcpy(o.root, v.root, sizeof o.root);
  std::memcpy(o.toe_flange, v.toe_flange, sizeof o.toe_flange);
  std::memcpy(o.toe_web, v.toe_web, sizeof o.toe_web);
  std::memcpy(o.dir, v.dir, sizeof o.dir);
  std::memcpy(o.tangent, v.tangent, sizeof o.tangent);
  o.leg_flange_mm = v.leg_flange_mm;
  o.leg_web_mm = v.leg_web_mm;
  o.convexity_mm = v.convexity_mm;
  o.root_gap_mm = v.root_gap_mm;
  o.quality = v.quality;
  return o;
}

inline seam::SeamVertex from_c(const ss_seam_vertex& v) noexcept {
  seam::SeamVertex x;
  x.side = v.side;
  x.events = v.events;
  x.joints = v.joints;
  x.travel_mm = v.travel_mm;
  x.timestamp_ns = v.timestamp_ns;
  std::memcpy(x.root, v.root, sizeof x.root);
  std::memcpy(x.toe_flange, v.toe_flange, sizeof x.toe_flange);
  std::memcpy(x.toe_web, v.toe_web, sizeof x.toe_web);
  std::memcpy(x.dir, v.dir, sizeof x.dir);
  std::memcpy(x.tangent, v.tangent, sizeof x.tangent);
  x.leg_flange_mm = v.leg_flange_mm;
  x.leg_web_mm = v.leg_web_mm;
  x.convexity_mm = v.convexity_mm;
  x.root_gap_mm = v.root_gap_mm;
  x.quality = v.quality;
  return x;
}

}  // namespace seamstream::cabi
