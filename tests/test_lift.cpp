// cloud/lift: which points of a box are the apple's.
#include <gtest/gtest.h>

#include "pomona/cloud/lift.hpp"
#include "scene_util.hpp"

using namespace pomona;

namespace {

Detection2D det(const Box& b) {
  Detection2D d;
  d.box_px = b;
  return d;
}

}  // namespace

TEST(Lift, SeparatesLeafAppleAndBackground) {
  const Intrinsics K = test::testIntrinsics();
  const Eigen::Vector3d c(0, 0, 0.8);
  test::AnalyticScene s;
  s.balls.push_back({c, 0.04});
  s.background_z = 1.6;
  s.patches.push_back({162, 100, 185, 140, 0.6});  // a leaf over the apple's right half
  const OrganizedCloud cloud = s.render(K, 0.001);
  const cloud::FruitPoints fp = cloud::liftDetection(cloud, det(test::sphereBox(K, c, 0.04)));
  ASSERT_EQ(fp.status, cloud::LiftStatus::ok) << fp.reason;
  ASSERT_GE(fp.surfaces.size(), 2u);
  // One window is the apple: every point of it on the sphere. (Which window is the apple is
  // the fit's decision; windows come best-filled first, here the leaf.)
  const cloud::SurfacePoints* apple = nullptr;
  for (const auto& w : fp.surfaces)
    if (w.near_m > 0.7 && w.near_m < 0.8) apple = &w;
  ASSERT_NE(apple, nullptr);
  ASSERT_GT(apple->points.size(), 100u);
  for (const auto& p : apple->points) EXPECT_NEAR((p - c).norm(), 0.04, 0.006);
  // Leaf and background are windows of their own; every point lies inside its window.
  bool leaf = false, background = false;
  for (const auto& w : fp.surfaces) {
    leaf |= std::abs(w.near_m - 0.6) < 0.01;
    background |= w.near_m > 1.55;
    for (const auto& p : w.points) EXPECT_TRUE(p.z() >= w.near_m && p.z() <= w.far_m);
  }
  EXPECT_TRUE(leaf);
  EXPECT_TRUE(background);
  EXPECT_EQ(fp.stride, 1);
  EXPECT_EQ(fp.n_points(), fp.allPoints().size());
}

TEST(Lift, IsolatedPixelsAreDropped) {
  const Intrinsics K = test::testIntrinsics();
  const Eigen::Vector3d c(0, 0, 0.8);
  test::AnalyticScene s;
  s.balls.push_back({c, 0.04});
  OrganizedCloud cloud = s.render(K);
  // Speckle: single pixels 2 cm in front of the apple.
  for (int y = 110; y < 130; y += 4)
    for (int x = 150; x < 170; x += 4) cloud.xyz[cloud.index(x, y)] *= 0.975f;
  const cloud::FruitPoints fp = cloud::liftDetection(cloud, det(test::sphereBox(K, c, 0.04)));
  ASSERT_EQ(fp.status, cloud::LiftStatus::ok);
  for (const auto& w : fp.surfaces)
    for (const auto& p : w.points) EXPECT_NEAR((p - c).norm(), 0.04, 0.002);
}

TEST(Lift, LargeBoxesAreSampledOnAStrideGrid) {
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  const Eigen::Vector3d c(0, 0, 0.35);  // near: ~140 px across
  test::AnalyticScene s;
  s.balls.push_back({c, 0.045});
  const OrganizedCloud cloud = s.render(K);
  cloud::LiftOptions o;
  o.max_candidates = 1000;
  const cloud::FruitPoints fp = cloud::liftDetection(cloud, det(test::sphereBox(K, c, 0.045)), o);
  ASSERT_EQ(fp.status, cloud::LiftStatus::ok);
  EXPECT_GT(fp.stride, 1);
  EXPECT_LE(fp.n_box_pixels, 1300);
  EXPECT_GT(fp.n_points(), 500u);
}

TEST(Lift, EveryStatus) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  s.balls.push_back({{0, 0, 0.8}, 0.04});
  const OrganizedCloud cloud = s.render(K);
  EXPECT_EQ(cloud::liftDetection(cloud, det({50, 50, 40, 60})).status, cloud::LiftStatus::invalid_box);
  EXPECT_EQ(cloud::liftDetection(cloud, det({std::nan(""), 0, 10, 10})).status, cloud::LiftStatus::invalid_box);
  const auto out = cloud::liftDetection(cloud, det({400, 300, 450, 350}));
  EXPECT_EQ(out.status, cloud::LiftStatus::out_of_image);
  EXPECT_NE(out.reason.find("320x240"), std::string::npos) << out.reason;
  EXPECT_EQ(cloud::liftDetection(cloud, det({0, 0, 30, 30})).status, cloud::LiftStatus::no_valid_depth);
  OrganizedCloud nan_cloud = cloud;
  for (auto& p : nan_cloud.xyz) p.setConstant(std::nanf(""));
  EXPECT_EQ(cloud::liftDetection(nan_cloud, det({140, 100, 180, 140})).status, cloud::LiftStatus::no_valid_depth);
  // A box grazing the apple's edge: a handful of points only.
  const auto few = cloud::liftDetection(cloud, det({173, 118, 177, 122}));
  EXPECT_EQ(few.status, cloud::LiftStatus::too_few_points);
  EXPECT_FALSE(few.reason.empty());
  cloud::LiftOptions bad;
  bad.max_surfaces = 0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("max_surfaces"), std::string::npos);
  EXPECT_TRUE(cloud::LiftOptions{}.IsValid(&why));
}
