// The k-d tree every whole-cloud algorithm of host/ searches with: nanoflann's (libnanoflann-dev),
// exact, over a vector of Points. Private to lib/src/host. Its build and searches are out of line, in
// kdtree.cpp, which the sanitizer build compiles uninstrumented (lib/CMakeLists.txt).
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <nanoflann.hpp>

#include "seamstream/core/types.hpp"

namespace seamstream::host {

class KdTree {
 public:
  /// Indexes `pts` (kept by reference: it must outlive the tree and not change).
  explicit KdTree(const std::vector<Point>& pts);
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  /// The k nearest points to q (the point itself when q is one of them), nearest first: their
  /// indices and squared distances; returns how many (fewer than k in a small cloud). idx and d2 hold k.
  std::size_t knn(const float q[3], std::size_t k, std::uint32_t* idx, float* d2) const {
    if (k == 0) return 0;
    idx[k - 1] = 0;  // the caller's arrays hold k: checked here, in the caller's (instrumented) code
    d2[k - 1] = 0;
    return knn_search(q, k, idx, d2);
  }
  std::size_t knn(const Point& p, std::size_t k, std::uint32_t* idx, float* d2) const {
    const float q[3] = {p.x_mm, p.y_mm, p.z_mm};
    return knn(q, k, idx, d2);
  }
  /// The nearest point's index and squared distance.
  std::pair<std::uint32_t, float> nearest(const float q[3]) const;
  /// Every point within r of q (unsorted), as (index, squared distance).
  std::size_t radius(const float q[3], float r, std::vector<std::pair<std::uint32_t, float>>* out) const;
  std::size_t size() const { return data_.pts->size(); }

 private:
  struct Data {
    const std::vector<Point>* pts;
    std::size_t kdtree_get_point_count() const { return pts->size(); }
    float kdtree_get_pt(std::size_t i, std::size_t d) const {
      return coord((*pts)[i], static_cast<unsigned>(d));
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  std::size_t knn_search(const float q[3], std::size_t k, std::uint32_t* idx, float* d2) const;
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Data>, Data, 3, std::uint32_t>;
  Data data_;
  Tree tree_;
};


}  // namespace seamstream::host
