#pragma once
// A tree seen from all round and merged into one cloud with no image grid (issue 11: what a
// LiDAR, photogrammetry or a fused scan delivers), with the scene apple behind every point,
// for the benchmark and tests of cloud3d/find_apples.hpp.
#include <cstdint>
#include <vector>

#include "pomona/sim/camera_model.hpp"
#include "pomona/sim/scene.hpp"

namespace pomona::sim {

// n_views camera poses (T_world_camera) on a circle of radius distance_m about the vertical
// (y) axis through centre_m, each looking at it; view 0 looks along +z as the scene's own
// camera does. Throws pomona::Error for n_views < 1 or a distance not in (0, 20] m.
std::vector<Pose> aroundPoses(const Eigen::Vector3d& centre_m, double distance_m, int n_views);

struct MergedCloud {
  PointCloud cloud;        // world frame (the scene's own), every view's valid pixels
  std::vector<int> apple;  // per point: index of the scene apple it shows, -1 = something else
};

// Renders the scene from every pose (noise seeds noise_seed + view) and merges the views.
MergedCloud renderMergedCloud(const Scene& world_scene, const CameraModel& camera,
                              const std::vector<Pose>& T_world_camera, std::uint64_t noise_seed);

}  // namespace pomona::sim
