#include <gtest/gtest.h>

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

TEST(Box, IoU) {
  const Box a{0, 0, 10, 10}, b{5, 0, 15, 10}, c{20, 20, 30, 30};
  EXPECT_NEAR(iou(a, b), 50.0 / 150.0, 1e-12);
  EXPECT_EQ(iou(a, c), 0.0);
  EXPECT_NEAR(iou(a, a), 1.0, 1e-12);
  const Box degenerate{5, 5, 5, 9};
  EXPECT_EQ(degenerate.area(), 0.0);
  EXPECT_EQ(iou(a, degenerate), 0.0);
}
