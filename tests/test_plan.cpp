// plan/: corridor checks, the picking planner (exact, heuristic, precedence, skips) and the
// baselines, on hand-made and generated fruit sets.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>

#include "pomona/error.hpp"
#include "pomona/harvest.hpp"
#include "pomona/plan/approach.hpp"
#include "pomona/plan/pick_planner.hpp"
#include "pomona/sim/render.hpp"
#include "scene_util.hpp"
#include "pomona/io/arm_io.hpp"
#include "test_util.hpp"

using namespace pomona;
using namespace pomona::plan;

namespace {

std::vector<PickTarget> randomTargets(int n, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5), z(0.6, 1.2);
  std::vector<PickTarget> t(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    t[static_cast<size_t>(i)].id = "f" + std::to_string(i);
    t[static_cast<size_t>(i)].position_m = {u(g), u(g), z(g)};
    t[static_cast<size_t>(i)].pixel = {300 + 600 * t[static_cast<size_t>(i)].position_m.x(),
                                       240 + 600 * t[static_cast<size_t>(i)].position_m.y()};
  }
  return t;
}

}  // namespace

TEST(Approach, ClearBlockedByVoxelsAndByFruit) {
  const FruitSphere f{"a", {0, 0, 1}, 0.04};
  // Nothing around: the camera ray is clear.
  ApproachResult r = checkApproach(f, {}, {}, 0.01, Eigen::Vector3d::Zero());
  EXPECT_TRUE(r.clear);
  EXPECT_NEAR(r.direction.z(), 1, 1e-9);
  EXPECT_NEAR(r.pregrasp_m.z(), 1 - 0.04 - 0.15, 1e-9);
  // A branch voxel on the axis: another direction of the cone is clear.
  std::vector<Eigen::Vector3d> vox = {{0, 0, 0.9}};
  r = checkApproach(f, {}, vox, 0.01, Eigen::Vector3d::Zero());
  EXPECT_TRUE(r.clear);
  EXPECT_GT(1 - r.direction.z(), 1e-3);
  // A wall of voxels in front: nothing is clear, voxels are reported.
  vox.clear();
  for (double x = -0.3; x <= 0.3; x += 0.01)
    for (double y = -0.3; y <= 0.3; y += 0.01) vox.emplace_back(x, y, 0.9);
  r = checkApproach(f, {}, vox, 0.01, Eigen::Vector3d::Zero());
  EXPECT_FALSE(r.clear);
  EXPECT_GT(r.blocking_voxels, 0);
  EXPECT_FALSE(r.blocked_by_fruits_only);
  // Another apple right in front: blocked by that fruit only, it is named.
  ApproachOptions narrow;
  narrow.cone_half_angle_rad = 0.05;
  r = checkApproach(f, {{"b", {0, 0, 0.9}, 0.04}}, {}, 0.01, Eigen::Vector3d::Zero(), narrow);
  EXPECT_FALSE(r.clear);
  EXPECT_TRUE(r.blocked_by_fruits_only);
  ASSERT_EQ(r.fruit_only_blockers.size(), 1u);
  EXPECT_EQ(r.fruit_only_blockers[0], "b");
  // An arm-side axis is used instead of the camera ray.
  ApproachOptions side;
  side.axis = Eigen::Vector3d(1, 0, 0);
  side.rings = 0;
  r = checkApproach(f, {}, {}, 0.01, Eigen::Vector3d::Zero(), side);
  EXPECT_NEAR(r.direction.x(), 1, 1e-9);
  EXPECT_THROW(checkApproach({"n", {0, 0, std::nan("")}, 0.04}, {}, {}, 0.01, Eigen::Vector3d::Zero()), Error);
}

