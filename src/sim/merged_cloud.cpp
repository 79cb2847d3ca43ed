#include "pomona/sim/merged_cloud.hpp"

#include <cmath>

#include "pomona/error.hpp"
#include "pomona/sim/multi_view.hpp"
#include "pomona/sim/render.hpp"

namespace pomona::sim {

std::vector<Pose> aroundPoses(const Eigen::Vector3d& centre, double distance, int n_views) {
  if (n_views < 1 || n_views > 360) throw Error("around poses: n_views must be in [1, 360]");
  if (!(distance > 0 && distance <= 20)) throw Error("around poses: distance must be in (0, 20] metres");
  std::vector<Pose> poses;
  for (int k = 0; k < n_views; ++k) {
    const double yaw = 2 * M_PI * k / n_views;
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = centre - T.linear() * Eigen::Vector3d(0, 0, distance);
    poses.push_back(T);
  }
  return poses;
}

MergedCloud renderMergedCloud(const Scene& world, const CameraModel& camera, const std::vector<Pose>& views,
                              std::uint64_t noise_seed) {
  MergedCloud m;
  for (size_t v = 0; v < views.size(); ++v) {
    const Rendered r = render(sceneInView(world, views[v]), camera, noise_seed + v);
    const OrganizedCloud& c = *r.frame.cloud;
    for (size_t i = 0; i < c.xyz.size(); ++i) {
      if (!c.valid(i)) continue;
      m.cloud.xyz.push_back((views[v] * c.xyz[i].cast<double>()).cast<float>());
      m.cloud.bgr.push_back(c.bgr[i]);
      m.apple.push_back(r.surface[i] == Surface::apple ? r.object[i] : -1);
    }
  }
  return m;
}

}  // namespace pomona::sim
