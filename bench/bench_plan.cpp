// Planning and mapping benchmark on generated trees: picking path length, time at 100 mm/s,
// blocked approaches chosen and planning time for Pomona's planner and the baselines
// (paper s002, paper s001's Q-learning, sequential scan order, random); obstacle-map insertion time and occupied-voxel
// agreement, fast insertion against OctoMap's plain insertPointCloud; leafy trees (issue 13):
// apples planned whose straight corridor misses every branch, planned corridors through a
// branch, and voxel kinds against the rendered labels, with leaf classification on and off.
// Prints markdown.
//
//   bench_plan [--trees N] [--seed S] [--leafy-trees N]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "pomona/harvest.hpp"
#include "pomona/sim/render.hpp"

#include <CLI/CLI.hpp>

using namespace pomona;

namespace {

struct Acc {
  double path = 0, time = 0, ms = 0, blocked = 0, blocked_avoidable = 0;
  int n = 0;
};

// The rendered truth apples with at least 50 visible pixels, as located fruits.
std::vector<Fruit> truthFruits(const sim::Rendered& r) {
  std::vector<Fruit> fruits;
  for (const auto& t : r.truth) {
    if (t.visible_px < 50) continue;
    Fruit f;
    f.id = t.id;
    f.status = FruitStatus::ok;
    f.center_m = t.center_m;
    f.radius_m = t.radius_m;
    f.detection.box_px = t.box_px;
    fruits.push_back(f);
  }
  return fruits;
}

// Closest distance between segments [a0, a1] and [b0, b1] (sampled finely enough for
// centimetre corridors).
double segmentSegmentDistance(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1, const Eigen::Vector3d& b0,
                              const Eigen::Vector3d& b1) {
  double best = 1e300;
  const int n = 64;
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector3d p = a0 + (a1 - a0) * (double(i) / n);
    const Eigen::Vector3d ab = b1 - b0;
    const double t = std::clamp((p - b0).dot(ab) / std::max(ab.squaredNorm(), 1e-18), 0.0, 1.0);
    best = std::min(best, (b0 + t * ab - p).norm());
  }
  return best;
}

// Does the corridor of a fruit along travel direction d pass within the gripper radius of any
// truth branch or trunk?
bool corridorHitsBranch(const sim::Scene& scene, const Eigen::Vector3d& c, double radius, const Eigen::Vector3d& d,
                        const plan::ApproachOptions& o) {
  const Eigen::Vector3d surface = c - d * radius, pre = surface - d * o.standoff_m;
  for (const auto& b : scene.branches)
    if (segmentSegmentDistance(pre, surface, b.p0_m, b.p1_m) < b.radius_m + o.gripper_radius_m) return true;
  return false;
}

