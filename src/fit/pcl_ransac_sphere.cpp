// Baseline (c): PCL's sphere RANSAC. PCL stays in this file.
// The model and RANSAC are used directly (what pcl::SACSegmentation does for SACMODEL_SPHERE
// with SAC_RANSAC and optimised coefficients), so that the library needs only
// libpcl_sample_consensus: libpcl_segmentation pulls in libpcl_features (42 MB), whose
// relocations alone cost every `pomona` process about a tenth of a second to start.
#include <pcl/console/print.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_sphere.h>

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
  pcl::SampleConsensusModelSphere<pcl::PointXYZ>::Ptr model(new pcl::SampleConsensusModelSphere<pcl::PointXYZ>(cloud));
  model->setRadiusLimits(min_radius_m, max_radius_m);
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, distance_threshold_m);
  ransac.setMaxIterations(max_iterations);
  pcl::Indices inliers;
  Eigen::VectorXf coeff, refined;
  if (!ransac.computeModel() || (ransac.getInliers(inliers), inliers.empty())) {
    r.reason = "PCL RANSAC found no sphere";
    return r;
  }
  ransac.getModelCoefficients(coeff);
  model->optimizeModelCoefficients(inliers, coeff, refined);
  // As SACSegmentation does: the inliers of the refined sphere; none left is a failure.
  if (refined.size() == 4) model->selectWithinDistance(refined, distance_threshold_m, inliers);
  if (refined.size() != 4 || !refined.allFinite() || inliers.empty()) {
    r.reason = "PCL RANSAC found no sphere";
    return r;
  }
  r.center_m = {refined[0], refined[1], refined[2]};
  r.radius_m = refined[3];
  r.ok = true;
  return r;
}

}  // namespace pomona::fit
