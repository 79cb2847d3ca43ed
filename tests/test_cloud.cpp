#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "pomona/cloud/noise_estimate.hpp"
#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/rgbd_frame.hpp"
#include "pomona/sim/render.hpp"
#include "test_util.hpp"
#include "util/robust_stats.hpp"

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

TEST(OrganizedCloud, ImagesHoldingFewerPixelsThanTheirSizeAreRefused) {
  const Frame& f = scene().frame;
  DepthImage short_depth = f.depth;
  short_depth.raw.resize(short_depth.raw.size() - 1);
  try {
    cloud::cloudFromDepth(short_depth, f.color, f.intrinsics);
    FAIL() << "a depth image one value short was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("307199 depth values"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("needs 307200"), std::string::npos) << e.what();
  }
  ColorImage short_colour = f.color;
  short_colour.bgr.resize(10);
  EXPECT_THROW(cloud::cloudFromDepth(f.depth, short_colour, f.intrinsics), Error);
}

TEST(OrderStatistic, EqualsNthElementOnEveryKindOfSample) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  auto reference = [](std::vector<double> v, size_t k) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  };
  std::vector<std::vector<double>> samples;
  for (const size_t n : {1, 2, 7, 8191, 8192, 30760, 100001}) {
    std::vector<double> v(n);
    for (double& x : v) x = std::abs(normal(rng));
    samples.push_back(v);
    for (double& x : v) x = std::round(3 * x) / 3;  // a few values, many ties
    samples.push_back(v);
    std::sort(v.begin(), v.end());
    samples.push_back(v);
    std::reverse(v.begin(), v.end());
    samples.push_back(v);
    samples.push_back(std::vector<double>(n, 0.25));
    // The strided subsample sees only the smallest values: the bracket misses, the answer must not.
    std::vector<double> fooled(n, 1.0);
    for (size_t i = 0; i < n; i += std::max<size_t>(1, n / 512)) fooled[i] = 0;
    samples.push_back(fooled);
  }
  for (const auto& v : samples)
    for (const double q : {0.0, 0.1, 0.5, 0.9, 1.0}) {
      const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
      const std::vector<double> before = v;
      EXPECT_EQ(util::orderStatistic(v, k), reference(v, k)) << "n " << v.size() << " k " << k;
      EXPECT_EQ(v, before);  // the sample is left as it was
    }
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

TEST(NoiseEstimate, IsTheMedianOfTheSampleGridsSecondDifferences) {
  // The estimate written plainly (the grid, the edge and validity tests, the medians by
  // std::nth_element) against the library's branch-free pass and selection: the same numbers.
  const sim::CameraModel cam = sim::cameraModel("azure-kinect");
  sim::SceneOptions o;
  o.seed = 5;
  const sim::Rendered r = sim::render(sim::generateScene(o, cam), cam, 5);
  const OrganizedCloud& c = *r.frame.cloud;
  const DepthNoise model = sensorPreset("azure-kinect").noise.scaled(3);  // estimated, not clamped
  const cloud::NoiseEstimateOptions opt;
  const int step = static_cast<int>(std::ceil(std::sqrt(double(c.width - 2) * (c.height - 2) / opt.max_samples)));
  std::vector<double> ratio, depth;
  double quantum = std::numeric_limits<double>::infinity();
  auto z = [&](int x, int y) { return c.valid(c.index(x, y)) ? double(c.xyz[c.index(x, y)].z()) : 0.0; };
  for (int y = 1; y + 1 < c.height; y += step)
    for (int x = 1; x + 1 < c.width; x += step)
      for (const auto& [a, b] : {std::pair{z(x - 1, y), z(x + 1, y)}, std::pair{z(x, y - 1), z(x, y + 1)}}) {
        const double m = z(x, y);
        if (a <= 0 || b <= 0 || m <= 0 || std::abs(a - m) > opt.max_step_m || std::abs(b - m) > opt.max_step_m)
          continue;
        if (a != m) quantum = std::min(quantum, std::abs(a - m));
        if (b != m) quantum = std::min(quantum, std::abs(b - m));
        ratio.push_back(std::abs(a - 2 * m + b) / (std::sqrt(6.0) * model.sigma(m)));
        depth.push_back(m);
      }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double ratio_hp = std::max(median(ratio) / 0.6745, quantum / std::sqrt(12.0) / model.sigma(median(depth)));
  const cloud::NoiseEstimate est = cloud::estimateDepthNoise(c, model, opt);
  ASSERT_TRUE(est.estimated) << est.summary();
  EXPECT_EQ(est.samples, static_cast<int>(ratio.size()));
  EXPECT_GT(est.samples, 10000);
  EXPECT_EQ(est.quantum_m, quantum);
  EXPECT_EQ(est.ratio_hp, ratio_hp);
  EXPECT_LT(est.scale, 1.0) << est.summary();
  EXPECT_EQ(est.scale, std::clamp(opt.correlation_allowance * ratio_hp, opt.min_scale, 1.0));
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
