#pragma once
// From located fruits to a picking plan, in the camera frame: DBSCAN picking clusters
// (cluster/dbscan.hpp), an obstacle octree of the frame with the fruits carved out
// (map/obstacle_map.hpp), a gripper-corridor check per fruit (plan/approach.hpp), and the
// picking order (plan/pick_planner.hpp) with precedence for fruits that block each other.
#include <string>
#include <vector>

#include "pomona/cluster/dbscan.hpp"
#include "pomona/map/obstacle_map.hpp"
#include "pomona/plan/approach.hpp"
#include "pomona/plan/pick_planner.hpp"
#include "pomona/types.hpp"

namespace pomona {

struct HarvestOptions {
  cluster::DbscanOptions cluster;
  map::ObstacleMapOptions map;
  plan::ApproachOptions approach;
  plan::PlanOptions plan;  // start_m defaults to the camera origin
  bool IsValid(std::string* why) const;
};

struct HarvestPlan {
  std::vector<std::vector<std::string>> clusters;  // fruit ids per cluster id
  plan::PickPlan plan;                             // indices into the fruits vector
  // The planner's input: one target per fruit with a centre, in fruit order (pick_after
  // indices refer to this vector), and the fruit index of each. Baselines plan on the same.
  std::vector<plan::PickTarget> targets;
  std::vector<int> target_fruit;
  std::vector<plan::ApproachResult> approaches;  // per fruit (index-aligned); at its pick time when planned
  map::InsertStats map_stats;
  int blocked_chosen = 0;  // planned picks whose corridor is blocked at pick time
};

// Fills cluster, approach_clear and pick_rank of every fruit with a centre (status "ok").
// cloud is the frame's organized cloud (camera frame), K its intrinsics. The map is returned in map_out if given.
HarvestPlan planHarvest(const OrganizedCloud& cloud, const Intrinsics& K, std::vector<Fruit>& fruits,
                        const HarvestOptions& options = {}, map::ObstacleMap* map_out = nullptr);

// The same on a map already built (an obstacle map fused over frames): fruits, map and
// view_origin_m (the camera position, whose side corridors approach from) in one frame; the
// planner starts from options.plan.start_m. map_stats stays empty.
HarvestPlan planOnMap(std::vector<Fruit>& fruits, const map::ObstacleMap& map, const Eigen::Vector3d& view_origin_m,
                      const HarvestOptions& options = {});

// Replays an order: for each pick, the corridor check against the voxels and the fruits not
// yet picked; returns the results (index-aligned with order) and counts blocked picks.
std::vector<plan::ApproachResult> replayApproaches(const std::vector<plan::FruitSphere>& fruits,
                                                   const std::vector<int>& order, const map::ObstacleMap& map,
                                                   const Eigen::Vector3d& camera_origin,
                                                   const plan::ApproachOptions& options, int* blocked);

}  // namespace pomona
