#pragma once
// Approach check: can the gripper reach a fruit along a straight corridor? The corridor is a
// cylinder of gripper_radius around the segment from the pre-grasp point (standoff before the
// fruit's surface) to the surface point, along a direction d (travel direction, towards the
// fruit). It is clear when no occupied voxel and no other fruit's sphere comes within
// gripper_radius of the segment. Candidate directions: a cone around the camera ray (or a
// configured arm-side direction). Pure Eigen: obstacles are voxel centres
// (map/obstacle_map.hpp supplies them and their kinds).
//
// Issue 13, a cost rather than a yes/no: rigid voxels (branch, trunk, post, wire) block; soft
// ones (leaves) the gripper pushes aside, up to leaf_budget_voxels of them; other fruits block
// (the planner turns that into precedence). Of the clear directions the cheapest (fewest leaf
// voxels, then the most clearance from rigid voxels and fruits) is chosen.
#include <optional>
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::plan {

struct ApproachOptions {
  double gripper_radius_m = 0.03;    // corridor radius
  double standoff_m = 0.15;          // pre-grasp distance before the fruit surface
  double cone_half_angle_rad = 0.6;  // candidate directions within this angle of the axis
  int rings = 3;                     // rings of directions in the cone (0 = the axis only)
  int per_ring = 8;                  // directions per ring
  // Cone axis: the camera ray through the fruit (travel from the camera side), unless set.
  std::optional<Eigen::Vector3d> axis;  // travel direction, same frame as the fruits
  double voxel_inflation = 0.5;         // voxels count as spheres of this many voxel edges
  // Leaf voxels a corridor may pass through: 40 is about two 6 x 3 cm leaves at 1 cm voxels
  // lying across a 6 cm gripper's path. 0: leaves block like branches.
  int leaf_budget_voxels = 40;
  bool IsValid(std::string* why) const;
};

// Why the chosen corridor is not clear, for a controller and a report.
enum class Blocker { none, leaves, branch, fruit };
std::string toString(Blocker b);  // "none", "leaves", "branch", "fruit"

struct FruitSphere {
  std::string id;
  Eigen::Vector3d center_m;
  double radius_m = 0;
};

struct ApproachResult {
  bool clear = false;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // travel direction of the chosen corridor
  Eigen::Vector3d pregrasp_m = Eigen::Vector3d::Zero();
  double clearance_m = 0;                        // free distance beyond the gripper radius (negative = blocked)
  std::vector<std::string> blocking_fruits;      // of the chosen direction
  int blocking_voxels = 0;                       // of the chosen direction (rigid, plus leaves over the budget)
  int leaf_voxels = 0;                           // leaf voxels the chosen corridor pushes through: its cost
  Blocker blocked_by = Blocker::none;            // none when clear; else the least that blocks every direction
  bool blocked_by_fruits_only = false;           // some direction is blocked by fruits and nothing else
  std::vector<std::string> fruit_only_blockers;  // ... the fewest such fruits
};

// camera_origin: where the camera ray starts (frame of the fruits and voxels). soft_voxels:
// index-aligned with occupied_voxels, true for a leaf voxel; empty: every voxel is rigid.
ApproachResult checkApproach(const FruitSphere& fruit, const std::vector<FruitSphere>& others,
                             const std::vector<Eigen::Vector3d>& occupied_voxels, double voxel_size_m,
                             const Eigen::Vector3d& camera_origin, const ApproachOptions& options = {},
                             const std::vector<bool>& soft_voxels = {});

// The voxel half of checkApproach, which does not depend on the other fruits: per candidate
// direction (the cone axis first), the rigid and leaf voxels within reach of its corridor and
// the clearance from rigid voxels. A planner that checks one fruit's corridor again (at pick
// time, with fewer fruits left) computes this once.
struct CorridorVoxels {
  FruitSphere fruit;
  std::vector<Eigen::Vector3d> directions;  // travel directions, unit
  std::vector<int> n_rigid, n_leaf;         // per direction
  std::vector<double> rigid_clearance_m;    // per direction; +inf when no rigid voxel is near
};
CorridorVoxels corridorVoxels(const FruitSphere& fruit, const std::vector<Eigen::Vector3d>& occupied_voxels,
                              double voxel_size_m, const Eigen::Vector3d& camera_origin,
                              const ApproachOptions& options = {}, const std::vector<bool>& soft_voxels = {});
// checkApproach on precomputed voxels (options as given to corridorVoxels).
ApproachResult checkApproach(const CorridorVoxels& voxels, const std::vector<FruitSphere>& others,
                             const ApproachOptions& options = {});

// Axis-aligned box holding every candidate corridor of a fruit (for the voxel query).
void approachBounds(const FruitSphere& fruit, const Eigen::Vector3d& camera_origin, const ApproachOptions& options,
                    Eigen::Vector3d* min_m, Eigen::Vector3d* max_m);

}  // namespace pomona::plan
