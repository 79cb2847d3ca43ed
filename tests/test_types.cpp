#include <gtest/gtest.h>

#include <cmath>

#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/types.hpp"

using namespace pomona;

namespace {
Intrinsics d415() {
  Intrinsics K;
  K.width = 640, K.height = 480, K.fx = 615.4, K.fy = 615.7, K.cx = 321.2, K.cy = 238.6;
  return K;
}
}  // namespace

TEST(Intrinsics, ProjectUnprojectRoundTrip) {
  const Intrinsics K = d415();
  const Eigen::Vector3d p(0.12, -0.07, 0.83);
  const Eigen::Vector2d px = K.project(p);
  EXPECT_NEAR(px.x(), 615.4 * 0.12 / 0.83 + 321.2, 1e-9);
  EXPECT_TRUE(K.unproject(px, 0.83).isApprox(p, 1e-12));
}

TEST(Intrinsics, DistortionRoundTrip) {
  Intrinsics K = d415();
  K.distortion = {0.08, -0.15, 0.001, -0.0008, 0.05};
  ASSERT_TRUE(K.hasDistortion());
  for (double x : {-0.3, 0.0, 0.25})
    for (double y : {-0.2, 0.1}) {
      const Eigen::Vector3d p(x, y, 1.1);
      const Eigen::Vector2d px = K.project(p);
      EXPECT_LT((K.unproject(px, 1.1) - p).norm(), 1e-7) << x << " " << y;
    }
}

TEST(Intrinsics, IsValidNamesTheProblem) {
  Intrinsics K = d415();
  std::string why;
  EXPECT_TRUE(K.IsValid(&why));
  K.fx = 0;
  EXPECT_FALSE(K.IsValid(&why));
  EXPECT_NE(why.find("fx"), std::string::npos);
  K = d415();
  K.fy = -1;
  EXPECT_FALSE(K.IsValid(&why));
  EXPECT_NE(why.find("fy"), std::string::npos);
  K = d415();
  K.width = 0;
  EXPECT_FALSE(K.IsValid(&why));
  EXPECT_NE(why.find("width"), std::string::npos);
  K = d415();
  K.cx = std::nan("");
  EXPECT_FALSE(K.IsValid(&why));
}

TEST(FruitStatus, NamesRoundTripAndUnknownNamesAreRefused) {
  for (FruitStatus st : {FruitStatus::ok, FruitStatus::not_fitted, FruitStatus::invalid_box, FruitStatus::out_of_image,
                         FruitStatus::no_valid_depth, FruitStatus::too_few_points, FruitStatus::degenerate,
                         FruitStatus::inconsistent, FruitStatus::not_converged, FruitStatus::radius_out_of_bounds})
    EXPECT_EQ(parseFruitStatus(toString(st)), st) << toString(st);
  EXPECT_EQ(toString(Fruit{}.status), "not_fitted");
  try {
    parseFruitStatus("fine");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("radius_out_of_bounds"), std::string::npos) << e.what();
  }
}

TEST(Box, IoU) {
  const Box a{0, 0, 10, 10}, b{5, 0, 15, 10}, c{20, 20, 30, 30};
  EXPECT_NEAR(iou(a, b), 50.0 / 150.0, 1e-12);
  EXPECT_EQ(iou(a, c), 0.0);
  EXPECT_NEAR(iou(a, a), 1.0, 1e-12);
  const Box degenerate{5, 5, 5, 9};
  EXPECT_EQ(degenerate.area(), 0.0);
  EXPECT_EQ(iou(a, degenerate), 0.0);
}

// ---- depth noise models -------------------------------------------------------------------

TEST(DepthNoise, PresetsAreValidAndNamed) {
  for (const auto& p : sensorPresets()) {
    std::string why;
    EXPECT_TRUE(p.noise.IsValid(&why)) << p.name << ": " << why;
    EXPECT_FALSE(p.source.empty()) << p.name;
    EXPECT_GT(p.noise.sigma(1.0), 0.0005) << p.name;
    EXPECT_LT(p.noise.sigma(1.0), 0.01) << p.name;
  }
  EXPECT_EQ(sensorPreset("azure-kinect").kind, DepthSensorKind::time_of_flight);
  EXPECT_EQ(sensorPreset("zed2").kind, DepthSensorKind::passive_stereo);
  // ToF grows about linearly with range, stereo with its square.
  const DepthNoise tof = sensorPreset("azure-kinect").noise, st = sensorPreset("realsense-d415").noise;
  EXPECT_LT(tof.sigma(2.0) / tof.sigma(1.0), 2.0);
  EXPECT_GT(st.sigma(2.0) / st.sigma(1.0), 2.5);
  EXPECT_TRUE(findSensorPreset("zed2-vga").has_value());
  try {
    sensorPreset("kinect-v1");
    FAIL() << "unknown sensor accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("azure-kinect"), std::string::npos) << e.what();
  }
  EXPECT_FALSE((DepthNoise{0.0, 0.0, 0.001}).IsValid());
  EXPECT_FALSE((DepthNoise{0.001, std::nan(""), 0.0}).IsValid());
  EXPECT_DOUBLE_EQ(DepthNoise{}.scaled(0.5).sigma(1.3), 0.5 * DepthNoise{}.sigma(1.3));
}
