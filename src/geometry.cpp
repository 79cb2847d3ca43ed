#include "pomona/geometry.hpp"

#include <cmath>

#include <Eigen/Geometry>

namespace pomona {

Eigen::Vector2d spheroidHalfExtentsXY(double a, double rho, const Eigen::Vector3d& u) {
  const double a2 = a * a, c2 = rho * rho * a2;
  return {std::sqrt(a2 * (1 - u.x() * u.x()) + c2 * u.x() * u.x()),
          std::sqrt(a2 * (1 - u.y() * u.y()) + c2 * u.y() * u.y())};
}

Sphere withFrontKept(const Sphere& s, double radius) {
  return {s.center + (radius - s.radius) * s.center.normalized(), radius};
}

Box projectedBox(const Intrinsics& K, const Sphere& s) {
  // Tangent directions in one plane: the sphere projects to a disc of radius r centred at
  // (a, z); the tangent lines through the origin make angles atan2(a, z) -/+ asin(r / |(a, z)|).
  auto extent = [&](double a, double z, double* lo, double* hi) {
    const double n = std::hypot(a, z);
    if (!(n > s.radius) || z <= 0) return false;
    const double mid = std::atan2(a, z), half = std::asin(s.radius / n);
    if (mid - half <= -M_PI / 2 || mid + half >= M_PI / 2) return false;  // reaches behind the image plane
    *lo = std::tan(mid - half), *hi = std::tan(mid + half);
    return true;
  };
  double x0, x1, y0, y1;
  if (!extent(s.center.x(), s.center.z(), &x0, &x1) || !extent(s.center.y(), s.center.z(), &y0, &y1)) return {};
  return {K.fx * x0 + K.cx, K.fy * y0 + K.cy, K.fx * x1 + K.cx, K.fy * y1 + K.cy};
}

Eigen::Vector3d rotationVector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& r) {
  return r.norm() < 1e-15 ? Eigen::Matrix3d::Identity()
                          : Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
}

}  // namespace pomona
