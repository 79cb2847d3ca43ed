// Planning and mapping benchmark on generated trees: picking path length, time at 100 mm/s,
// blocked approaches chosen and planning time for Pomona's planner and the baselines
// (paper s002, sequential scan order, random); obstacle-map insertion time and occupied-voxel
// agreement, fast insertion against OctoMap's plain insertPointCloud. Prints markdown.
//
//   bench_plan [--trees N] [--seed S]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "pomona/harvest.hpp"
#include "pomona/sim/render.hpp"

using namespace pomona;

namespace {

struct Acc {
  double path = 0, time = 0, ms = 0, blocked = 0, blocked_avoidable = 0;
  int n = 0;
};

}  // namespace

int main(int argc, char** argv) {
  int trees = 8;
  std::uint64_t seed = 3000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--trees")) trees = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--seed")) seed = std::strtoull(argv[i + 1], nullptr, 10);
  }
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  const int sizes[] = {5, 10, 12, 20, 40, 60};
  const char* names[] = {"pomona", "s002", "sequential", "random"};
  std::printf("# Planning benchmark\n\n%d generated trees per size (realsense-d415 frames, seeds %llu..), truth "
              "apples as fruits, obstacles from the rendered cloud.\n\n",
              trees, static_cast<unsigned long long>(seed));
  std::printf("| apples | method | planned | path m | time s @100 mm/s | blocked picks | planning ms | vs s002 |\n|---|---|---|---|---|---|---|---|\n");
  double map_fast_ms = 0, map_plain_ms = 0, agree_sum = 0, extra_sum = 0;
  int map_n = 0;
  double gap_sum = 0;
  int gap_n = 0;
  for (int n : sizes) {
    Acc acc[4];
    for (int k = 0; k < trees; ++k) {
      sim::SceneOptions so;
      so.seed = seed + static_cast<std::uint64_t>(100 * n + k);
      so.n_apples = n;
      so.min_distance_m = 0.5, so.max_distance_m = 1.3;
      so.max_occlusion = 0.5;
      so.n_branches = 8;
      const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
      std::vector<Fruit> fruits;
      for (const auto& t : r.truth) {
        if (t.visible_px < 50) continue;
        Fruit f;
        f.id = t.id;
        f.status = "ok";
        f.center_m = t.center_m;
        f.radius_m = t.radius_m;
        f.detection.box_px = t.box_px;
        fruits.push_back(f);
      }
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
        const plan::PickPlan plans[4] = {plan::planPicking(targets), plan::planS002(targets), plan::planSequential(targets),
                                         plan::planRandom(targets)};
        for (int mth = 0; mth < 4; ++mth) {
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
        std::vector<fit::Sphere> spheres;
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
    for (int mth = 0; mth < 4; ++mth)
      std::printf("| %d | %s | %.1f | %.2f | %.1f | %.2f | %.3f | %+.1f %% |\n", n, names[mth], double(acc[mth].n) / trees,
                  acc[mth].path / trees, acc[mth].time / trees, acc[mth].blocked / trees, acc[mth].ms / trees,
                  100 * (acc[mth].path / acc[1].path - 1));
  }
  std::printf("\nHeuristic (NN + 2-opt + Or-opt) against Held-Karp where it runs: mean gap %.2f %% over %d trees.\n", 100 * gap_sum / std::max(1, gap_n), gap_n);
  std::printf("\n## Obstacle map, 640x480 frame, 1 cm voxels, 2 m range (%d frames)\n\n| insertion | ms per frame | occupied voxels of plain found | extra voxels |\n|---|---|---|---|\n", map_n);
  std::printf("| fast (Pomona) | %.1f | %.1f %% | %.1f %% |\n| plain insertPointCloud | %.1f | 100 %% | 0 %% |\n\nSpeed-up %.1fx.\n",
              map_fast_ms / map_n, 100 * agree_sum / map_n, 100 * extra_sum / map_n, map_plain_ms / map_n, map_plain_ms / map_fast_ms);
  return 0;
}
