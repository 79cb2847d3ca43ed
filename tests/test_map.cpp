// map/: the obstacle octree from organized clouds: occupancy, free-space clearing, fruit
// carving, several frames with poses, fast insertion against OctoMap's own, save/load, bad input.
#include <gtest/gtest.h>

#include <sstream>

#include <set>

#include "pomona/error.hpp"
#include "pomona/io/obstacle_map_file.hpp"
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

// A generated RealSense D415 tree (scene and noise from the same seed).
sim::Rendered renderTree(std::uint64_t seed, int n_apples) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = seed;
  so.n_apples = n_apples;
  return sim::render(sim::generateScene(so, cam), cam, seed);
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

// Issue 13: voxels of leaf-coloured pixels are soft, of bark-coloured, dark or colourless ones
// rigid; classification off makes everything rigid.
TEST(ObstacleMap, LeafVoxelsAreSoftEverythingElseRigid) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  s.background_z = 1.0;
  OrganizedCloud cloud = s.render(K);
  for (int y = 0; y < cloud.height; ++y)
    for (int x = 0; x < cloud.width; ++x) {
      auto& c = cloud.bgr[cloud.index(x, y)];
      if (x < cloud.width / 3)
        c = {50, 130, 60};  // leaf green (BGR)
      else if (x < 2 * cloud.width / 3)
        c = {48, 68, 96};  // bark brown
      else
        c = {6, 10, 8};  // deep shadow: colour says nothing
    }
  const double xl = K.ray({K.width / 6.0, K.height / 2.0}).x() / K.ray({K.width / 6.0, K.height / 2.0}).z();
  const double xr = K.ray({K.width / 2.0, K.height / 2.0}).x() / K.ray({K.width / 2.0, K.height / 2.0}).z();
  const double xs = K.ray({5 * K.width / 6.0, K.height / 2.0}).x() / K.ray({5 * K.width / 6.0, K.height / 2.0}).z();
  map::ObstacleMapOptions colour_only;
  colour_only.geometry_cue = false;  // the wall is far longer than a leaf: geometry would say rigid
  map::ObstacleMap m(colour_only);
  m.insert(cloud, K, Pose::Identity());
  ASSERT_TRUE(m.isOccupied({xl, 0, 1.0}));
  EXPECT_EQ(m.kindAt({xl, 0, 1.0}), map::VoxelKind::soft);
  map::ObstacleMap with_geometry;
  with_geometry.insert(cloud, K, Pose::Identity());
  EXPECT_EQ(with_geometry.kindAt({xl, 0, 1.0}), map::VoxelKind::rigid);
  EXPECT_EQ(m.kindAt({xr, 0, 1.0}), map::VoxelKind::rigid);
  EXPECT_EQ(m.kindAt({xs, 0, 1.0}), map::VoxelKind::rigid);
  const auto box = m.occupiedIn({-2, -2, 0.9}, {2, 2, 1.1});
  ASSERT_EQ(box.kinds.size(), box.centers_m.size());
  size_t soft = 0;
  for (auto k : box.kinds) soft += k == map::VoxelKind::soft;
  EXPECT_GT(soft, box.kinds.size() / 5);
  EXPECT_LT(soft, box.kinds.size() / 2);
  map::ObstacleMapOptions off;
  off.classify_leaves = false;
  map::ObstacleMap all_rigid(off);
  all_rigid.insert(cloud, K, Pose::Identity());
  EXPECT_EQ(all_rigid.kindAt({xl, 0, 1.0}), map::VoxelKind::rigid);
  cloud.bgr.clear();  // no colour at all
  map::ObstacleMap colourless(colour_only);
  colourless.insert(cloud, K, Pose::Identity());
  EXPECT_EQ(colourless.kindAt({xl, 0, 1.0}), map::VoxelKind::rigid);
  off.leaf_excess_green = 5;
  EXPECT_THROW(map::ObstacleMap bad(off), Error);
}

