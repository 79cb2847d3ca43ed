#pragma once
// OpenCV's lens distortion, the one implementation: Intrinsics::project and ray (types.cpp)
// and the Ceres reprojection cost of hand-eye calibration (on Jets) use it.
#include <array>

namespace pomona {

// OpenCV's radial-tangential model (k1 k2 p1 p2 k3) on normalised image coordinates (x, y) =
// (X/Z, Y/Z): the distorted coordinates (xd, yd).
template <typename T>
void distortNormalized(const std::array<double, 5>& d, const T& x, const T& y, T* xd, T* yd) {
  const T r2 = x * x + y * y;
  const T radial = T(1) + T(d[0]) * r2 + T(d[1]) * r2 * r2 + T(d[4]) * r2 * r2 * r2;
  *xd = x * radial + T(2 * d[2]) * x * y + T(d[3]) * (r2 + T(2) * x * x);
  *yd = y * radial + T(d[2]) * (r2 + T(2) * y * y) + T(2 * d[3]) * x * y;
}

}  // namespace pomona
