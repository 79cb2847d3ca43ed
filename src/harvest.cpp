#include "pomona/harvest.hpp"

#include "pomona/error.hpp"
#include "util/index.hpp"

namespace pomona {

using util::item;

bool HarvestOptions::IsValid(std::string* why) const {
  std::string w;
  const char* stage = nullptr;
  if (!cluster.IsValid(&w))
    stage = "cluster";
  else if (!map.IsValid(&w))
    stage = "map";
  else if (!approach.IsValid(&w))
    stage = "approach";
  else if (!plan.IsValid(&w))
    stage = "plan";
  if (stage && why) *why = std::string(stage) + ": " + w;
  return stage == nullptr;
}

namespace {

// The voxel half of each fruit's corridor check: computed once per fruit (the map walked once
// for all of them), reused when its corridor is checked again at pick time (with fewer fruits
// left).
std::vector<plan::CorridorVoxels> voxelsAround(const std::vector<plan::FruitSphere>& fruits, const map::ObstacleMap& m,
                                               const Eigen::Vector3d& cam, const plan::ApproachOptions& o) {
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes(fruits.size());
  for (size_t k = 0; k < fruits.size(); ++k) plan::approachBounds(fruits[k], cam, o, &boxes[k].first, &boxes[k].second);
  const std::vector<map::OccupiedVoxels> in_box = m.occupiedInEach(boxes);
  std::vector<plan::CorridorVoxels> out;
  for (size_t k = 0; k < fruits.size(); ++k) {
    const map::OccupiedVoxels& v = in_box[k];
    std::vector<bool> soft(v.kinds.size());
    for (size_t i = 0; i < v.kinds.size(); ++i) soft[i] = v.kinds[i] == map::VoxelKind::soft;
    out.push_back(plan::corridorVoxels(fruits[k], v.centers_m, v.resolution_m, cam, o, soft));
  }
  return out;
}

// Replays an order with each fruit's voxels already queried.
std::vector<plan::ApproachResult> replay(const std::vector<plan::FruitSphere>& fruits,
                                         const std::vector<plan::CorridorVoxels>& voxels, const std::vector<int>& order,
                                         const plan::ApproachOptions& o, int* blocked) {
  std::vector<bool> picked(fruits.size(), false);
  std::vector<plan::ApproachResult> out;
  int n_blocked = 0;
  for (int i : order) {
    std::vector<plan::FruitSphere> remaining;
    for (size_t k = 0; k < fruits.size(); ++k)
      if (!picked[k] && static_cast<int>(k) != i) remaining.push_back(fruits[k]);
    out.push_back(plan::checkApproach(item(voxels, i), remaining, o));
    n_blocked += !out.back().clear;
    item(picked, i) = true;
  }
  if (blocked) *blocked = n_blocked;
  return out;
}

void setApproach(Fruit& f, const plan::ApproachResult& a) {
  f.approach_clear = a.clear;
  f.approach_dir_m = a.direction;
  f.approach_cost = a.leaf_voxels;
  f.blocked_by = plan::toString(a.blocked_by);
}

}  // namespace

std::vector<plan::ApproachResult> replayApproaches(const std::vector<plan::FruitSphere>& fruits,
                                                   const std::vector<int>& order, const map::ObstacleMap& m,
                                                   const Eigen::Vector3d& cam, const plan::ApproachOptions& o,
                                                   int* blocked) {
  return replay(fruits, voxelsAround(fruits, m, cam, o), order, o, blocked);
}

HarvestPlan planOnMap(std::vector<Fruit>& fruits, const map::ObstacleMap& m, const Eigen::Vector3d& cam,
                      const HarvestOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("harvest options: " + why);
  HarvestPlan h;
  std::vector<int> located;  // indices of fruits with a centre
  std::vector<Eigen::Vector3d> centres;
  std::vector<plan::FruitSphere> fs;
  for (size_t i = 0; i < fruits.size(); ++i) {
    Fruit& f = fruits[i];
    f.cluster = -1, f.pick_rank = -1, f.approach_clear.reset(), f.approach_dir_m.reset(), f.approach_dir_base.reset();
    f.approach_cost = 0, f.blocked_by.clear();
    if (!f.center_m || !f.center_m->allFinite() || !(f.radius_m > 0)) continue;
    located.push_back(static_cast<int>(i));
    centres.push_back(*f.center_m);
    fs.push_back({f.id, *f.center_m, f.radius_m});
  }
  // Clusters.
  const cluster::DbscanResult db = cluster::dbscan(centres, o.cluster);
  h.clusters.resize(static_cast<size_t>(db.n_clusters));
  for (size_t k = 0; k < located.size(); ++k) {
    item(fruits, located[k]).cluster = db.labels[k];
    if (db.labels[k] >= 0) item(h.clusters, db.labels[k]).push_back(item(fruits, located[k]).id);
  }
  // Corridors with every fruit present; precedence where only fruits block.
  std::vector<plan::PickTarget> targets(located.size());
  h.approaches.resize(fruits.size());
  const std::vector<plan::CorridorVoxels> voxels = voxelsAround(fs, m, cam, o.approach);
  for (size_t k = 0; k < located.size(); ++k) {
    std::vector<plan::FruitSphere> others;
    for (size_t j = 0; j < fs.size(); ++j)
      if (j != k) others.push_back(fs[j]);
    const plan::ApproachResult a = plan::checkApproach(voxels[k], others, o.approach);
    plan::PickTarget& t = targets[k];
    const Fruit& f = item(fruits, located[k]);
    t.id = f.id;
    t.position_m = *f.center_m;
    t.cluster = db.labels[k];
    t.pixel = f.detection.box_px.center();
    if (!a.clear && !a.blocked_by_fruits_only) {
      t.reachable = false;
      t.reason = a.blocked_by == plan::Blocker::leaves
                     ? "every corridor passes more leaves than the budget (" + std::to_string(a.leaf_voxels) +
                           " leaf voxels in the cheapest, budget " + std::to_string(o.approach.leaf_budget_voxels) + ")"
                     : "every corridor blocked by a branch, trunk, post or wire (" + std::to_string(a.blocking_voxels) +
                           " voxels in the clearest)";
    }
    if (!a.clear && a.blocked_by_fruits_only)
      for (const std::string& id : a.fruit_only_blockers)
        for (size_t j = 0; j < fs.size(); ++j)
          if (fs[j].id == id) t.pick_after.push_back(static_cast<int>(j));
    item(h.approaches, located[k]) = a;
    setApproach(item(fruits, located[k]), a);
  }
  h.plan = plan::planPicking(targets, o.plan);
  // Map plan indices (into located) back to fruit indices; corridors at pick time.
  const std::vector<plan::ApproachResult> at_pick = replay(fs, voxels, h.plan.order, o.approach, &h.blocked_chosen);
  for (size_t r = 0; r < h.plan.order.size(); ++r) {
    const int fi = item(located, h.plan.order[r]);
    item(fruits, fi).pick_rank = static_cast<int>(r);
    setApproach(item(fruits, fi), at_pick[r]);
    item(h.approaches, fi) = at_pick[r];
    h.plan.order[r] = fi;
  }
  h.targets = std::move(targets);
  h.target_fruit = std::move(located);
  return h;
}

HarvestPlan planHarvest(const OrganizedCloud& cloud, const Intrinsics& K, std::vector<Fruit>& fruits,
                        const HarvestOptions& o, map::ObstacleMap* map_out) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("harvest options: " + why);
  // Obstacles of this frame, with the fruits carved out; then the plan from the camera origin.
  std::vector<Sphere> spheres;
  for (const Fruit& f : fruits)
    if (f.center_m && f.center_m->allFinite() && f.radius_m > 0) spheres.push_back({*f.center_m, f.radius_m});
  map::ObstacleMap m(o.map);
  const map::InsertStats stats = m.insert(cloud, K, Pose::Identity(), spheres);
  HarvestPlan h = planOnMap(fruits, m, Eigen::Vector3d::Zero(), o);
  h.map_stats = stats;
  if (map_out) *map_out = std::move(m);
  return h;
}

}  // namespace pomona
