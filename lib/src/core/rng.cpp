#include "seamstream/core/rng.hpp"

#include <cmath>

namespace seamstream {

double Rng::normal() noexcept {
  double u1 = uniform_d();
  if (u1 < 1e-300) u1 = 1e-300;
  const double u2 = uniform_d();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace seamstream
