#pragma once
// The same synthetic tree from several arm poses (issue 10: fusion over frames). The world
// frame is the camera frame of the scene as generated (view 0); each further view moves the
// camera across the row and turns it about its vertical (y) axis, as an arm scanning a tree
// does. Vertical-axis turns keep the ground plane a plane y = const in every view; the hedge
// background plane is moved by the translation only (it stays a far, flat background).
#include <cstdint>
#include <vector>

#include "pomona/sim/scene.hpp"

namespace pomona::sim {

struct MultiViewOptions {
  int n_views = 5;           // including view 0 (the identity)
  double lateral_m = 0.12;   // camera x offsets drawn from [-lateral_m, lateral_m]
  double vertical_m = 0.06;  // camera y offsets
  double depth_m = 0.05;     // camera z offsets
  double max_yaw_rad = 0.2;  // turn about the camera's vertical axis, towards the tree centre
  std::uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

// T_world_camera of each view; view 0 is the identity. Each view is turned to keep looking
// at `look_at_m` (world frame), up to max_yaw_rad.
std::vector<Pose> viewPoses(const MultiViewOptions& options, const Eigen::Vector3d& look_at_m);

// The scene's geometry in the frame of a camera at T_world_camera (world = the scene's own
// frame). Throws pomona::Error when the rotation is not about the y axis (the ground would tilt).
Scene sceneInView(const Scene& world_scene, const Pose& T_world_camera);

}  // namespace pomona::sim