// Issue 13: leaves cost, branches block, and the result says which.
TEST(Approach, LeavesCostBranchesBlock) {
  const FruitSphere f{"a", {0, 0, 1}, 0.04};
  ApproachOptions axis_only;
  axis_only.rings = 0;
  // A leaf (5 x 3 voxels) across the axis: passable, at a cost.
  std::vector<Eigen::Vector3d> leaf;
  for (int i = -2; i <= 2; ++i)
    for (int j = -1; j <= 1; ++j) leaf.emplace_back(0.01 * i, 0.01 * j, 0.9);
  ApproachResult r =
      checkApproach(f, {}, leaf, 0.01, Eigen::Vector3d::Zero(), axis_only, std::vector<bool>(leaf.size(), true));
  EXPECT_TRUE(r.clear);
  EXPECT_EQ(r.leaf_voxels, 15);
  EXPECT_EQ(r.blocked_by, Blocker::none);
  // The same voxels as a branch: blocked, by a branch.
  r = checkApproach(f, {}, leaf, 0.01, Eigen::Vector3d::Zero(), axis_only, std::vector<bool>(leaf.size(), false));
  EXPECT_FALSE(r.clear);
  EXPECT_EQ(r.blocked_by, Blocker::branch);
  // Leaves beyond the budget: blocked, by leaves.
  ApproachOptions strict = axis_only;
  strict.leaf_budget_voxels = 10;
  r = checkApproach(f, {}, leaf, 0.01, Eigen::Vector3d::Zero(), strict, std::vector<bool>(leaf.size(), true));
  EXPECT_FALSE(r.clear);
  EXPECT_EQ(r.blocked_by, Blocker::leaves);
  // With the cone: the cheapest clear direction avoids the leaf.
  r = checkApproach(f, {}, leaf, 0.01, Eigen::Vector3d::Zero(), {}, std::vector<bool>(leaf.size(), true));
  EXPECT_TRUE(r.clear);
  EXPECT_EQ(r.leaf_voxels, 0);
  // A fruit in front: blocked by a fruit.
  r = checkApproach(f, {{"b", {0, 0, 0.9}, 0.04}}, {}, 0.01, Eigen::Vector3d::Zero(), axis_only);
  EXPECT_EQ(r.blocked_by, Blocker::fruit);
  EXPECT_EQ(toString(Blocker::leaves), "leaves");
  EXPECT_THROW(checkApproach(f, {}, leaf, 0.01, Eigen::Vector3d::Zero(), {}, {true}), Error);
}

TEST(Approach, CorridorCountsAndClearancesMatchEveryVoxelChecked) {
  // corridorVoxels leaves out voxels that cannot change a direction's count or nearest (their
  // distance to the region every corridor lies in): its counts and clearances must be those of
  // every voxel against every direction's segment, for sparse and dense voxels around the fruit,
  // in front of it and behind, with wide and narrow cones.
  for (unsigned seed = 0; seed < 12; ++seed) {
    std::mt19937 g(seed);
    std::uniform_real_distribution<double> u(-0.3, 0.3), w(0, 1);
    const FruitSphere f{"a", {0.05 * u(g), 0.05 * u(g), 0.8}, 0.035 + 0.01 * w(g)};
    ApproachOptions o;
    o.cone_half_angle_rad = seed % 3 == 0 ? 0.2 : (seed % 3 == 1 ? 0.6 : 1.2);
    const double voxel = 0.01;
    std::vector<Eigen::Vector3d> voxels;
    std::vector<bool> soft;
    const int n = seed % 2 ? 40 : 3000;
    for (int i = 0; i < n; ++i) {
      voxels.push_back(f.center_m + Eigen::Vector3d(u(g), u(g), u(g)));
      soft.push_back(w(g) < 0.5);
    }
    const CorridorVoxels c = corridorVoxels(f, voxels, voxel, Eigen::Vector3d::Zero(), o, soft);
    const double vr = o.voxel_inflation * voxel, reach = vr + o.gripper_radius_m;
    for (size_t j = 0; j < c.directions.size(); ++j) {
      const Eigen::Vector3d& d = c.directions[j];
      const Eigen::Vector3d surface = f.center_m - d * f.radius_m, pre = surface - d * o.standoff_m;
      int rigid = 0, leaf = 0;
      double nearest = std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < voxels.size(); ++i) {
        if ((voxels[i] - f.center_m).norm() < f.radius_m + vr) continue;  // the fruit's own surface
        const Eigen::Vector3d q = voxels[i] - pre, e = surface - pre;
        const double t = std::clamp(q.dot(e) / e.squaredNorm(), 0.0, 1.0);
        const double dist = (q - t * e).norm();
        if (soft[i]) {
          leaf += dist < reach;
        } else {
          rigid += dist < reach;
          nearest = std::min(nearest, dist);
        }
      }
      EXPECT_EQ(c.n_rigid[j], rigid) << "seed " << seed << " direction " << j;
      EXPECT_EQ(c.n_leaf[j], leaf) << "seed " << seed << " direction " << j;
      EXPECT_NEAR(c.rigid_clearance_m[j], nearest - reach, 1e-9) << "seed " << seed << " direction " << j;
    }
  }
}

