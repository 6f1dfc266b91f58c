// Registration of paper 003's pipeline (issue #13), host side: ISS keypoints, FPFH descriptors,
// SAC-IA coarse alignment and ICP fine alignment (point to point, point to plane), aligning a scan
// to the nominal model of the plate or to another scan. Whole clouds in memory, Eigen for the
// algebra, nanoflann's k-d tree for the searches. docs/registration.md gives the definitions,
// where they follow PCL 1.13 and where they depart from it, and why.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "seamstream/core/types.hpp"

namespace seamstream::reg {

using Transform = Eigen::Matrix4d;  ///< rigid: [R t; 0 1], applied as R p + t

/// The cloud's resolution: the median distance from a point to its nearest other point, over up
/// to 2,000 points spread through the cloud. 0 for fewer than two points.
double resolution(const std::vector<Point>& pts);

/// Unoriented normals by principal components of each point's k nearest (itself included):
/// the eigenvector of the smallest eigenvalue; `curvature` (if not null) gets
/// lambda_min / (lambda sum), PCL's surface variation. The sign is arbitrary; nothing here uses it.
std::vector<Eigen::Vector3f> normals(const std::vector<Point>& pts, unsigned k, std::vector<float>* curvature = nullptr);

/// Intrinsic shape signatures (Zhong 2009, paper 003 Eq. 1-3): the density-weighted scatter of
/// each point's neighbours within `salient_radius`, eigenvalues l1 >= l2 >= l3; a point is a
/// candidate when l2/l1 < gamma21 and l3/l2 < gamma32 with at least `min_neighbors` neighbours
/// and l3/l1 > min_l3 (ours: a neighbourhood flat to within that, a plane and its noise, has no
/// third direction to be salient in), and a keypoint when its l3 is the largest within
/// `nonmax_radius`. Indices into pts.
struct IssParams {
  double salient_radius = 0, nonmax_radius = 0;
  double gamma21 = 0.975, gamma32 = 0.975, min_l3 = 1e-3;
  unsigned min_neighbors = 5;
};
std::vector<std::uint32_t> iss_keypoints(const std::vector<Point>& pts, const IssParams& p);

/// The pair features of two oriented points (PCL's computePairFeatures, Rusu 2009), made
/// independent of the normals' signs: the source of the pair is the point whose normal is the more
/// parallel to the line joining them (PCL's rule); its normal u is turned so that u.d >= 0 (d the unit
/// vector to the other point), the other normal so that it agrees with u. f[0] = theta in
/// [-pi/2, pi/2], f[1] = alpha in [-1, 1], f[2] = phi in [0, 1], f[3] = the distance.
void pair_features(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1, const Eigen::Vector3f& p2, const Eigen::Vector3f& n2,
                   float f[4]);

/// Fast point feature histograms (paper 003 Eq. 4; PCL's FPFHEstimation): 3 x 11 bins of the pair
/// features, each sub-histogram summing to 100 in the SPFH and in the distance-weighted sum of the
/// neighbours' SPFH. `at` says which points get a descriptor (every point's SPFH within `radius`
/// of them is computed). A point with no neighbour gets all zeros.
using Fpfh = std::array<float, 33>;
std::vector<Fpfh> fpfh(const std::vector<Point>& pts, const std::vector<Eigen::Vector3f>& normals, double radius,
                       const std::vector<std::uint32_t>& at);

/// The rigid transform taking src[i] onto dst[i] in least squares (Umeyama 1991 without scale;
/// paper 003 Eq. 15-20 solve the same problem by quaternions). Needs n >= 3 points not on a line.
Transform rigid_fit(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst);

/// The paper's Eq. 5 penalty of a residual l with threshold m (Huber): l^2 / 2 inside, m (2|l| - m) / 2 beyond.
inline double huber(double l, double m) { return l < m ? 0.5 * l * l : 0.5 * m * (2.0 * l - m); }

struct IcpParams {
  unsigned max_iterations = 100;
  double max_distance = 1.0;            ///< correspondences farther apart than this are not used
  double rotation_epsilon = 1e-9;       ///< stop when an iteration turns less than this (radians) ...
  double translation_epsilon = 1e-9;    ///< ... and moves less than this (the clouds' unit)
  bool point_to_plane = false;          ///< minimise the distance to the target's tangent planes
};
struct IcpResult {
  Transform transform = Transform::Identity();
  unsigned iterations = 0;
  bool converged = false;               ///< the last step was below both epsilons
  std::size_t correspondences = 0;      ///< at the final transform, within max_distance
  double fitness = 0;                   ///< correspondences / source points
  double rmse = 0;                      ///< over the correspondences
  /// Point to plane: directions the target's planes do not determine (an extruded profile slides
  /// along its length), left where the guess put them; a bit each: rotation x y z, translation x y z.
  unsigned unconstrained = 0;
  /// Point to plane: the information of the least-fixed direction over the best-fixed one's
  /// (1: every direction alike; below 1e-4 a direction counts as unconstrained).
  double weakest = 0;
  /// ... and that direction's translation part, when translation is most of it (else zero): the
  /// axis an extrusion slides along.
  Eigen::Vector3d weak_axis = Eigen::Vector3d::Zero();
};
/// ICP from `guess`; `target_normals` are needed for point to plane (one a target point).
IcpResult icp(const std::vector<Point>& src, const std::vector<Point>& tgt, const Transform& guess, const IcpParams& p,
              const std::vector<Eigen::Vector3f>* target_normals = nullptr);

/// Sample consensus initial alignment (Rusu 2009; paper 003, 2.2.1 (3)): `samples` source
/// keypoints at least min_sample_distance apart, each matched to one of its k most similar target
/// descriptors at random, a rigid fit of those pairs, scored by the Huber error (threshold
/// max_correspondence_distance) of the scoring points' distances to the target. The best
/// `keep` hypotheses that differ by more than 10 degrees or 5 x the threshold are returned, best first.
struct SacIaParams {
  double min_sample_distance = 0;
  double max_correspondence_distance = 0;
  unsigned samples = 3, k_correspondences = 10, max_iterations = 1000, keep = 8;
  std::uint64_t seed = 1;
  /// Stop scoring a hypothesis once its error cannot beat the one it would replace (the result is the
  /// same to the bit; false scores every one to the end, the reference a test compares with).
  bool prune = true;
};
struct Hypothesis {
  Transform transform = Transform::Identity();
  double error = 0;  ///< mean Huber error over the scoring points
};
std::vector<Hypothesis> sac_ia(const std::vector<Point>& src, const std::vector<std::uint32_t>& src_keypoints,
                               const std::vector<Fpfh>& src_features, const std::vector<Point>& tgt,
                               const std::vector<Fpfh>& tgt_features, const std::vector<Point>& scoring,
                               const SacIaParams& p);

enum class Method { kIcp, kPointToPlane, kSacIaIcp };

struct RegisterOptions {
  Method method = Method::kSacIaIcp;
  double coarse_leaf = 0;      ///< voxel side of the coarse stage (0: from the data, see docs/registration.md)
  double fine_leaf = -1;       ///< voxel side the source is thinned to for ICP (0: every point; < 0: from the data)
  double max_distance = 0;     ///< ICP's correspondence distance (0: from the data)
  unsigned max_iterations = 100;
  std::uint64_t seed = 1;
  /// Rigid motions that map TARGET onto itself (a symmetric nominal: a T-profile turned half
  /// round about its vertical axis). Every one fits as well as the pose found, so of the pose and
  /// its images the one with the smallest rotation is taken, and `ambiguous` says so.
  std::vector<Transform> symmetries;
};
struct RegisterResult {
  Transform transform = Transform::Identity();
  IcpResult fine;
  double resolution = 0, coarse_leaf = 0, fine_leaf = 0, feature_radius = 0;
  double fine_distance = 0;    ///< ICP's correspondence distance in its last pass
  std::size_t source_points = 0, target_points = 0, coarse_source = 0, coarse_target = 0;
  std::size_t keypoints = 0;   ///< ISS keypoints of the coarse source
  unsigned hypotheses = 0;     ///< distinct coarse poses probed at full resolution
  bool ambiguous = false;      ///< another pose fitted as well (a symmetric part): the smaller rotation won
  double coarse_error = 0;     ///< the winning hypothesis' Huber error before refinement
  /// Along an axis the shapes hardly fix (weakest below 1e-3), SOURCE is slid so that its extent
  /// matches TARGET's when the two spans agree within 2% (a scan of the same stretch); otherwise
  /// the position along it stays where ICP left it and `slid` is false.
  bool weak = false, slid = false;
  double span_source = 0, span_target = 0;
  /// The fine ICP's own fixed point before that slide, and its RMSE (the same as `transform` and
  /// `fine.rmse` when not slid): what a plain ICP, PCL's, ends at from the same start.
  Transform unslid = Transform::Identity();
  double unslid_rmse = 0;
  double seconds_coarse = 0, seconds_fine = 0;
};
/// The transform taking `src` onto `tgt` by `o.method`; NaN points are ignored. False with *err
/// when a cloud cannot determine a rigid transform (fewer than 10 finite points, all on a line).
bool register_clouds(const std::vector<Point>& src, const std::vector<Point>& tgt, const RegisterOptions& o,
                     RegisterResult* r, std::string* err);

/// Each point's distance to the nearest point of `to` (NaN for a non-finite point).
std::vector<float> distances(const std::vector<Point>& pts, const std::vector<Point>& to);

/// R p + t.
Point apply(const Transform& t, const Point& p);
/// The rotation angle of t in degrees and the length of its translation.
double rotation_deg(const Transform& t);

}  // namespace seamstream::reg