// Issue 13: geometry over colour. A leaf-green segment longer than any leaf (a coated wire, a
// mossy branch) is rigid, a leaf-sized green patch soft; without colour, geometry alone decides.
TEST(ObstacleMap, SegmentsLongerThanALeafAreRigid) {
  const Intrinsics K = test::testIntrinsics();  // f = 300 px: at 1 m, 30 px are 10 cm
  OrganizedCloud cloud;
  cloud.width = K.width, cloud.height = K.height;
  cloud.xyz.assign(static_cast<size_t>(K.width) * K.height, Eigen::Vector3f::Constant(std::nanf("")));
  cloud.bgr.assign(cloud.xyz.size(), {55, 125, 70});
  auto put = [&](int x, int y) {
    const Eigen::Vector3d p = K.unproject({double(x), double(y)}, 1.0);
    cloud.xyz[cloud.index(x, y)] = p.cast<float>();
  };
  for (int x = 5; x < K.width / 2; ++x) put(x, K.height / 4), put(x, K.height / 4 + 1);  // 52 cm long, 2 px thick
  for (int y = K.height / 2; y < K.height / 2 + 30; ++y)
    for (int x = 3 * K.width / 4 - 15; x < 3 * K.width / 4 + 15; ++x) put(x, y);  // a 10 cm leaf
  const Eigen::Vector3d on_line = K.unproject({K.width / 4.0, K.height / 4.0}, 1.0);
  const Eigen::Vector3d on_patch = K.unproject({3 * K.width / 4.0, K.height / 2.0 + 15}, 1.0);
  map::ObstacleMapOptions colour_only;
  colour_only.geometry_cue = false;
  map::ObstacleMap with, without(colour_only);
  with.insert(cloud, K, Pose::Identity());
  without.insert(cloud, K, Pose::Identity());
  ASSERT_TRUE(with.isOccupied(on_line));
  EXPECT_EQ(without.kindAt(on_line), map::VoxelKind::soft);
  EXPECT_EQ(with.kindAt(on_line), map::VoxelKind::rigid);
  EXPECT_EQ(with.kindAt(on_patch), map::VoxelKind::soft);
  cloud.bgr.clear();
  map::ObstacleMap colourless;
  colourless.insert(cloud, K, Pose::Identity());
  EXPECT_EQ(colourless.kindAt(on_line), map::VoxelKind::rigid);
  EXPECT_EQ(colourless.kindAt(on_patch), map::VoxelKind::soft);
  map::ObstacleMapOptions bad;
  bad.leaf_max_length_m = 0;
  EXPECT_THROW(map::ObstacleMap m(bad), Error);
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
  EXPECT_GT(with.occupiedIn(c - Eigen::Vector3d::Constant(0.06), c + Eigen::Vector3d::Constant(0.06)).centers_m.size(),
            20u);
  EXPECT_EQ(
      without.occupiedIn(c - Eigen::Vector3d::Constant(0.06), c + Eigen::Vector3d::Constant(0.06)).centers_m.size(),
      0u);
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
  const sim::Rendered r = renderTree(11, 15);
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

TEST(ObstacleMap, SameMapOnOneOrTwoThreadsAndOnAFinerFrame) {
  const sim::Rendered r = renderTree(12, 10);
  map::ObstacleMapOptions one, two;
  two.threads = 2;
  map::ObstacleMap a(one), b(two);
  const std::vector<Sphere> fruit{{r.truth[0].center_m, r.truth[0].radius_m}};
  for (int k = 0; k < 2; ++k) {  // the second insertion also casts free space through the first
    a.insert(*r.frame.cloud, r.frame.intrinsics, Pose::Identity(), fruit);
    b.insert(*r.frame.cloud, r.frame.intrinsics, Pose::Identity(), fruit);
  }
  const map::OccupiedVoxels va = a.occupiedIn(Eigen::Vector3d::Constant(-5), Eigen::Vector3d::Constant(5));
  const map::OccupiedVoxels vb = b.occupiedIn(Eigen::Vector3d::Constant(-5), Eigen::Vector3d::Constant(5));
  ASSERT_GT(va.centers_m.size(), 1000u);
  EXPECT_EQ(va.centers_m, vb.centers_m);
  EXPECT_EQ(va.kinds, vb.kinds);
  // 640x480 at 1 cm voxels and 2 m is read pixel by pixel; a 1280x720 D415 frame on a 2-pixel grid.
  EXPECT_EQ(a.pixelStride(r.frame.intrinsics), 1);
  Intrinsics hd = r.frame.intrinsics;
  hd.width = 1280, hd.height = 720, hd.fx = 923.1, hd.fy = 923.5;
  EXPECT_EQ(a.pixelStride(hd), 2);
  two.threads = 0;
  EXPECT_THROW(map::ObstacleMap{two}, Error);
}

TEST(ObstacleMap, SaveLoadAndBadInput) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  s.background_z = 1.0;
  map::ObstacleMap m;
  m.insert(s.render(K), K, Pose::Identity());
  const std::string dir = test::scratch("octree");
  io::writeObstacleMap(dir + "/map.ot", m);
  const map::ObstacleMap back = io::readObstacleMap(dir + "/map.ot");
  EXPECT_EQ(back.numOccupied(), m.numOccupied());
  EXPECT_TRUE(back.isOccupied({0, 0, 1.0}));
  test::writeBytes(dir + "/junk.ot", "not an octree");
  EXPECT_THROW(io::readObstacleMap(dir + "/junk.ot"), Error);
  EXPECT_THROW(io::readObstacleMap(dir + "/none.ot"), Error);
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

// Issue 10: the planner's one walk for every fruit's box gives exactly what a walk per box gives
// (voxels, kinds, order), for voxels at full depth, for pruned blocks (a solid cube inserted
// until OctoMap collapses it) cut by a box's faces, and for boxes off the key range or empty.
TEST(ObstacleMap, OneWalkForManyBoxesEqualsOneWalkPerBox) {
  const sim::Rendered r = renderTree(21, 12);
  map::ObstacleMap tree;
  tree.insert(*r.frame.cloud, r.frame.intrinsics, Pose::Identity());
  OrganizedCloud cube;  // an 8 cm solid cube of points at 1.2 m, 2.5 mm apart
  cube.width = 32 * 32, cube.height = 32;
  for (int i = 0; i < 32; ++i)
    for (int j = 0; j < 32; ++j)
      for (int k = 0; k < 32; ++k) cube.xyz.emplace_back(0.30f + 0.0025f * i, 0.10f + 0.0025f * j, 1.20f + 0.0025f * k);
  map::ObstacleMap solid;
  for (int n = 0; n < 6; ++n) solid.insertPlain(cube, Pose::Identity());
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes;
  for (const auto& a : r.truth) {
    const Eigen::Vector3d h = Eigen::Vector3d::Constant(a.radius_m + 0.15);
    boxes.push_back({a.center_m - h, a.center_m + h});
  }
  boxes.push_back({{0.313, 0.117, 1.213}, {0.347, 0.163, 1.251}});                        // cuts the cube's blocks
  boxes.push_back({{0.25, 0.05, 1.1}, {0.45, 0.25, 1.35}});                               // holds the whole cube
  boxes.push_back({Eigen::Vector3d::Constant(1e6), Eigen::Vector3d::Constant(1e6 + 1)});  // off the key range
  boxes.push_back({{5, 5, 5}, {5.1, 5.1, 5.1}});                                          // nothing there
  for (const map::ObstacleMap* m : {&tree, &solid}) {
    const std::vector<map::OccupiedVoxels> each = m->occupiedInEach(boxes);
    ASSERT_EQ(each.size(), boxes.size());
    size_t total = 0;
    for (size_t b = 0; b < boxes.size(); ++b) {
      const map::OccupiedVoxels one = m->occupiedIn(boxes[b].first, boxes[b].second);
      EXPECT_EQ(each[b].centers_m, one.centers_m) << "box " << b;
      EXPECT_EQ(each[b].kinds, one.kinds) << "box " << b;
      EXPECT_DOUBLE_EQ(each[b].resolution_m, one.resolution_m);
      total += one.centers_m.size();
    }
    EXPECT_GT(total, 500u);
  }
  EXPECT_TRUE(solid.occupiedInEach({}).empty());
  // More boxes than one walk's 64-box mask (the walk runs once per 64), of every size, over the
  // tree's free space and surfaces; and the same map after a write and read.
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> many;
  for (int k = 0; k < 150; ++k) {
    const auto& a = r.truth[static_cast<size_t>(k) % r.truth.size()];
    const Eigen::Vector3d c =
        a.center_m + Eigen::Vector3d(0.013 * (k % 7) - 0.04, 0.011 * (k % 5) - 0.02, -0.3 + 0.004 * k);
    const Eigen::Vector3d h = Eigen::Vector3d::Constant(0.005 + 0.002 * (k % 40));
    many.push_back({c - h, c + h});
  }
  std::stringstream stream;
  tree.write(stream, "tree");
  const map::ObstacleMap reread = map::ObstacleMap::read(stream, "tree");
  for (const map::ObstacleMap* m : {static_cast<const map::ObstacleMap*>(&tree), &reread}) {
    const std::vector<map::OccupiedVoxels> each = m->occupiedInEach(many);
    size_t total = 0;
    for (size_t b = 0; b < many.size(); ++b) {
      const map::OccupiedVoxels one = tree.occupiedIn(many[b].first, many[b].second);
      ASSERT_EQ(each[b].centers_m, one.centers_m) << "box " << b;
      ASSERT_EQ(each[b].kinds.size(), one.kinds.size()) << "box " << b;
      total += one.centers_m.size();
    }
    EXPECT_GT(total, 1000u);
  }
  // The cube cut by the first of its boxes: only voxel centres inside that box.
  const map::OccupiedVoxels cut = solid.occupiedIn(boxes[boxes.size() - 4].first, boxes[boxes.size() - 4].second);
  ASSERT_FALSE(cut.centers_m.empty());
  for (const auto& p : cut.centers_m)
    EXPECT_TRUE((p.array() >= boxes[boxes.size() - 4].first.array() - 0.005).all() &&
                (p.array() <= boxes[boxes.size() - 4].second.array() + 0.005).all());
}
