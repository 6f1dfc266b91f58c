// Inspection of paper 003's pipeline (issue #13), host side: a scan against the nominal T-profile.
// The nominal is the T-profile's cross-section (the simulator's geometry: flange, web, two fillet
// beads), extruded along x; a scan registered onto it (host/registration.hpp) gets a signed
// deviation a point and the plate's dimensions measured from planes fitted to its own points.
// docs/inspection.md gives the definitions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "seamstream/core/types.hpp"

namespace seamstream::inspect {

/// The nominal plate, millimetres, in its own frame: flange top at z = 0, the web standing on it
/// centred on y = 0, the length along x from 0. The same quantities as SimConfig's.
struct TProfile {
  double length = 500, flange_width = 200, flange_thickness = 12, web_height = 80, web_thickness = 10;
  double weld_leg = 6, convexity = 1;  ///< both beads; leg 0: an open joint, no bead
};

/// "KEY=VALUE,..." with KEYs length, flange_width, flange_thickness, web_height, web_thickness,
/// weld_leg, convexity (millimetres); false with *err naming the bad part.
bool parse_tprofile(const std::string& spec, TProfile* t, std::string* err);

/// The signed distance of the cross-section point (y, z) from the nominal surface: + outside the
/// steel (too much material where the point is), - inside (too little), millimetres.
double signed_distance(const TProfile& t, double y, double z);

/// The nominal surface a scanner above the plate sees (flange top and edges, web faces and top,
/// beads) as points `spacing` apart, over x in [x0, x1].
std::vector<Point> nominal_cloud(const TProfile& t, double spacing, double x0, double x1);

/// One measured dimension. `measured` only when `ok`; `why` says what the scan lacked otherwise.
struct Dimension {
  std::string name;
  double nominal = 0, measured = 0;
  bool ok = false;
  std::size_t points = 0;  ///< the points the measurement rests on
  bool lower_bound = false; ///< the scan sees only part of it: the true size is at least `measured`
  std::string why;
};

struct Deviations {
  std::size_t points = 0;
  double mean = 0, rms = 0, p95_abs = 0, max_abs = 0;
  double within_0_3 = 0;       ///< share of points within +-0.3 mm (paper 003's tolerance)
  std::size_t beyond_1 = 0;    ///< points more than 1 mm off: stray returns, spatter, real defects
  double rms_within_1 = 0;     ///< the RMS of the rest: the surface's own deviation
};

/// The summary of deviations (NaN entries left out).
Deviations summarise(const std::vector<float>& dev);

/// Each point's signed deviation (in `dev`, one a point; NaN for a non-finite point) and their summary.
Deviations deviations(const std::vector<Point>& registered, const TProfile& t, std::vector<float>* dev);

/// Dimensions from planes fitted to the registered scan's own points, each plate face taken where
/// it lies within 2 mm of its nominal place and 2 mm clear of edges and beads: web height (flange
/// top plane to the web's top, near the web) and thickness (between its two face planes), flange
/// width (between its edge planes) and thickness (its top plane to the lowest points seen on its
/// edges: a lower bound, as a scanner above sees an edge face only as far down as its fan reaches), web
/// perpendicularity (each face plane's angle to the flange plane, in degrees off 90).
std::vector<Dimension> dimensions(const std::vector<Point>& registered, const TProfile& t);

}  // namespace seamstream::inspect
