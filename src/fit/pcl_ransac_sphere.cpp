// Baseline (c): PCL's sphere RANSAC. PCL stays in this file.
#include <pcl/ModelCoefficients.h>
#include <pcl/console/print.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "pomona/fit/baselines.hpp"

namespace pomona::fit {

BaselineResult baselinePclRansacSphere(const std::vector<Eigen::Vector3d>& points, double min_radius_m,
                                       double max_radius_m, double distance_threshold_m, int max_iterations) {
  BaselineResult r;
  if (points.size() < 4) {
    r.reason = "fewer than 4 points";
    return r;
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& p : points) cloud->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // failures are returned, not printed
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_SPHERE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(distance_threshold_m);
  seg.setMaxIterations(max_iterations);
  seg.setRadiusLimits(min_radius_m, max_radius_m);
  seg.setInputCloud(cloud);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeff;
  seg.segment(inliers, coeff);
  if (inliers.indices.empty() || coeff.values.size() != 4) {
    r.reason = "PCL RANSAC found no sphere";
    return r;
  }
  r.center_m = {coeff.values[0], coeff.values[1], coeff.values[2]};
  r.radius_m = coeff.values[3];
  r.ok = true;
  return r;
}

}  // namespace pomona::fit
