#pragma once
// Sphere fit to an apple's visible surface points: constrained RANSAC on minimal 4-point
// spheres, an algebraic (Kasa) fit on the consensus set, then a Ceres geometric refinement
// (robust loss, radius bounds and a weak radius prior) alternated with inlier re-selection.
//
// Why geometric: only the camera-facing cap is seen, so the centroid sits ~r/2 in front of
// the centre, and algebraic fits on a small cap are biased. The residual is each point's
// depth error along its own viewing ray (where depth noise acts), whitened by the depth
// noise at that point: the maximum-likelihood fit. The orthogonal distance |p - c| - r
// would bias the centre towards the camera by ~sigma^2 / r on a cap.
// The radius bounds hold exactly: a polish that would leave them ends on the bound, with the
// centre refitted there (status radius_out_of_bounds). The covariance is that of the Ceres
// problem at its solution (its information matrix, pseudo-inverted as ceres::Covariance
// would), scaled by the observed residual variance and by a design effect for spatially
// correlated depth noise (see sphere_fit.cpp).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/depth_noise.hpp"
#include "pomona/fit/sphere_checks.hpp"
#include "pomona/geometry.hpp"
#include "pomona/types.hpp"

namespace pomona::fit {

using pomona::Sphere;  // geometry.hpp

// What a residual measures. kAlongRay: the depth error along each point's viewing ray from the
// camera at the origin (the maximum-likelihood fit for one depth camera). kOrthogonal: the
// distance |p - c| - r, for clouds with no single viewpoint (merged views, LiDAR,
// photogrammetry), whose points carry noise in every direction and cover more than one cap.
enum class SphereResidual { kAlongRay, kOrthogonal };

struct SphereFitOptions {
  SphereResidual residual = SphereResidual::kAlongRay;
  // kOrthogonal: the points' noise, 1 sigma in metres (depth_noise is then not used; estimate
  // it from the cloud, as cloud3d/find_apples.hpp does).
  double point_noise_m = 0.002;
  double min_radius_m = 0.025;    // hard bounds on the radius
  double max_radius_m = 0.065;    // 130 mm: real fruit up to 120 mm is never at the bound
  double prior_radius_m = 0.037;  // weak prior that steadies small caps (0 sigma = off)
  double prior_sigma_m = 0.010;
  // Per-point depth noise sigma(z) (pomona/depth_noise.hpp; RealSense D415 by default, set it
  // from the sensor preset); residuals are whitened by it.
  DepthNoise depth_noise;
  double inlier_sigmas = 3.0;  // inlier when |residual| < this * sigma(z) + inlier_floor_m
  double inlier_floor_m = 0.001;
  double huber_sigmas = 1.5;  // robust loss scale, in sigmas
  int ransac_iterations = 80;
  int ransac_score_points = 120;  // RANSAC scores on a fixed subsample
  int max_solver_points = 250;    // Ceres sees at most this many inliers (evenly strided)
  int refine_rounds = 3;          // fit / re-select inliers rounds
  int min_points = 20;
  int max_solver_iterations = 25;
  // Sigma floor for error shared by all of a fruit's points (correlated stereo noise, depth
  // bias): this share of sigma(z) at the centre is added to every axis and to the radius.
  // Chosen so that 3 sigma covers >= 95 % of errors in bench_localize (docs/benchmarks.md).
  double common_error_fraction = 0.3;
  // Apples are not spheres: a Fuji-like apple's polar radius is about 0.85-1 times its
  // equatorial one (the simulator's `oblate` range), the stem along flattening_axis (camera
  // frame; up, the camera's -y, unless the arm says otherwise). A fruit flattened by f moves its surface inward by
  // f r (n.axis)^2 along the normal n, and the sphere its points give is off by the fit's
  // response to that change; flattening_rms (f's rms over the fruit, a fraction of the radius;
  // 0.087 for f uniform in [0, 0.15]) propagates it into the covariance (kAlongRay only: a
  // viewpoint-free cloud has no known up). The truth it measures against is the equatorial
  // radius, what a caliper reads. 0 = off.
  double flattening_rms = 0.087;
  Eigen::Vector3d flattening_axis = -Eigen::Vector3d::UnitY();
  // The covariance read from the data as well as from the noise model: the polished fit is
  // repeated, to first order (one Gauss-Newton step from its solution), with each of
  // jackknife_sectors angular sectors of its inliers about the centre left out (twice, the
  // second set turned by half a sector, so that no flank is always split), and with each of
  // three rings (inner, middle, outer thirds of the radius squared) left out. The variance of
  // each set's estimates (the delete-a-group jackknife) is what the noise model cannot show:
  // error shared by a patch of the fruit (correlated noise larger than the design effect's
  // tiles, mixed or missing depth along one side, canopy points on one flank, a flattened top).
  // Every diagonal entry of the covariance is at least the largest of the three sets' (ok fits
  // only). 0 = off; otherwise 3..24.
  int jackknife_sectors = 6;
  std::uint64_t seed = 1;  // RANSAC sampling (deterministic)
  bool IsValid(std::string* why) const;
};

// degenerate: the points cannot determine a sphere (rank-deficient: coplanar, collinear);
// inconsistent: no sphere of plausible radius fits the points and passes the image checks
// (typically the apple has no depth of its own: a stereo shadow, a leaf's surface only).
enum class SphereFitStatus { ok, too_few_points, degenerate, inconsistent, not_converged, radius_out_of_bounds };
std::string toString(SphereFitStatus s);
FruitStatus toFruitStatus(SphereFitStatus s);  // the same name

struct SphereFitResult {
  SphereFitStatus status = SphereFitStatus::too_few_points;
  std::string reason;  // why, when not ok
  Sphere sphere;
  Eigen::Vector3d center_sigma_m = Eigen::Vector3d::Zero();
  double radius_sigma_m = 0;
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();  // (cx, cy, cz, r), metres^2
  // The share of covariance a caller added for error of the model (localize.cpp's refits: the
  // spread between two readings); a refinement of this fit keeps it.
  Eigen::Matrix4d model_spread = Eigen::Matrix4d::Zero();
  // The share of covariance the fruit's unknown flattening adds (SphereFitOptions::
  // flattening_rms): an error every reading of the radius shares, the box's included.
  Eigen::Matrix4d shape_spread = Eigen::Matrix4d::Zero();
  // The jackknife's variance of (cx, cy, cz, r) (SphereFitOptions::jackknife_sectors), metres^2;
  // the covariance's diagonal is at least this. Zero when off or not ok.
  Eigen::Vector4d jackknife_variance = Eigen::Vector4d::Zero();
  // center_sigma_m and radius_sigma_m from the covariance's diagonal, after it changed.
  void setSigmasFromCovariance() {
    center_sigma_m = covariance.diagonal().head<3>().cwiseSqrt();
    radius_sigma_m = std::sqrt(covariance(3, 3));
  }
  double rms_residual_m = 0;                             // over inliers
  double robust_cost = 0;  // truncated quadratic (MSAC) cost over all points, in thresholds
  double inlier_ratio = 0;
  int n_points = 0, n_inliers = 0;
  std::vector<int> inliers;  // indices into the input points
  int solver_iterations = 0;
  // A hypothesis passed the image checks (RANSAC's or a seed): an inconsistent status then
  // means the refinement drifted out of what the checks admit, not that nothing fits.
  bool hypothesis_admitted = false;
  double design_effect = 1;  // covariance inflation for correlated noise
  // The check's outline term in the polish, when it had one: the box sides it held (bits as
  // SphereHypothesisCheck::outlineSides) and its weight against the points (a design effect).
  unsigned outline_sides = 0;
  double outline_weight = 0;
  // After refineSpheroid (fit/spheroid_fit.hpp): polar / equatorial radius of the fruit, whose
  // equatorial radius sphere.radius then is; 1 and 0 for a sphere.
  double polar_ratio = 1;
  double polar_ratio_sigma = 0;
};

// Kasa algebraic fit: least squares on |p|^2 = 2 c.p + (r^2 - |c|^2). Fails on < 4 points or
// coplanar/collinear points.
bool fitSphereAlgebraic(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& indices, Sphere* out);

// pixels (optional, same size as points) enable the design-effect estimate for correlated
// depth noise; without them the covariance assumes independent points. check (optional)
// vets every hypothesis. sample_from (optional) restricts RANSAC's samples to these indices
// (one depth window, say) while inliers are still chosen from all points. seeds (optional):
// hypotheses of the caller's (from the image) scored with RANSAC's own. A check's outline term
// (SphereHypothesisCheck::outlineResiduals) joins the refinement, weighted against the points
// by their noise's design effect. Throws pomona::Error
// when the options are not valid (SphereFitOptions::IsValid) or pixels and points differ in
// size; every outcome for valid input is a status with a reason.
SphereFitResult fitSphere(const std::vector<Eigen::Vector3d>& points, const SphereFitOptions& options = {},
                          const std::vector<Eigen::Vector2i>* pixels = nullptr,
                          const SphereHypothesisCheck* check = nullptr, const std::vector<int>* sample_from = nullptr,
                          const std::vector<Sphere>* seeds = nullptr);

// A fit the check refuses (status inconsistent) may be only too small for it: the depth of a
// fruit's middle reads its curvature, which a flattened fruit has tighter than its equator
// (LocalizeOptions::grow_to_admit_sigmas). The sphere is grown with its front kept (the
// camera-frame depth reads the front best; the camera at the origin), in steps of a quarter of
// its radius sigma, to at most max_sigmas of it and below max_radius_m; the first size the check
// admits becomes the fit (status ok), its move added to the covariance and to model_spread.
// False, fit untouched, when none is admitted, max_sigmas is 0 or the fit has no sigma. Throws
// pomona::Error unless max_sigmas is in 0..10 and max_radius_m positive.
bool growToAdmit(const SphereHypothesisCheck& check, double max_sigmas, double max_radius_m, SphereFitResult& fit);

// A fit the check refuses may instead be too large for it: a sphere grown into the canopy pressed
// against the fruit, whose overshoot of the fruit's outline an earlier, plainer check could not
// see (the band without depth at the outline hid it: localize.hpp's second pass). It is shrunk
// with its front kept, in steps of 2 % of its radius (not of its sigma: the growth is an error
// of the model, which the points' noise does not show), to no less than min_share of its radius
// nor min_radius_m; the first size the check admits, the largest, becomes the fit (status ok),
// its move added to the covariance and to model_spread as growToAdmit's. False, fit untouched,
// when none is admitted or the fit has no finite sphere. Throws pomona::Error unless min_share is
// in (0, 1) and min_radius_m positive.
bool shrinkToAdmit(const SphereHypothesisCheck& check, double min_share, double min_radius_m, SphereFitResult& fit);

}  // namespace pomona::fit
