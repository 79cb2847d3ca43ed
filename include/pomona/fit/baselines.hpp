#pragma once
// The papers' localisation methods, implemented faithfully so benchmarks compare like with
// like on the same inputs.
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::fit {

struct BaselineResult {
  bool ok = false;
  std::string reason;
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

// Paper s000 (Hu et al. 2023, eq. 7-8): z0 = mean depth of the box-centre pixel and its
// 4 neighbours (pixels without depth are left out of the mean); X = z0 (u - cx) / fx,
// Y = z0 (v - cy) / fy, Z = z0 + r with r from the larger box side (r = max(w, h) / 2 * z0 / f);
// depths over max_depth_m (2 m in the paper) are discarded.
BaselineResult baselineHu2023(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box,
                              double max_depth_m = 2.0);

// Paper s001 (Andriyanov et al. 2023): the point at the box-centre pixel. d = its distance
// (Euclid), X and Y by the pinhole model, Z = sqrt(d^2 - X^2 - Y^2): the surface point, with
// no correction to the centre. The radius (not estimated by the paper) is taken from the box
// as in s000, so diameters can be compared.
BaselineResult baselineAndriyanov2023(const OrganizedCloud& cloud, const Intrinsics& K, const Box& box);

// PCL's SACMODEL_SPHERE RANSAC with coefficient optimisation, radius limits and the given
// inlier distance, on the same lifted points Pomona fits.
BaselineResult baselinePclRansacSphere(const std::vector<Eigen::Vector3d>& points, double min_radius_m,
                                       double max_radius_m, double distance_threshold_m = 0.004,
                                       int max_iterations = 200);

}  // namespace pomona::fit