// Leafy trees: many leaves, clustered at the fruit. Planning with leaf classification on and
// off (every voxel rigid, as before issue 13), and voxel kinds against the rendered labels.
void runLeafy(int trees, std::uint64_t seed, bool hazards) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  struct Side {
    int eligible = 0, planned_eligible = 0, planned = 0, through_branch = 0, fruits = 0, blocked_leaves = 0,
        blocked_branch = 0;
  } side[4];
  long tp[4] = {}, fp[4] = {}, fn[4] = {}, tn[4] = {};
  double leaves = 0;
  for (int k = 0; k < trees; ++k) {
    sim::SceneOptions so;
    so.seed = seed + 7000 + static_cast<std::uint64_t>(k);
    so.n_apples = 7 + k % 9;
    so.min_distance_m = 0.5, so.max_distance_m = 1.2;
    so.max_occlusion = 0.6;
    so.leaves_per_apple = 14;
    so.artefacts.canopy_leaves_per_apple = 6;
    so.n_branches = 6 + k % 7;
    if (hazards) so.n_wires = 3, so.n_posts = 1, so.green_wood_fraction = 0.3;
    const sim::Scene scene = sim::generateScene(so, cam);
    leaves += static_cast<double>(scene.leaves.size());
    const sim::Rendered r = sim::render(scene, cam, so.seed);
    const std::vector<Fruit> fruits0 = truthFruits(r);
    OrganizedCloud colourless = *r.frame.cloud;
    colourless.bgr.clear();
    for (int on = 0; on < 4; ++on) {  // all rigid; colour; colour and geometry (default); geometry alone
      std::vector<Fruit> fruits = fruits0;
      HarvestOptions ho;
      ho.map.classify_leaves = on >= 1;
      ho.map.geometry_cue = on >= 2;
      const OrganizedCloud& cloud = on == 3 ? colourless : *r.frame.cloud;
      map::ObstacleMap m;
      const HarvestPlan hp = planHarvest(cloud, r.frame.intrinsics, fruits, ho, &m);
      Side& sd = side[on];
      for (const auto& f : fruits) {
        ++sd.fruits;
        const Eigen::Vector3d ray = f.center_m->normalized();
        const bool eligible = !corridorHitsBranch(scene, *f.center_m, f.radius_m, ray, ho.approach);
        sd.eligible += eligible;
        if (f.pick_rank >= 0) {
          ++sd.planned;
          sd.planned_eligible += eligible;
          sd.through_branch += corridorHitsBranch(scene, *f.center_m, f.radius_m, *f.approach_dir_m, ho.approach);
        } else {
          sd.blocked_leaves += f.blocked_by == "leaves";
          sd.blocked_branch += f.blocked_by == "branch";
        }
      }
      if (on >= 1) {
        // Voxel truth: the majority rendered label of the pixels in each occupied voxel.
        const double res = m.resolution();
        auto key = [&](const Eigen::Vector3d& p) {
          return std::array<long, 3>{std::lround(std::floor(p.x() / res)), std::lround(std::floor(p.y() / res)),
                                     std::lround(std::floor(p.z() / res))};
        };
        std::map<std::array<long, 3>, std::array<int, 2>> labels;  // leaf, branch pixels
        const OrganizedCloud& c = *r.frame.cloud;
        for (size_t i = 0; i < c.xyz.size(); ++i) {
          if (!c.valid(i)) continue;
          const sim::Surface s = r.surface[i];
          if (s != sim::Surface::leaf && s != sim::Surface::branch) continue;
          ++labels[key(c.xyz[i].cast<double>())][s == sim::Surface::branch ? 1 : 0];
        }
        for (const auto& p : m.occupiedCenters()) {
          const auto it = labels.find(key(p));
          if (it == labels.end()) continue;
          const bool truth_rigid = it->second[1] > it->second[0];
          const bool said_rigid = m.kindAt(p) == map::VoxelKind::rigid;
          tp[on] += truth_rigid && said_rigid, fp[on] += !truth_rigid && said_rigid;
          fn[on] += truth_rigid && !said_rigid, tn[on] += !truth_rigid && !said_rigid;
        }
      }
    }
  }
  if (hazards)
    std::printf(
        "\n### The same trees with trellis wires, a post and green wood\n\n3 wires (1.5 mm radius), 1 post (4 cm) "
        "per tree; 30 %% of branches, trunk and wires leaf-green (moss, coating): rigid, but leaf-coloured. What the "
        "colour cue alone gets wrong.\n\n");
  else
    std::printf(
        "\n## Leafy trees (issue 13)\n\n%d trees, 7-15 apples, 6-12 branches, %.0f leaves per tree on average (14 per "
        "apple over the canopy, 6 per apple at its rim, leaf cover up to 60 %%), realsense-d415 frames, truth apples "
        "as fruits. \"Clear of branches\": the straight corridor along the camera ray misses every truth branch, "
        "trunk, wire and post (gripper radius 3 cm, standoff 15 cm).\n\n",
        trees, leaves / std::max(1, trees));
  std::printf(
      "| voxel kinds | fruits | clear of branches | of those planned | planned | planned through a branch | skipped: "
      "leaves | skipped: branch |\n"
      "|---|---|---|---|---|---|---|---|\n");
  const char* label[4] = {"all rigid (before issue 13)", "colour only (excess green)",
                          "colour + segment length (default)", "segment length only (frame without colour)"};
  for (int on = 0; on < 4; ++on) {
    const Side& sd = side[on];
    std::printf("| %s | %d | %d | %.1f %% | %d | %.1f %% | %d | %d |\n", label[on], sd.fruits, sd.eligible,
                100.0 * sd.planned_eligible / std::max(1, sd.eligible), sd.planned,
                100.0 * sd.through_branch / std::max(1, sd.planned), sd.blocked_leaves, sd.blocked_branch);
  }
  for (int on = 1; on < 4; ++on)
    std::printf(
        "%sVoxel kinds (%s) against the rendered labels (occupied voxels whose pixels are mostly leaf or branch): "
        "rigid precision %.3f, recall %.3f; soft precision %.3f, recall %.3f (%ld voxels).\n",
        on == 1 ? "\n" : "", label[on], double(tp[on]) / std::max(1L, tp[on] + fp[on]),
        double(tp[on]) / std::max(1L, tp[on] + fn[on]), double(tn[on]) / std::max(1L, tn[on] + fn[on]),
        double(tn[on]) / std::max(1L, tn[on] + fp[on]), tp[on] + fp[on] + fn[on] + tn[on]);
}

}  // namespace

