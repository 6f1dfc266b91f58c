// A seam vertex: what the seam stage hands on (to the robot link's encoder, the correction stage, the C
// ABI). Plain data of its own header, so the wire formats (proto/out/) and the robot's decoder depend on
// no seam algorithm.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream::seam {

/// Event bits of a seam vertex.
enum SeamEvent : std::uint8_t {
  kSeamStart = 1u << 0,
  kSeamEnd = 1u << 1,
  kSeamTack = 1u << 2,
  kSeamGap = 1u << 3,
  kSeamLost = 1u << 4,  ///< no geometry in this vertex: tracking was lost here
};

/// Names of the events set in `events`, joined by '+' into buf (at most n bytes, NUL-terminated).
const char* seam_event_names(std::uint8_t events, char* buf, std::size_t n) noexcept;

/// One seam vertex, in the scan's (x, y, z) millimetres.
struct SeamVertex {
  std::int8_t side = 0;             ///< as Joint::side
  std::uint8_t events = 0;
  std::uint16_t joints = 0;         ///< joints the vertex was fitted on (after outliers)
  double travel_mm = 0;             ///< the vertex's travel position
  std::uint64_t timestamp_ns = 0;   ///< the scanline nearest the vertex
  float root[3] = {0, 0, 0};
  float toe_flange[3] = {0, 0, 0};
  float toe_web[3] = {0, 0, 0};
  float dir[3] = {0, 0, 0};         ///< torch direction: the plates' normals' bisector, into the air
  float tangent[3] = {0, 0, 0};     ///< travel tangent of the root line
  float leg_flange_mm = 0, leg_web_mm = 0, convexity_mm = 0;
  float root_gap_mm = 0;            ///< NaN under a bead
  float quality = 0;                ///< mean quality of the joints used, times the share kept
};

}  // namespace seamstream::seam
