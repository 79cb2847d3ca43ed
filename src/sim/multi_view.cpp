#include "pomona/sim/multi_view.hpp"

#include <cmath>
#include <random>

#include "pomona/error.hpp"

namespace pomona::sim {

bool MultiViewOptions::IsValid(std::string* why) const {
  auto ok = [](double v, double hi) { return std::isfinite(v) && v >= 0 && v <= hi; };
  if (n_views < 1 || n_views > 1000 || !ok(lateral_m, 2) || !ok(vertical_m, 2) || !ok(depth_m, 1) ||
      !ok(max_yaw_rad, 1.5)) {
    if (why)
      *why = "multi-view options: need 1..1000 views, offsets in [0, 2] m (depth [0, 1]) and yaw in [0, 1.5] rad";
    return false;
  }
  return true;
}

std::vector<Pose> viewPoses(const MultiViewOptions& o, const Eigen::Vector3d& look_at) {
  std::string why;
  if (!o.IsValid(&why)) throw Error(why);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Pose> poses{Pose::Identity()};
  for (int v = 1; v < o.n_views; ++v) {
    const Eigen::Vector3d t(o.lateral_m * u(rng), o.vertical_m * u(rng), o.depth_m * u(rng));
    // Yaw that turns the optical axis (z) towards look_at, seen from above (x-z plane).
    const Eigen::Vector3d d = look_at - t;
    const double yaw = std::clamp(std::atan2(d.x(), d.z()), -o.max_yaw_rad, o.max_yaw_rad);
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = t;
    poses.push_back(T);
  }
  return poses;
}

Scene sceneInView(const Scene& w, const Pose& T_world_camera) {
  const Eigen::Matrix3d R = T_world_camera.linear();
  if ((R * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitY()).norm() > 1e-9)
    throw Error("sceneInView: the view's rotation must be about the y axis (the ground plane would tilt)");
  const Pose T = T_world_camera.inverse();  // T_camera_world
  const Eigen::Matrix3d Rc = T.linear();
  Scene s = w;
  for (auto& a : s.apples) {
    a.center_m = T * a.center_m;
    a.axis = Rc * a.axis;
    a.blush_dir = Rc * a.blush_dir;
  }
  for (auto& l : s.leaves) {
    l.center_m = T * l.center_m;
    l.axis_u = Rc * l.axis_u;
    l.axis_v = Rc * l.axis_v;
  }
  for (auto& b : s.branches) {
    b.p0_m = T * b.p0_m;
    b.p1_m = T * b.p1_m;
  }
  const Eigen::Vector3d t = T_world_camera.translation();
  s.ground_y_m = w.ground_y_m - t.y();
  s.hedge_z_m = w.hedge_z_m - t.z();
  s.light_dir = Rc * w.light_dir;
  return s;
}

}  // namespace pomona::sim