int main(int argc, char** argv) {
  int trees = 8, leafy_trees = 12;
  std::uint64_t seed = 3000;
  CLI::App app{"Planning and mapping benchmark on generated trees (markdown on stdout)"};
  app.add_option("--trees", trees, "Trees per apple count")->check(CLI::Range(1, 10000))->capture_default_str();
  app.add_option("--seed", seed, "First scene seed")->capture_default_str();
  app.add_option("--leafy-trees", leafy_trees, "Leafy trees (issue 13; 0: none)")
      ->check(CLI::Range(0, 10000))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  const int sizes[] = {5, 10, 12, 20, 40, 60};
  const char* names[] = {"pomona", "s002", "s001 (Q-learning)", "sequential", "random"};
  constexpr int kMethods = 5;
  std::printf(
      "# Planning benchmark\n\n%d generated trees per size (realsense-d415 frames, seeds %llu..), truth "
      "apples as fruits, obstacles from the rendered cloud.\n\n",
      trees, static_cast<unsigned long long>(seed));
  std::printf(
      "| apples | method | planned | path m | time s @100 mm/s | blocked picks | planning ms | vs s002 "
      "|\n|---|---|---|---|---|---|---|---|\n");
  double map_fast_ms = 0, map_plain_ms = 0, agree_sum = 0, extra_sum = 0;
  int map_n = 0;
  double gap_sum = 0;
  int gap_n = 0;
  for (int n : sizes) {
    Acc acc[kMethods];
    int s001_ran = 0;  // trees where s001 ran (it skips every fruit beyond s001_max_fruits)
    for (int k = 0; k < trees; ++k) {
      sim::SceneOptions so;
      so.seed = seed + static_cast<std::uint64_t>(100 * n + k);
      so.n_apples = n;
      so.min_distance_m = 0.5, so.max_distance_m = 1.3;
      so.max_occlusion = 0.5;
      so.n_branches = 8;
      const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
      std::vector<Fruit> fruits = truthFruits(r);
      HarvestOptions ho;
      map::ObstacleMap m;
      const HarvestPlan hp = planHarvest(*r.frame.cloud, r.frame.intrinsics, fruits, ho, &m);
      // Every method plans planHarvest's own targets (same fruits, reachability and
      // precedence; the baselines ignore precedence in their ordering). Pomona's plan is
      // timed on its own here, without the map and corridor work. All fruits have a centre,
      // so target i is fruit i.
      std::vector<plan::FruitSphere> fs;
      for (const auto& f : fruits) fs.push_back({f.id, *f.center_m, f.radius_m});
      const std::vector<plan::PickTarget>& targets = hp.targets;
      {
        const plan::PickPlan plans[kMethods] = {plan::planPicking(targets), plan::planS002(targets),
                                                plan::planS001(targets), plan::planSequential(targets),
                                                plan::planRandom(targets)};
        s001_ran += std::none_of(plans[2].skipped.begin(), plans[2].skipped.end(),
                                 [](const plan::Skipped& k) { return k.reason.rfind("s001 does not run", 0) == 0; });
        for (int mth = 0; mth < kMethods; ++mth) {
          int blocked = 0;
          replayApproaches(fs, plans[mth].order, m, Eigen::Vector3d::Zero(), ho.approach, &blocked);
          acc[mth].path += plans[mth].path_length_m;
          acc[mth].time += plans[mth].time_s;
          acc[mth].ms += plans[mth].planning_ms;
          acc[mth].blocked += blocked;
          acc[mth].n += static_cast<int>(plans[mth].order.size());
        }
        // Heuristic against exact where Held-Karp runs.
        if (plans[0].method == "held-karp" && plans[0].order.size() >= 3) {
          plan::PlanOptions h;
          h.exact_max_fruits = 0;
          gap_sum += plan::planPicking(targets, h).path_length_m / plans[0].path_length_m - 1;
          ++gap_n;
        }
      }
      // Map: fast against plain, fresh maps, same frame.
      if (n == 20) {
        map::ObstacleMap fast, plainm;
        std::vector<Sphere> spheres;
        for (const auto& f : fruits) spheres.push_back({*f.center_m, f.radius_m});
        const auto sf = fast.insert(*r.frame.cloud, r.frame.intrinsics, Pose::Identity(), spheres);
        const auto sp = plainm.insertPlain(*r.frame.cloud, Pose::Identity(), spheres);
        auto key = [](const Eigen::Vector3d& p) {
          return std::to_string(std::lround(p.x() * 100)) + "," + std::to_string(std::lround(p.y() * 100)) + "," +
                 std::to_string(std::lround(p.z() * 100));
        };
        std::set<std::string> a, b;
        for (const auto& p : fast.occupiedCenters()) a.insert(key(p));
        for (const auto& p : plainm.occupiedCenters()) b.insert(key(p));
        size_t both = 0;
        for (const auto& x : b) both += a.count(x);
        map_fast_ms += sf.ms, map_plain_ms += sp.ms;
        agree_sum += b.empty() ? 1 : double(both) / b.size();
        extra_sum += a.empty() ? 0 : double(a.size() - both) / a.size();
        ++map_n;
      }
    }
    for (int mth = 0; mth < kMethods; ++mth) {
      if (mth == 2 && s001_ran < trees) {  // s001 does not run on every tree of this size
        std::printf("| %d | %s | n/a: over %d fruits on %d of %d trees | | | | | |\n", n, names[mth],
                    plan::PlanOptions{}.s001_max_fruits, trees - s001_ran, trees);
        continue;
      }
      std::printf("| %d | %s | %.1f | %.2f | %.1f | %.2f | %.3f | %+.1f %% |\n", n, names[mth],
                  double(acc[mth].n) / trees, acc[mth].path / trees, acc[mth].time / trees, acc[mth].blocked / trees,
                  acc[mth].ms / trees, 100 * (acc[mth].path / acc[1].path - 1));
    }
  }
  std::printf("\nHeuristic (NN + 2-opt + Or-opt) against Held-Karp where it runs: mean gap %.2f %% over %d trees.\n",
              100 * gap_sum / std::max(1, gap_n), gap_n);
  std::printf(
      "\n## Obstacle map, 640x480 frame, 1 cm voxels, 2 m range (%d frames)\n\n| insertion | ms per frame | occupied "
      "voxels of plain found | extra voxels |\n|---|---|---|---|\n",
      map_n);
  std::printf(
      "| fast (Pomona) | %.1f | %.1f %% | %.1f %% |\n| plain insertPointCloud | %.1f | 100 %% | 0 %% |\n\nSpeed-up "
      "%.1fx.\n",
      map_fast_ms / map_n, 100 * agree_sum / map_n, 100 * extra_sum / map_n, map_plain_ms / map_n,
      map_plain_ms / map_fast_ms);
  if (leafy_trees > 0) runLeafy(leafy_trees, seed, false), runLeafy(leafy_trees, seed, true);
  return 0;
}
