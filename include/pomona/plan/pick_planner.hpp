#pragma once
// Picking order: visit every reachable fruit from a start pose along the shortest path
// (Euclidean, between fruit positions), subject to precedence (a fruit that blocks another's
// only clear corridor is picked first). Exact Held-Karp dynamic programming for n <=
// exact_max_fruits (with precedence as a state filter); beyond, nearest neighbour followed by
// 2-opt and Or-opt moves that keep precedence. Baselines in the same API: paper s002 (DBSCAN
// clusters by Gaussian distance weight from the camera, outermost fruit first inside a
// cluster), paper s001 (tabular Q-learning on a 10 x 10 grid), sequential (image scan order)
// and random.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::plan {

struct PickTarget {
  std::string id;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // where the arm goes (fruit centre)
  bool reachable = true;
  std::string reason;                               // when not reachable
  std::vector<int> pick_after;                      // indices of targets that must be picked before this one
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // image position, for the scan-order baseline
  int cluster = -1;                                 // for the s002 baseline (-1 = its own cluster)
};

struct PlanOptions {
  Eigen::Vector3d start_m = Eigen::Vector3d::Zero();  // the arm's start (camera origin by default)
  double speed_m_s = 0.1;                             // arm speed for reported times (paper s002: 100 mm/s)
  int exact_max_fruits = 12;                          // Held-Karp up to this many reachable fruits
  int improve_rounds = 50;                            // 2-opt / Or-opt passes at most
  double s002_sigma_m = 0.5;                          // Gaussian width of the s002 distance weight (eq. 7)
  // s001 (Andriyanov 2023): Q-learning over (grid cell, picked set), so 100 x 2^n states: it
  // runs up to s001_max_fruits fruits and skips them all beyond.
  int s001_max_fruits = 10;
  int s001_episodes = 20000;
  std::uint64_t seed = 1;  // random baseline
  bool IsValid(std::string* why) const;
};

struct Skipped {
  std::string id;
  std::string reason;
};

struct PickPlan {
  std::vector<int> order;        // target indices, first to last
  std::vector<Skipped> skipped;  // unreachable, with a reason
  double path_length_m = 0;      // start -> first -> ... -> last
  double time_s = 0;             // path_length / speed
  double planning_ms = 0;
  std::string method;         // "held-karp", "nn+2opt+oropt", "s002", "sequential", "random"
  bool precedence_ok = true;  // every pick_after constraint holds
};

// Throws pomona::Error on invalid options, NaN positions of reachable targets, duplicate
// ids or out-of-range pick_after indices. Precedence cycles make their fruits unreachable.
PickPlan planPicking(const std::vector<PickTarget>& targets, const PlanOptions& options = {});
PickPlan planS002(const std::vector<PickTarget>& targets, const PlanOptions& options = {});
// Paper s001's picking route: the fruits' x, y (camera frame) on its 10 x 10 grid, the agent
// starting in the lower-right corner, actions left/right/up/down/pick, tabular Q-learning with
// the paper's discount 0.9 and learning rate 0.005 (eq. 8), epsilon-greedy (0.1) over
// s001_episodes episodes; rewards (the paper names only the penalty): -1 per move, +10 per
// picked fruit, -5 for a pick on an empty cell, -10 for leaving a cell whose fruit is still
// hanging (knocked). The greedy policy's picks give the order; fruits it never picks are
// skipped with that reason. Ignores precedence, like the other baselines.
PickPlan planS001(const std::vector<PickTarget>& targets, const PlanOptions& options = {});
PickPlan planSequential(const std::vector<PickTarget>& targets, const PlanOptions& options = {});
PickPlan planRandom(const std::vector<PickTarget>& targets, const PlanOptions& options = {});

// Length of start -> order[0] -> ... ; and whether order respects every pick_after.
double pathLength(const std::vector<PickTarget>& targets, const std::vector<int>& order, const Eigen::Vector3d& start);
bool respectsPrecedence(const std::vector<PickTarget>& targets, const std::vector<int>& order);

}  // namespace pomona::plan
