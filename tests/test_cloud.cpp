#include <gtest/gtest.h>

#include <algorithm>

#include "pomona/cloud/noise_estimate.hpp"
#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/rgbd_frame.hpp"
#include "pomona/sim/render.hpp"
#include "test_util.hpp"

using namespace pomona;

namespace {
const sim::Rendered& scene() {
  static const sim::Rendered r = [] {
    const sim::CameraModel cam = sim::cameraModel("realsense-d415");
    sim::SceneOptions o;
    o.seed = 3;
    return sim::render(sim::generateScene(o, cam), cam, 3);
  }();
  return r;
}
}  // namespace

TEST(OrganizedCloud, DepthCloudDepthIsBitExact) {
  const Frame& f = scene().frame;
  const OrganizedCloud c = cloud::cloudFromDepth(f.depth, f.color, f.intrinsics);
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  const DepthImage d = cloud::depthFromCloud(c, f.depth.scale_m);
  EXPECT_EQ(d.raw, f.depth.raw);
  EXPECT_EQ(cloud::colorFromCloud(c).bgr, f.color.bgr);
  size_t zeros = std::count(f.depth.raw.begin(), f.depth.raw.end(), 0);
  EXPECT_EQ(c.countValid(), c.xyz.size() - zeros);
}

TEST(OrganizedCloud, FrameDirToPcdToFrameIsBitExact) {
  const Frame& f = scene().frame;
  const std::string dir = test::scratch("cloud_rt");
  io::writeFrameDir(dir, f);
  Frame g = io::readFrameDir(dir);
  const OrganizedCloud& c = cloud::ensureCloud(g);
  for (auto enc : {io::PcdEncoding::binary, io::PcdEncoding::binary_compressed}) {
    io::writeOrganizedPcd(dir + "/c.pcd", c, enc);
    const OrganizedCloud back = io::readOrganizedPcd(dir + "/c.pcd");
    EXPECT_EQ(cloud::depthFromCloud(back, 0.001).raw, f.depth.raw);
    EXPECT_EQ(cloud::colorFromCloud(back).bgr, f.color.bgr);
    const auto rec = cloud::recoverIntrinsics(back);
    ASSERT_TRUE(rec.ok) << rec.reason;
    EXPECT_NEAR(rec.intrinsics.fx, f.intrinsics.fx, 1e-3);
    EXPECT_NEAR(rec.intrinsics.fy, f.intrinsics.fy, 1e-3);
    EXPECT_NEAR(rec.intrinsics.cx, f.intrinsics.cx, 1e-3);
    EXPECT_NEAR(rec.intrinsics.cy, f.intrinsics.cy, 1e-3);
    EXPECT_LT(rec.rms_px, 0.01);
  }
}

TEST(OrganizedCloud, SizeMismatchAndBadIntrinsics) {
  const Frame& f = scene().frame;
  ColorImage small;
  small.width = 10, small.height = 10;
  small.bgr.resize(300);
  EXPECT_THROW(cloud::cloudFromDepth(f.depth, small, f.intrinsics), Error);
  Intrinsics K = f.intrinsics;
  K.fx = 0;
  EXPECT_THROW(cloud::cloudFromDepth(f.depth, f.color, K), Error);
  K = f.intrinsics;
  K.width = 320;
  EXPECT_THROW(cloud::cloudFromDepth(f.depth, f.color, K), Error);
}

TEST(IntrinsicsRecovery, FailsClearlyOnNonPinholeGrids) {
  OrganizedCloud c = *scene().frame.cloud;
  // Reordered rows: still a valid cloud, no longer a pinhole grid.
  std::reverse(c.xyz.begin(), c.xyz.begin() + c.xyz.size() / 2);
  auto rec = cloud::recoverIntrinsics(c);
  EXPECT_FALSE(rec.ok);
  EXPECT_NE(rec.reason.find("pinhole"), std::string::npos) << rec.reason;

  OrganizedCloud empty = *scene().frame.cloud;
  for (auto& p : empty.xyz) p.setConstant(NAN);
  rec = cloud::recoverIntrinsics(empty);
  EXPECT_FALSE(rec.ok);
  EXPECT_NE(rec.reason.find("valid points"), std::string::npos);

  OrganizedCloud row = *scene().frame.cloud;
  row.width = row.width * row.height;
  row.height = 1;
  EXPECT_FALSE(cloud::recoverIntrinsics(row).ok);
}

TEST(IntrinsicsRecovery, DistortedGridIsRejected) {
  const Frame& f = scene().frame;
  Intrinsics K = f.intrinsics;
  K.distortion = {-0.25, 0.08, 0, 0, 0};
  const OrganizedCloud c = cloud::cloudFromDepth(f.depth, f.color, K);
  const auto rec = cloud::recoverIntrinsics(c);
  EXPECT_FALSE(rec.ok);
  EXPECT_GT(rec.rms_px, 0.5);
}