// Issue 13: in a leafy tree (leaves clustered at the fruit), leaves no longer stop the picks
// that branches do not; with every voxel rigid, as before, many are skipped.
TEST(Harvest, LeafyTreeIsPlannedThroughLeaves) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = 77;
  so.n_apples = 10;
  so.max_occlusion = 0.6;
  so.leaves_per_apple = 14;
  so.artefacts.canopy_leaves_per_apple = 6;
  so.n_branches = 8;
  const sim::Scene scene = sim::generateScene(so, cam);
  ASSERT_GE(scene.leaves.size(), 150u);
  const sim::Rendered r = sim::render(scene, cam, so.seed);
  std::vector<Fruit> fruits;
  for (const auto& t : r.truth) {
    if (t.visible_px < 50) continue;
    Fruit f;
    f.id = t.id, f.status = FruitStatus::ok, f.center_m = t.center_m, f.radius_m = t.radius_m,
    f.detection.box_px = t.box_px;
    fruits.push_back(f);
  }
  ASSERT_GE(fruits.size(), 6u);
  auto planned = [&](bool classify) {
    std::vector<Fruit> fs = fruits;
    HarvestOptions ho;
    ho.map.classify_leaves = classify;
    planHarvest(*r.frame.cloud, r.frame.intrinsics, fs, ho);
    int n = 0;
    for (const auto& f : fs) {
      EXPECT_FALSE(f.blocked_by.empty());
      EXPECT_TRUE(f.approach_dir_m.has_value());
      n += f.pick_rank >= 0;
    }
    return n;
  };
  const int with_kinds = planned(true), all_rigid = planned(false);
  EXPECT_GE(with_kinds, static_cast<int>(0.9 * fruits.size()));
  EXPECT_GT(with_kinds, all_rigid);
}

// Issue 13: paper s001's Q-learning route on its 10 x 10 grid: three fruits, as in the paper,
// all picked from the lower-right start, nearest first; too many fruits for its table: skipped
// with the reason.
TEST(Planner, S001QLearningBaseline) {
  std::vector<PickTarget> t(3);
  t[0].id = "far", t[0].position_m = {-0.4, -0.4, 1};  // upper left
  t[1].id = "mid", t[1].position_m = {0.0, 0.0, 1};
  t[2].id = "near", t[2].position_m = {0.4, 0.4, 1};  // lower right, next to the start
  const PickPlan p = planS001(t);
  EXPECT_EQ(p.method, "s001");
  ASSERT_EQ(p.order.size(), 3u) << (p.skipped.empty() ? "" : p.skipped[0].reason);
  EXPECT_EQ(p.order, (std::vector<int>{2, 1, 0}));
  EXPECT_GT(p.path_length_m, 0);
  PlanOptions small;
  small.s001_max_fruits = 2;
  const PickPlan none = planS001(t, small);
  EXPECT_TRUE(none.order.empty());
  ASSERT_EQ(none.skipped.size(), 3u);
  EXPECT_NE(none.skipped[0].reason.find("100 x 2^n"), std::string::npos);
  small.s001_episodes = 0;
  EXPECT_THROW(planS001(t, small), Error);
}

TEST(Planner, HeldKarpIsOptimalAndHeuristicClose) {
  double gap_sum = 0;
  for (unsigned s = 0; s < 10; ++s) {
    const auto t = randomTargets(9, s);
    const PickPlan exact = planPicking(t);
    EXPECT_EQ(exact.method, "held-karp");
    ASSERT_EQ(exact.order.size(), 9u);
    // Brute force over a smaller set checks exactness.
    if (s < 3) {
      auto small = randomTargets(7, 100 + s);
      std::vector<int> perm = {0, 1, 2, 3, 4, 5, 6};
      double best = 1e9;
      do best = std::min(best, pathLength(small, perm, Eigen::Vector3d::Zero()));
      while (std::next_permutation(perm.begin(), perm.end()));
      EXPECT_NEAR(planPicking(small).path_length_m, best, 1e-9);
    }
    PlanOptions h;
    h.exact_max_fruits = 0;  // force the heuristic
    const PickPlan heur = planPicking(t, h);
    EXPECT_EQ(heur.method, "nn+2opt+oropt");
    EXPECT_GE(heur.path_length_m, exact.path_length_m - 1e-9);
    gap_sum += heur.path_length_m / exact.path_length_m - 1;
  }
  EXPECT_LT(gap_sum / 10, 0.02);
}

