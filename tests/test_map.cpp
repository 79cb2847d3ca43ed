// map/: the obstacle octree from organized clouds: occupancy, free-space clearing, fruit
// carving, several frames with poses, fast insertion against OctoMap's own, save/load, bad input.
#include <gtest/gtest.h>

#include <set>

#include "pomona/error.hpp"
#include "pomona/map/obstacle_map.hpp"
#include "pomona/sim/render.hpp"
#include "scene_util.hpp"
#include "test_util.hpp"

using namespace pomona;

namespace {

struct KeyLess {
  bool operator()(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  }
};

std::set<Eigen::Vector3d, KeyLess> asSet(const std::vector<Eigen::Vector3d>& v, double res) {
  std::set<Eigen::Vector3d, KeyLess> s;
  for (const auto& p : v) s.insert((p / res).array().round().matrix() * res);
  return s;
}

}  // namespace

TEST(ObstacleMap, WallIsOccupiedAndSpaceBeforeItFree) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  s.background_z = 1.0;  // a wall 1 m ahead
  const OrganizedCloud cloud = s.render(K);
  map::ObstacleMap m;
  const auto st = m.insert(cloud, K, Pose::Identity());
  EXPECT_GT(st.points_used, 1000u);
  EXPECT_TRUE(m.isOccupied({0, 0, 1.0}));
  EXPECT_FALSE(m.isOccupied({0, 0, 0.5}));
  EXPECT_GT(m.numOccupied(), 1000u);
  EXPECT_DOUBLE_EQ(m.resolution(), 0.01);
}

TEST(ObstacleMap, FruitsAreCarvedOut) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  const Eigen::Vector3d c(0, 0, 0.8);
  s.balls.push_back({c, 0.04});
  s.background_z = 1.5;
  const OrganizedCloud cloud = s.render(K);
  map::ObstacleMap with, without;
  with.insert(cloud, K, Pose::Identity());
  without.insert(cloud, K, Pose::Identity(), {{c, 0.04}});
  EXPECT_GT(with.occupiedIn(c - Eigen::Vector3d::Constant(0.06), c + Eigen::Vector3d::Constant(0.06)).centers_m.size(), 20u);
  EXPECT_EQ(without.occupiedIn(c - Eigen::Vector3d::Constant(0.06), c + Eigen::Vector3d::Constant(0.06)).centers_m.size(), 0u);
}

TEST(ObstacleMap, SecondViewClearsWhatTheFirstSawAsOccupied) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene wall;
  wall.background_z = 1.0;
  map::ObstacleMap m;
  m.insert(wall.render(K), K, Pose::Identity());
  ASSERT_TRUE(m.isOccupied({0, 0, 1.0}));
  // The wall is gone: a later frame (camera moved 0.2 m back) sees through to 1.7 m.
  test::AnalyticScene far;
  far.background_z = 1.905;
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(0, 0, -0.2);
  for (int k = 0; k < 3; ++k) m.insert(far.render(K), K, T);
  EXPECT_FALSE(m.isOccupied({0, 0, 1.0}));
  EXPECT_TRUE(m.isOccupied({0, 0, 1.705}));
}

TEST(ObstacleMap, FastInsertionAgreesWithPlainInsertion) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = 11;
  so.n_apples = 15;
  const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, 11);
  map::ObstacleMap fast, plain;
  fast.insert(*r.frame.cloud, r.frame.intrinsics, Pose::Identity());
  plain.insertPlain(*r.frame.cloud, Pose::Identity());
  const auto a = asSet(fast.occupiedCenters(), 0.01), b = asSet(plain.occupiedCenters(), 0.01);
  size_t both = 0;
  for (const auto& p : b) both += a.count(p);
  ASSERT_GT(b.size(), 1000u);
  EXPECT_GE(double(both) / b.size(), 0.95);  // plain's occupied voxels found by the fast path
  EXPECT_GE(double(both) / a.size(), 0.95);  // and little extra
}

TEST(ObstacleMap, SaveLoadAndBadInput) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  s.background_z = 1.0;
  map::ObstacleMap m;
  m.insert(s.render(K), K, Pose::Identity());
  const std::string dir = test::scratch("octree");
  m.save(dir + "/map.ot");
  const map::ObstacleMap back = map::ObstacleMap::load(dir + "/map.ot");
  EXPECT_EQ(back.numOccupied(), m.numOccupied());
  EXPECT_TRUE(back.isOccupied({0, 0, 1.0}));
  test::writeBytes(dir + "/junk.ot", "not an octree");
  EXPECT_THROW(map::ObstacleMap::load(dir + "/junk.ot"), Error);
  EXPECT_THROW(map::ObstacleMap::load(dir + "/none.ot"), Error);
  map::ObstacleMapOptions bad;
  bad.resolution_m = 0;
  try {
    map::ObstacleMap x(bad);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("resolution"), std::string::npos);
  }
  bad.resolution_m = -0.01;
  EXPECT_THROW(map::ObstacleMap{bad}, Error);
  OrganizedCloud broken;
  broken.width = 10, broken.height = 10;
  EXPECT_THROW(m.insert(broken, K, Pose::Identity()), Error);
  EXPECT_THROW(m.insert(s.render(K), test::testIntrinsics(640, 480), Pose::Identity()), Error);
  // An all-NaN cloud changes nothing.
  OrganizedCloud nan = test::AnalyticScene{}.render(K);
  const size_t before = m.numOccupied();
  m.insert(nan, K, Pose::Identity());
  EXPECT_EQ(m.numOccupied(), before);
}
