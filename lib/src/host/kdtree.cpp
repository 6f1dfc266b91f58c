// The k-d tree's constructor, out of line: inlined into a caller, nanoflann's index build draws
// GCC 12's false "potential null pointer dereference" from inside libstdc++'s vector resize, so
// this one file is built without -Wnull-dereference (lib/CMakeLists.txt).
#include "kdtree.hpp"

namespace seamstream::host {

KdTree::KdTree(const std::vector<Point>& pts) : data_{&pts}, tree_(3, data_, nanoflann::KDTreeSingleIndexAdaptorParams(15)) {}

}  // namespace seamstream::host