TEST(Planner, PrecedenceAndSkips) {
  auto t = randomTargets(6, 5);
  t[1].pick_after = {4};  // 4 blocks 1's only corridor
  t[2].reachable = false;
  t[2].reason = "branch in the way";
  t[3].pick_after = {2};  // waits on an unreachable fruit
  t[5].position_m.x() = std::nan("");
  t[5].reachable = true;
  const PickPlan p = planPicking(t);
  EXPECT_TRUE(p.precedence_ok);
  EXPECT_EQ(p.order.size(), 3u);  // 0, 1, 4
  ASSERT_EQ(p.skipped.size(), 3u);
  auto pos = [&](int i) { return std::find(p.order.begin(), p.order.end(), i) - p.order.begin(); };
  EXPECT_LT(pos(4), pos(1));
  for (const auto& s : p.skipped) EXPECT_FALSE(s.reason.empty());
  // A precedence cycle: both skipped with a reason.
  auto c = randomTargets(3, 6);
  c[0].pick_after = {1};
  c[1].pick_after = {0};
  const PickPlan pc = planPicking(c);
  EXPECT_EQ(pc.order, std::vector<int>{2});
  EXPECT_EQ(pc.skipped.size(), 2u);
  // Heuristic path also keeps precedence.
  auto big = randomTargets(40, 7);
  for (int i = 1; i < 40; i += 3) big[static_cast<size_t>(i)].pick_after = {i - 1};
  EXPECT_TRUE(planPicking(big).precedence_ok);
}

TEST(Planner, BaselinesAndEdgeCases) {
  const auto t = randomTargets(30, 8);
  const PickPlan ours = planPicking(t), s002 = planS002(t), seq = planSequential(t), rnd = planRandom(t);
  for (const PickPlan* p : {&ours, &s002, &seq, &rnd}) {
    EXPECT_EQ(p->order.size(), 30u) << p->method;
    EXPECT_NEAR(p->time_s, p->path_length_m / 0.1, 1e-9);
  }
  EXPECT_LT(ours.path_length_m, s002.path_length_m);
  EXPECT_LT(ours.path_length_m, rnd.path_length_m);
  EXPECT_TRUE(planPicking({}).order.empty());
  auto one = randomTargets(1, 9);
  EXPECT_EQ(planPicking(one).order, std::vector<int>{0});
  auto dup = randomTargets(2, 9);
  dup[1].id = dup[0].id;
  EXPECT_THROW(planPicking(dup), Error);
  auto bad = randomTargets(2, 9);
  bad[0].pick_after = {7};
  EXPECT_THROW(planPicking(bad), Error);
  PlanOptions slow;
  slow.speed_m_s = 0;
  EXPECT_THROW(planPicking(one, slow), Error);
  auto none = randomTargets(3, 9);
  for (auto& x : none) x.reachable = false;
  const PickPlan pn = planPicking(none);
  EXPECT_TRUE(pn.order.empty());
  EXPECT_EQ(pn.skipped.size(), 3u);
}

TEST(Harvest, FillsClustersRanksAndCorridors) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  s.background_z = 1.6;
  std::vector<Fruit> fruits;
  const std::vector<Eigen::Vector3d> centres = {{0, 0, 0.8}, {0.09, 0, 0.8}, {0, 0.09, 0.8}, {-0.3, -0.2, 1.0}};
  for (size_t i = 0; i < centres.size(); ++i) {
    s.balls.push_back({centres[i], 0.04});
    Fruit f;
    f.id = "f" + std::to_string(i);
    f.status = FruitStatus::ok;
    f.center_m = centres[i];
    f.radius_m = 0.04;
    fruits.push_back(f);
  }
  Fruit missing;
  missing.id = "nofit";
  missing.status = FruitStatus::too_few_points;
  fruits.push_back(missing);
  const HarvestPlan h = planHarvest(s.render(K), K, fruits);
  EXPECT_EQ(h.plan.order.size(), 4u);
  EXPECT_EQ(h.blocked_chosen, 0);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_GE(fruits[i].pick_rank, 0);
    ASSERT_TRUE(fruits[i].approach_clear.has_value());
    EXPECT_TRUE(*fruits[i].approach_clear);
  }
  EXPECT_EQ(fruits[4].pick_rank, -1);
  EXPECT_FALSE(fruits[4].approach_clear.has_value());
  // No fruits at all: an empty plan, not an error.
  std::vector<Fruit> empty;
  EXPECT_TRUE(planHarvest(s.render(K), K, empty).plan.order.empty());
}

