// The T-joint in one profile: plate lines, joint root, weld toes, legs, convexity, quality.
//
// A profile is one scanline: its points lie in (or near) a plane across the travel axis, the
// profile plane, with coordinates (u, v) = the two cross axes in order (y, z when travel is x).
// The flange is the plate whose outward normal is near `up`; a web face is a plate line at right
// angles to it, standing above it. Per profile:
//
//   1. the flange line: RANSAC over point pairs within the angle gate of horizontal, scored by the
//      length its inliers cover, then their number (on a strided subset), refined by total least
//      squares;
//   2. up to two web faces: the same among the points above the flange, within the gate of vertical
//      (the second parallel to the first and at least 1 mm from it: the web's other face, when a
//      profile sees both fillets);
//   3. per face: its air side (the side with the flange and bead points near the root), the root
//      (the two lines' intersection: also under a bead, and across a root gap), both lines refitted
//      on their inliers within window_mm of the root, twice;
//   4. the bead: the points above both plates near the root. A weld toe is where the bead leaves a
//      plate line (the outermost bead point and the first plate point beyond it, halfway); the legs
//      are root to toe; the convexity the bead's largest distance outside (+) or inside (-) the toe
//      chord; a joint without a bead is open, and its root gap is the web face's lowest point above
//      the flange.
//
// Bounded work: 3 x hypotheses x min(n, 256) + about 12 n point visits a profile, no allocation
// (the profile's coordinates live in the arena laid out by layout()).
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::seam {

struct JointConfig {
  std::uint8_t travel_axis = 0;       ///< 0 x, 1 y, 2 z: the other two, in order, are (u, v)
  float up_u = 0.0f, up_v = 1.0f;     ///< the flange's outward normal, roughly (normalised at configure())
  float band_mm = 0.25f;              ///< inlier band of a plate line in the first pass
  float window_mm = 20.0f;            ///< the plate lines are refitted within this distance of the root
  float max_leg_mm = 20.0f;           ///< no bead is looked for farther from the root than this
  float angle_gate_deg = 25.0f;       ///< each plate within this of its expected direction
  std::uint32_t hypotheses = 48;      ///< RANSAC pairs drawn per line
  std::uint32_t min_plate_points = 12;
  std::uint64_t seed = 1;
};

/// Why a joint's quality is below 1 (bits of Joint::reasons).
enum Reason : std::uint32_t {
  kReasonFewPoints = 1u << 0,  ///< a plate line near the root had fewer than min_plate_points
  kReasonResidual = 1u << 1,   ///< the plate residuals are well above a profiler's noise (> 0.15 mm rms)
  kReasonAngle = 1u << 2,      ///< the plates are more than 10 degrees off a right angle
  kReasonOcclusion = 1u << 3,  ///< the bead has holes (shadowed, dropouts)
  kReasonNoBead = 1u << 4,     ///< an open joint: no bead, the toes are at the root
};

/// One side of a T-joint in one profile. Coordinates in the profile plane (u, v), millimetres.
struct Joint {
  std::int8_t side = 0;            ///< +1: the web face's air side faces +u; -1: -u
  float root[2] = {0, 0};          ///< web face line x flange line
  float toe_flange[2] = {0, 0};    ///< on the flange line
  float toe_web[2] = {0, 0};       ///< on the web face line
  float n_flange[2] = {0, 0};      ///< unit normals, into the air
  float n_web[2] = {0, 0};
  float leg_flange_mm = 0, leg_web_mm = 0;
  float convexity_mm = 0;          ///< + outside the toe chord, - inside (concave)
  float root_gap_mm = 0;           ///< open joint: the gap under the web; NaN when a bead hides it
  float noise_mm = 0;              ///< rms residual of the two plate fits near the root
  float travel_mm = 0;             ///< mean travel coordinate of the profile's points
  float quality = 0;               ///< 0..1, 1 when no reason is set
  std::uint32_t reasons = 0;
  float bead_cover = 0;             ///< share of the toe chord the bead's points cover (0..1)
  std::uint32_t flange_points = 0, web_points = 0, bead_points = 0;
};

class JointExtractor {
 public:
  static constexpr int kMaxJoints = 2;

  /// Lays out the coordinates of up to max_points points a profile.
  void layout(ArenaLayout& a, std::uint32_t max_points) noexcept;
  /// Takes the configuration; kBadArgument when a value is out of range (then nothing changes).
  [[nodiscard]] Status configure(const JointConfig& c) noexcept;
  const JointConfig& config() const noexcept { return cfg_; }

  /// The joints of one profile into out[]; returns how many (0 when the profile shows no T-joint).
  /// Points past max_points are not looked at (counted in truncated()).
  int extract(const Point* pts, std::size_t n, Joint out[kMaxJoints]) noexcept;

  std::uint64_t truncated() const noexcept { return truncated_; }

 private:
  struct Line {
    float nu, nv, d;  // nu u + nv v = d, (nu, nv) unit
    std::uint32_t inliers;
  };
  struct Bin;
  // Inlined on every target: called a point in every pass, and -Os (the firmware's) would call them.
  [[gnu::always_inline]] float dist(const Line& l, std::uint32_t i) const noexcept { return line_dist(l, u_[i], v_[i]); }
  [[gnu::always_inline]] static float line_dist(const Line& l, float u, float v) noexcept {
    return l.nu * u + l.nv * v - l.d;
  }
  Line ransac(bool horizontal, std::uint32_t k, const Line* par, bool count_inliers) noexcept;
  std::uint32_t count(const Line& l, float band, std::uint32_t k, std::uint32_t stride) const noexcept;
  std::uint64_t score(const Line& l, std::uint32_t n, std::uint64_t beat) const noexcept;
  struct Sums;
  bool refit(Line& l, float band, float* rss, std::uint32_t* k) const noexcept;
  static bool solve(Line& l, const Sums& s, float* rss) noexcept;
  bool joint_of(Line f, Line w, Joint& j) noexcept;
  // joint_of's steps, over the corner it works on.
  struct Corner {
    Line f, w;                  // the flange and the web
    float root[2];
    float tf[2], tw[2];         // along each plate from the root, into the air side
    float sgn;                  // which side of the flange is the air
    float rss_f, rss_w;         // the last refit's residuals and points
    std::uint32_t kf, kw;
    float sigma, tau;           // the noise, and the band it gives
    float r0[2];                // the root gather_near() was around
    float inner_mm;             // its inner list's radius (0: no list)
    std::uint32_t n_inner;
  };
  std::uint32_t gather_near(Corner& c, std::uint32_t side[2]) noexcept;
  bool load(const Point* pts, std::size_t n, float* travel_mm) noexcept;
  template <unsigned Ta, unsigned Ua, unsigned Va>
  double load_axes(const Point* pts, std::size_t n) noexcept;
  int find_faces(Line* flange, Line faces[2]) noexcept;
  void rate(Joint& j, float travel_mm) const noexcept;
  bool orient(Corner& c, std::uint32_t pos, std::uint32_t neg) const noexcept;
  bool refit_corner(Corner& c, float lo_f, float lo_w, float band) const noexcept;
  void update_noise(Corner& c) const noexcept;
  std::uint32_t toes(const Corner& c, float toe_at[2], bool found[2]) noexcept;
  float toe_of(const Corner& c, const Bin* bins, bool flange, std::uint32_t nb, bool* found) const noexcept;
  float toe_end(const Corner& c, const float* t, const Line& own, float last_bead, float next,
                std::uint32_t nb) const noexcept;
  void describe_bead(const Corner& c, float toe_a, float toe_b, std::uint32_t n_off, Joint& j) const noexcept;
  void describe_gap(const Corner& c, Joint& j) const noexcept;

  float* u_ = nullptr;
  float* v_ = nullptr;
  float* lu_ = nullptr;  // the points near a root (joint_of)
  float* lv_ = nullptr;
  std::uint32_t* idx_ = nullptr;  // candidate points of the line being searched
  Bin* bins_ = nullptr;
  std::uint32_t cap_ = 0, m_ = 0;
  JointConfig cfg_{};
  float cu_ = 0.0f, cv_ = 1.0f;  // the up direction, unit
  float tan_gate_ = 0.466f;
  Rng rng_{1};
  std::uint64_t truncated_ = 0;
};

}  // namespace seamstream::seam
