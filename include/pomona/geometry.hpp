#pragma once
// Geometry every stage shares, at the bottom of the include graph: the sphere an apple is
// modelled as, its exact image box, rotation vectors (axis x angle), and OpenCV's lens
// distortion (lens_distortion.hpp, below types.hpp because Intrinsics::project uses it).
#include <Eigen/Core>

#include "pomona/lens_distortion.hpp"
#include "pomona/types.hpp"

namespace pomona {

struct Sphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // metres, in the frame of the points
  double radius = 0;                                 // metres
};

// Exact bounding box of a sphere's perspective image (pinhole, distortion ignored): from the
// lines through the camera centre tangent to the sphere's projections on the xz and yz
// planes. Off-axis the image is an ellipse stretched radially (by ~1/cos of the view angle,
// 27 % at 38 degrees), so f r / d alone would be too small. Empty box when the camera is
// inside the sphere or it is behind the camera.
Box projectedBox(const Intrinsics& K, const Sphere& sphere);

// The sphere of the given radius whose front along its centre's ray (centre - radius * ray) is
// s's: the centre moves along that ray by the change. A radius read by other means than the
// depth (the box's angular size, the frame's size prior) keeps the front where the depth read
// it; the depth's own sphere comes back with the depth's radius.
Sphere withFrontKept(const Sphere& s, double radius);

// Half-extents along the camera's x and y of a spheroid of revolution (equatorial radius a,
// polar radius rho a about the unit axis u, camera frame): its support along each,
// sqrt(a^2 (1 - u_k^2) + (rho a)^2 u_k^2). The spheroid's image box is about that of the sphere
// of the first radius across x and of the second across y (fit/spheroid_fit.hpp).
Eigen::Vector2d spheroidHalfExtentsXY(double a, double rho, const Eigen::Vector3d& u);

// Rotation vector (axis times angle, radians) of R; and its inverse, the rotation by |r|
// radians about r (identity for r = 0).
Eigen::Vector3d rotationVector(const Eigen::Matrix3d& R);
Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& r);

}  // namespace pomona