// ---- Cartesian arm adapter (plan/cartesian_arm.hpp, io/arm_io.hpp) ------------------------

TEST(CartesianArm, LeastSquaresRecoversEachAxisAndReportsResiduals) {
  std::mt19937 rng(3);
  std::normal_distribution<double> ruler(0, 0.0003);
  plan::CartesianArm arm;
  const double k[3] = {80000, 80000, 400000}, off[3] = {-2400, 1600, -40000};
  for (size_t a = 0; a < 3; ++a) {
    std::vector<plan::AxisSample> s;
    for (int i = 0; i <= 20; ++i) {
      const double p = 0.1 + 0.6 * i / 20.0;
      s.push_back({p + ruler(rng), std::round(k[a] * p + off[a])});
    }
    arm.axes[a] = plan::fitAxisModel(std::string(1, "xyz"[a]), s);
    EXPECT_NEAR(arm.axes[a].steps_per_m / k[a], 1, 2e-3);
    EXPECT_NEAR(arm.axes[a].offset_steps, off[a], 0.004 * k[a]);
    // Ruler noise of 0.3 mm shows as ~0.3 mm of residual.
    EXPECT_NEAR(arm.axes[a].rmsResidualM(), 0.0003, 0.00015);
    EXPECT_NEAR(arm.axes[a].min_m, 0.1, 0.002);  // workspace = the measured range
  }
  const auto steps = arm.toSteps({0.4, 0.4, 0.4});
  EXPECT_NEAR(static_cast<double>(steps[2]), 400000 * 0.4 - 40000, 0.004 * 400000);
  try {
    arm.toSteps({0.4, 0.75, 0.4});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the arm's y range"), std::string::npos) << e.what();
  }
  EXPECT_THROW(arm.toSteps({std::nan(""), 0.4, 0.4}), Error);
  EXPECT_THROW(plan::fitAxisModel("x", {{0.1, 100}}), Error);
  EXPECT_THROW(plan::fitAxisModel("x", {{0.1, 100}, {0.1, 120}}), Error);  // one position only
  EXPECT_THROW(plan::fitAxisModel("x", {{0.1, 100}, {0.2, 100}}), Error);  // steps never change
}

TEST(CartesianArm, FilesRoundTripAndBadRowsNameTheLine) {
  const std::string d = test::scratch("arm");
  const auto samples = io::readAxisPairsCsv(test::sourcePath("calib/arm_pairs_example.csv"));
  plan::CartesianArm arm;
  for (size_t a = 0; a < 3; ++a) arm.axes[a] = plan::fitAxisModel(std::string(1, "xyz"[a]), samples[a]);
  io::writeCartesianArmYaml(d + "/arm.yaml", arm);
  const plan::CartesianArm back = io::readCartesianArmYaml(d + "/arm.yaml");
  for (size_t a = 0; a < 3; ++a) {
    EXPECT_EQ(back.axes[a].steps_per_m, arm.axes[a].steps_per_m);
    EXPECT_EQ(back.axes[a].max_m, arm.axes[a].max_m);
    EXPECT_EQ(back.axes[a].n_samples, 9);
  }
  // The shipped model is the fit of the shipped pairs.
  const plan::CartesianArm shipped = io::readCartesianArmYaml(test::sourcePath("calib/arm_axes_example.yaml"));
  EXPECT_NEAR(shipped.axes[0].steps_per_m, arm.axes[0].steps_per_m, 1e-6);
  auto expect = [&](const std::string& text, const std::string& needle) {
    test::writeBytes(d + "/p.csv", text);
    try {
      io::readAxisPairsCsv(d + "/p.csv");
      ADD_FAILURE() << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect("axis,mm,steps\n", "expected axis,position_mm,steps");
  expect("axis,position_mm,steps\nw,1,2\n", ":2: axis 'w' is not x, y or z");
  expect("axis,position_mm,steps\nx,1,2\nx,abc,2\n", ":3: field 2 ('abc') is not a finite number");
  expect("axis,position_mm,steps\nx,1\n", "expected 3 fields");
  test::writeBytes(d + "/bad.yaml", "%YAML:1.0\n---\nx:\n   steps_per_m: 0\n");
  EXPECT_THROW(io::readCartesianArmYaml(d + "/bad.yaml"), Error);
}
