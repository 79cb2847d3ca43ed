#pragma once
// An apple is not a sphere. Fuji fruit are 0.85-1 times as tall as wide (issue 12), and a
// caliper gives the largest equatorial diameter. A sphere fitted to an oblate fruit's visible
// cap takes a radius between its equatorial radius a and its meridian's curvature radius
// c^2 / a, so the diameter reads short and the centre sits in front of the true one (our
// simulator's oblate fruit: diameter bias -2.3 mm, 3-sigma coverage 71-79 %).
//
// refineSpheroid takes an ok sphere fit on to a spheroid of revolution about a known axis (the
// fruit's stem-calyx axis: up, when the camera is level): centre, equatorial radius a and polar
// ratio rho = polar / equatorial radius, fitted by Ceres' TinySolver to the same depth residual
// along each point's viewing ray, whitened by the same depth noise and Huber loss as the sphere
// (in coordinates stretched by 1 / rho along the axis the spheroid is a sphere of radius a, and
// a point's ray keeps its depth parameter there), with the sphere fit's box outline term. A weak prior holds rho near 1 where the cap
// cannot tell (a small or far fruit); the sphere fit's radius prior holds on a. The centre and
// radius sigmas are the (c, a) block of the five-parameter covariance, so they carry what the
// shape's freedom costs.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pomona/fit/sphere_checks.hpp"
#include "pomona/fit/sphere_fit.hpp"

namespace pomona::fit {

struct SpheroidFitOptions {
  bool enabled = false;  // opt-in: see docs/benchmarks.md, "Oblate fruit"
  // The fruit's stem-calyx axis in the camera (optical) frame, unit: the camera's up (-y) when
  // it is level. An arm that knows its camera's pose can give the base frame's up instead.
  Eigen::Vector3d axis_camera = -Eigen::Vector3d::UnitY();
  double prior_polar_ratio = 1.0;  // a sphere unless the points say otherwise
  double prior_sigma = 0.1;        // apples: height / width about 0.75-1.1 across varieties
  double min_polar_ratio = 0.6;    // a refinement outside these keeps the sphere
  double max_polar_ratio = 1.4;
  // The sphere stays unless the fitted ratio differs from the prior's by this many of its
  // sigmas: the simpler model, whose centre and radius vary less, where the cap cannot tell.
  double min_evidence_sigmas = 3.0;
  bool IsValid(std::string* why) const;
};

// The sphere fit `sphere` (status ok, kAlongRay residuals, on these points) refined
// to a spheroid: sphere.center and sphere.radius become the spheroid's centre and equatorial
// radius, polar_ratio its shape, the covariance its (c, a) block, and the inliers those of the
// spheroid. The sphere fit comes back unchanged (polar_ratio 1) where the points do not show a
// spheroid (the ratio within min_evidence_sigmas of the prior's, or the cap hidden on one side
// of the equator) or the refinement cannot be trusted (not finite, the shape or radius outside
// its bounds, too few points agree).
// pixels (optional, one per point): the design effect of correlated noise is measured on the
// spheroid's own residuals (else the sphere fit's is used). check (optional): the image checks
// the sphere fit ran, whose outline term (on the sides the fit recorded) joins the refinement.
// Throws pomona::Error on invalid options, pixels and points of different sizes or inlier
// indices that are not the points'.
SphereFitResult refineSpheroid(const std::vector<Eigen::Vector3d>& points, const SphereFitResult& sphere,
                               const SphereFitOptions& fit_options, const SpheroidFitOptions& options = {},
                               const std::vector<Eigen::Vector2i>* pixels = nullptr,
                               const SphereHypothesisCheck* check = nullptr);

}  // namespace pomona::fit
