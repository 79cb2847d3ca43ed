// pipeline: detections + organized cloud -> fruits, on generated scenes with known truth.
#include <gtest/gtest.h>

#include <cmath>

#include "pomona/error.hpp"
#include "pomona/localize.hpp"
#include "pomona/sim/render.hpp"
#include "scene_util.hpp"

using namespace pomona;

namespace {

struct Errors {
  Eigen::Vector3d sq = Eigen::Vector3d::Zero();
  double diam_abs = 0;
  int n = 0, covered = 0, failed = 0;
};

Errors runScenes(const std::string& camera, std::uint64_t seed0, int scenes, double zmin, double zmax,
                 double max_occlusion) {
  const sim::CameraModel cam = sim::cameraModel(camera);
  LocalizeOptions lo;
  lo.fit.depth_noise = {0.0008, 0.0, sim::depthSigma(cam, 1.0)};
  Errors e;
  for (int k = 0; k < scenes; ++k) {
    sim::SceneOptions so;
    so.seed = seed0 + static_cast<std::uint64_t>(k);
    so.n_apples = 12;
    so.min_distance_m = zmin, so.max_distance_m = zmax, so.max_occlusion = max_occlusion;
    const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
    for (const auto& t : r.truth) {
      // Inside the target envelope: leaf cover measured on the pixels.
      if (t.visible_px < 50 || 1 - t.visible_fraction > max_occlusion) continue;
      Detection2D d;
      d.box_px = t.box_px;
      d.id = t.id;
      const Fruit f = localizeFruit(*r.frame.cloud, r.frame.intrinsics, d, lo);
      if (!f.center_m) {
        ++e.failed;
        continue;
      }
      const Eigen::Vector3d err = *f.center_m - t.center_m;
      e.sq += err.cwiseAbs2();
      e.diam_abs += std::abs(2 * (f.radius_m - t.radius_m));
      e.covered += (err.cwiseAbs().array() <= 3 * f.center_sigma_m.array()).all();
      ++e.n;
    }
  }
  return e;
}

}  // namespace

TEST(Localize, RealSenseTargetEnvelopeWithinTwoMillimetres) {
  const Errors e = runScenes("realsense-d415", 500, 4, 0.4, 1.2, 0.6);
  ASSERT_GE(e.n, 25);
  const Eigen::Vector3d rmse = (e.sq / e.n).cwiseSqrt();
  EXPECT_LT(rmse.maxCoeff(), 0.002) << rmse.transpose();
  EXPECT_LT(e.diam_abs / e.n, 0.002);
  EXPECT_GE(e.covered, e.n * 9 / 10);
  EXPECT_LE(e.failed, e.n / 10);
}

TEST(Localize, TimeOfFlightNearRange) {
  const Errors e = runScenes("azure-kinect", 600, 2, 0.4, 0.9, 0.5);
  ASSERT_GE(e.n, 10);
  EXPECT_LT((e.sq / e.n).cwiseSqrt().maxCoeff(), 0.002);
}

TEST(Localize, IdsStatusesAndBadDetections) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  const Eigen::Vector3d c(0.02, 0, 0.8);
  s.balls.push_back({c, 0.04});
  s.background_z = 1.5;
  const OrganizedCloud cloud = s.render(K, 0.001);
  std::vector<Detection2D> dets(6);
  dets[5].box_px = {10, 10, 40, 40};      // a box on the flat background: no apple there
  dets[0].box_px = test::sphereBox(K, c, 0.04);
  dets[0].id = "apple-7";
  dets[1].box_px = {10, 10, 5, 5};        // inverted
  dets[2].box_px = {500, 500, 520, 520};  // outside the image
  dets[3].box_px = {0, 0, 0, 0};          // empty
  dets[4].box_px = {std::nan(""), 1, 2, 3};
  const std::vector<Fruit> fruits = localizeFruits(cloud, K, dets);
  ASSERT_EQ(fruits.size(), 6u);
  EXPECT_EQ(fruits[0].id, "apple-7");
  ASSERT_EQ(fruits[0].status, "ok");
  EXPECT_LT((*fruits[0].center_m - c).norm(), 0.002);
  EXPECT_GT(fruits[0].visible_fraction, 0.8);
  EXPECT_EQ(fruits[1].id, "d1");
  EXPECT_EQ(fruits[1].status, "invalid_box");
  EXPECT_EQ(fruits[2].status, "out_of_image");
  EXPECT_EQ(fruits[3].status, "invalid_box");
  EXPECT_EQ(fruits[4].status, "invalid_box");
  EXPECT_EQ(fruits[5].status, "inconsistent");
  for (size_t i = 1; i < fruits.size(); ++i) EXPECT_FALSE(fruits[i].center_m.has_value());
}

TEST(Localize, AllNanCloudAndBadArguments) {
  const Intrinsics K = test::testIntrinsics();
  OrganizedCloud cloud = test::AnalyticScene{}.render(K);
  std::vector<Detection2D> dets(1);
  dets[0].box_px = {100, 100, 140, 140};
  EXPECT_EQ(localizeFruits(cloud, K, dets)[0].status, "no_valid_depth");
  EXPECT_TRUE(localizeFruits(cloud, K, {}).empty());
  Intrinsics wrong = test::testIntrinsics(640, 480);
  EXPECT_THROW(localizeFruits(cloud, wrong, dets), Error);
  LocalizeOptions absurd;
  absurd.fit.min_radius_m = 0.5;  // above the maximum
  try {
    localizeFruits(cloud, K, dets, absurd);
    FAIL() << "absurd radii accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos) << e.what();
  }
}

TEST(Localize, AbsurdRadiusGetsAStatusNotACentre) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  const Eigen::Vector3d c(0, 0, 1.0);
  s.balls.push_back({c, 0.12});  // a melon, not an apple
  const OrganizedCloud cloud = s.render(K, 0.001);
  std::vector<Detection2D> dets(1);
  dets[0].box_px = test::sphereBox(K, c, 0.12);
  const Fruit f = localizeFruits(cloud, K, dets)[0];
  EXPECT_NE(f.status, "ok");
  EXPECT_FALSE(f.center_m.has_value());
}
