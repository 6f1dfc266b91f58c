// The k-d tree's build and searches, out of line. Inlined into a caller, nanoflann's index build draws
// GCC 12's false "potential null pointer dereference" from inside libstdc++'s vector resize, so this
// one file is built without -Wnull-dereference. Under the sanitizers it is built uninstrumented, as the
// independent peers are (lib/CMakeLists.txt): nanoflann is a third-party library, its searches were
// 60-90% of the registration tests' time there (4-7x their release time, 2026-12-25); what seamstream
// passes in and reads back stays checked (the callers' code, and knn's touch of the caller's arrays).
#include "kdtree.hpp"

namespace seamstream::host {

KdTree::KdTree(const std::vector<Point>& pts) : data_{&pts}, tree_(3, data_, nanoflann::KDTreeSingleIndexAdaptorParams(15)) {}

std::size_t KdTree::knn_search(const float q[3], std::size_t k, std::uint32_t* idx, float* d2) const {
  return tree_.knnSearch(q, k, idx, d2);
}

std::pair<std::uint32_t, float> KdTree::nearest(const float q[3]) const {
  std::uint32_t i = 0;
  float d2 = 0;
  tree_.knnSearch(q, 1, &i, &d2);
  return {i, d2};
}

std::size_t KdTree::radius(const float q[3], float r, std::vector<std::pair<std::uint32_t, float>>* out) const {
  out->clear();
  return tree_.radiusSearch(q, r * r, *out, nanoflann::SearchParams(32, 0.0f, false));
}

}  // namespace seamstream::host