// ---- depth noise measured in the frame ------------------------------------------------------

TEST(NoiseEstimate, TightensAModelMeantForAnotherSensorAndNeverWidens) {
  const sim::CameraModel cam = sim::cameraModel("azure-kinect");
  sim::SceneOptions o;
  o.seed = 3;
  const sim::Rendered r = sim::render(sim::generateScene(o, cam), cam, 3);
  const DepthNoise kinect = sensorPreset("azure-kinect").noise;
  // The sensor's own model: kept.
  const cloud::NoiseEstimate own = cloud::estimateDepthNoise(*r.frame.cloud, kinect);
  ASSERT_TRUE(own.estimated) << own.summary();
  EXPECT_GT(own.samples, 1000);
  EXPECT_DOUBLE_EQ(own.scale, 1.0);
  // A model five times too wide: tightened, to no less than the high-pass noise allows.
  const cloud::NoiseEstimate wide = cloud::estimateDepthNoise(*r.frame.cloud, kinect.scaled(5));
  EXPECT_LT(wide.scale, 0.8) << wide.summary();
  EXPECT_GT(wide.noise.sigma(1.0), kinect.sigma(1.0)) << wide.summary();  // the correlation allowance
  EXPECT_LT(wide.noise.sigma(1.0), 5 * kinect.sigma(1.0));
  // A model too narrow is never widened.
  EXPECT_DOUBLE_EQ(cloud::estimateDepthNoise(*r.frame.cloud, kinect.scaled(0.2)).scale, 1.0);
  // No depth: no estimate, the model unchanged.
  OrganizedCloud empty = *r.frame.cloud;
  for (auto& p : empty.xyz) p.setConstant(std::nanf(""));
  const cloud::NoiseEstimate none = cloud::estimateDepthNoise(empty, kinect);
  EXPECT_FALSE(none.estimated);
  EXPECT_DOUBLE_EQ(none.noise.sigma(1.0), kinect.sigma(1.0));
  cloud::NoiseEstimateOptions bad;
  bad.correlation_allowance = 0.5;
  EXPECT_THROW(cloud::estimateDepthNoise(*r.frame.cloud, kinect, bad), Error);
}

TEST(NoiseEstimate, SmoothDepthRoundedToMillimetresIsNotReadAsNoiseless) {
  // A tilted wall 0.6-0.9 m away without noise, its depth rounded to 1 mm as a 16-bit depth image
  // stores it: most second differences are exactly 0, yet each depth is off by up to half a
  // millimetre (0.29 mm rms). The estimate keeps that, so the model is not pinned at min_scale.
  const sim::CameraModel cam = sim::cameraModel("azure-kinect");
  sim::SceneOptions o;
  o.seed = 3;
  const sim::Rendered r = sim::render(sim::generateScene(o, cam), cam, 3);
  OrganizedCloud wall = *r.frame.cloud;
  const Intrinsics& K = r.frame.intrinsics;
  for (int y = 0; y < wall.height; ++y)
    for (int x = 0; x < wall.width; ++x) {
      const double z = 0.6 + 0.3 * x / wall.width;
      wall.xyz[wall.index(x, y)] = (K.ray({double(x), double(y)}) * (std::round(z * 1000) / 1000)).cast<float>();
    }
  const DepthNoise kinect = sensorPreset("azure-kinect").noise;
  const cloud::NoiseEstimate rounded = cloud::estimateDepthNoise(wall, kinect);
  ASSERT_TRUE(rounded.estimated) << rounded.summary();
  EXPECT_NEAR(rounded.quantum_m, 0.001, 1e-5) << rounded.summary();
  const double z_mid = 0.75, floor_m = 0.001 / std::sqrt(12.0);
  EXPECT_GE(rounded.noise.sigma(z_mid), 0.95 * 3 * floor_m) << rounded.summary();  // the allowance times the step's
  EXPECT_GT(rounded.scale, 0.3) << rounded.summary();
  // Not rounded (a float cloud, its step far finer): nothing to keep, the model tightened to its floor.
  for (int y = 0; y < wall.height; ++y)
    for (int x = 0; x < wall.width; ++x)
      wall.xyz[wall.index(x, y)] = (K.ray({double(x), double(y)}) * (0.6 + 0.3 * x / wall.width)).cast<float>();
  const cloud::NoiseEstimate exact = cloud::estimateDepthNoise(wall, kinect);
  ASSERT_TRUE(exact.estimated) << exact.summary();
  EXPECT_DOUBLE_EQ(exact.scale, cloud::NoiseEstimateOptions{}.min_scale) << exact.summary();
}
