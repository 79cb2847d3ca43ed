#pragma once
// Synthetic orchard scenes with ground truth: apples (spheres), leaves (oriented ellipses),
// a trunk and branches (cylinders) and a far background, in the camera frame.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/sim/camera_model.hpp"
#include "pomona/types.hpp"

namespace pomona::sim {

enum class Variety { red, green, bicolour };
enum class Background { sky_ground, hedge, none };  // none = no depth and dark colour

struct SimApple {
  std::string id;
  Eigen::Vector3d center_m;
  double radius_m = 0.04;
  Variety variety = Variety::red;
  Eigen::Vector3d blush_dir = Eigen::Vector3d::UnitX();  // bicolour: red side faces this way
};

struct SimLeaf {
  Eigen::Vector3d center_m, axis_u, axis_v;  // unit in-plane axes
  double semi_u_m = 0.04, semi_v_m = 0.02;
  Eigen::Vector3d bgr = {50, 130, 60};
};

struct SimCylinder {
  std::string kind;  // "trunk" or "branch"
  Eigen::Vector3d p0_m, p1_m;
  double radius_m = 0.02;
};

struct Scene {
  std::vector<SimApple> apples;
  std::vector<SimLeaf> leaves;
  std::vector<SimCylinder> branches;
  Background background = Background::sky_ground;
  double ground_y_m = 1.2;   // ground plane y = ground_y_m (camera frame, y down)
  double hedge_z_m = 3.5;    // hedge background plane z = hedge_z_m
  Eigen::Vector3d light_dir = Eigen::Vector3d(-0.3, -0.8, -0.5).normalized();  // towards the light
  std::uint64_t seed = 1;
};

struct SceneOptions {
  std::uint64_t seed = 1;
  int n_apples = 12;               // 1..200
  double min_distance_m = 0.5;     // apple centre depth range
  double max_distance_m = 1.2;
  double max_occlusion = 0.5;      // leaf cover per apple drawn from [0, max_occlusion], 0..0.9
  double leaves_per_apple = 3.0;   // extra leaves scattered over the canopy
  double min_radius_m = 0.030, max_radius_m = 0.045;
  int n_branches = 5;
  Background background = Background::sky_ground;
  bool IsValid(std::string* why) const;
};

// Deterministic: the same options and camera give the same scene.
Scene generateScene(const SceneOptions& options, const CameraModel& camera);

Background parseBackground(const std::string& name);  // "sky", "hedge", "none"
std::string toString(Background b);
std::string toString(Variety v);

}  // namespace pomona::sim
