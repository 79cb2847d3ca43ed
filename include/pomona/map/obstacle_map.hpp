#pragma once
// Obstacle map: an OctoMap occupancy octree of branches and leaves, in a map frame, built from
// organized clouds and their camera poses. Ray casting from the sensor clears free space;
// the points of fitted fruits are carved out (they are targets, not obstacles).
//
// Fast insertion (insert): every valid pixel is discretised to its voxel key (runs of pixels
// in one voxel cost a comparison), each voxel is updated once per frame, points beyond
// max_range are dropped, and free space is found by projective ray casting: an occupied
// voxel of the map that projects onto a pixel whose surface lies clearly behind it was seen
// through, and takes a miss. Unknown space stays unknown (the corridor check needs occupied
// voxels only). insertPlain is OctoMap's own insertPointCloud of every valid point (ray
// casting every ray), kept as the baseline. A frame much finer than the map (1280x720 for 1 cm
// voxels) is read on a pixel grid of stride k = floor(resolution * f / (2 max_range)): even at
// the maximum range a voxel edge still spans two grid pixels, so no voxel is missed, and the
// cost per frame no longer grows with the camera's resolution (640x480 D415 at 1 cm: k = 1).
//
// Voxel kinds (issue 13): a gripper pushes leaves aside but must never drive through a branch,
// a trunk, a post or a wire. Each occupied voxel keeps votes from the pixels that fell into it:
// soft (a leaf) when the pixel's colour is vegetation by the excess-green index of its
// chromatic coordinates, ExG = 2g - r - b > leaf_excess_green (Woebbecke et al. 1995; leaves
// reflect green over red and blue, bark, wood, steel and wire do not), rigid otherwise; dark
// pixels (chromaticity undefined in shadow) vote rigid, so doubt blocks. Geometry overrules
// colour for anything longer than a leaf, and decides alone on frames without colour
// (geometry_cue). The votes live beside the octree (save() writes the plain .ot that
// OctoMap's tools read; the kinds are not saved).
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "pomona/depth_noise.hpp"
#include "pomona/geometry.hpp"
#include "pomona/types.hpp"

namespace pomona::map {

struct ObstacleMapOptions {
  double resolution_m = 0.01;  // voxel edge
  double max_range_m = 2.0;    // points farther from the sensor are ignored
  // Points within radius + fruit_margin_m + 3 sigma(z) of a fruit's sphere are carved out: the
  // fruit's own noisy surface points must not become obstacles in front of it. sigma(z) is
  // the sensor's depth noise at the fruit's depth (as in SphereFitOptions).
  double fruit_margin_m = 0.01;
  DepthNoise depth_noise;
  bool classify_leaves = true;      // false: every voxel is rigid (the behaviour before issue 13)
  double leaf_excess_green = 0.05;  // ExG above this is vegetation (the index's usual cut)
  int min_brightness = 40;          // R + G + B below this (of 765) votes rigid
  // Geometry (issue 13: "from local geometry always"): the image is split into depth-continuous
  // segments and a pixel of a segment longer than leaf_max_length_m in 3D (longer than any
  // leaf: a branch, trunk, post or wire, green or not) votes rigid whatever its colour. On a
  // frame without colour, geometry alone decides (leaf-sized segments are soft).
  bool geometry_cue = true;
  double leaf_max_length_m = 0.15;  // apple leaves are 5-10 cm long, 12 cm at most
  // 2 or more: the geometry cue's segments are found while the points are discretised and free
  // space is cast, as two tasks on OpenCV's thread pool (the map is the same either way).
  int threads = 1;
  bool IsValid(std::string* why) const;
};

enum class VoxelKind : std::uint8_t { rigid, soft };

struct InsertStats {
  size_t points_used = 0;       // after sampling, range and fruit carving
  size_t occupied_updates = 0;  // voxel updates as occupied
  size_t free_updates = 0;      // voxel updates as free
  double ms = 0;
};

// A box query result: occupied voxel centres (map frame), their kinds, and the voxel edge.
struct OccupiedVoxels {
  std::vector<Eigen::Vector3d> centers_m;
  std::vector<VoxelKind> kinds;  // index-aligned with centers_m
  double resolution_m = 0;
};

class ObstacleMap {
 public:
  explicit ObstacleMap(const ObstacleMapOptions& options = {});  // throws pomona::Error if invalid
  ~ObstacleMap();
  ObstacleMap(ObstacleMap&&) noexcept;
  ObstacleMap& operator=(ObstacleMap&&) noexcept;

  // cloud in the camera frame with its intrinsics K; T_map_camera its pose; fruits (camera
  // frame) are carved out and their voxels marked free.
  InsertStats insert(const OrganizedCloud& cloud, const Intrinsics& K, const Pose& T_map_camera,
                     const std::vector<Sphere>& fruits = {});
  InsertStats insertPlain(const OrganizedCloud& cloud, const Pose& T_map_camera,
                          const std::vector<Sphere>& fruits = {});

  bool isOccupied(const Eigen::Vector3d& p_map) const;   // unknown = false
  int pixelStride(const Intrinsics& K) const;            // the grid insert() reads K's frames on
  VoxelKind kindAt(const Eigen::Vector3d& p_map) const;  // rigid unless the soft votes win
  size_t numOccupied() const;
  OccupiedVoxels occupiedIn(const Eigen::Vector3d& min_m, const Eigen::Vector3d& max_m) const;
  // occupiedIn for each (min_m, max_m) box, in one walk of the tree (the planner asks one box
  // per fruit, and a tree's boxes overlap): element k equals occupiedIn(boxes[k]), order included.
  std::vector<OccupiedVoxels> occupiedInEach(
      const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& boxes) const;
  std::vector<Eigen::Vector3d> occupiedCenters() const;
  double resolution() const;

  // OctoMap's .ot stream (full probabilities); files: io/obstacle_map_file.hpp. Throw
  // pomona::Error on failure, naming `name`.
  void write(std::ostream& out, const std::string& name) const;
  static ObstacleMap read(std::istream& in, const std::string& name);

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
  ObstacleMapOptions options_;
};

}  // namespace pomona::map
