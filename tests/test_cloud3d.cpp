// Apples in unorganized clouds (issue 11): the simulator's tree seen from all round, merged
// into one cloud, with the truth of every apple.
#include <gtest/gtest.h>

#include "pomona/cloud3d/find_apples.hpp"
#include "pomona/error.hpp"
#include "pomona/sim/camera_model.hpp"
#include "pomona/sim/merged_cloud.hpp"

using namespace pomona;

namespace {

struct MergedScene {
  sim::Scene world;
  sim::MergedCloud merged;
  std::vector<double> coverage;  // per apple: share of its sphere the merged points cover
};

MergedScene mergedScene(std::uint64_t seed, int views) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = seed;
  MergedScene m;
  m.world = sim::generateScene(so, cam);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& a : m.world.apples) centre += a.center_m / static_cast<double>(m.world.apples.size());
  sim::MergedCloud all = sim::renderMergedCloud(m.world, cam, sim::aroundPoses(centre, centre.z(), views), 100 * seed);
  // The tree alone, as a user crops a scan: the ground and sky reach metres away (most of the
  // points, and of the time under the sanitizers).
  for (size_t i = 0; i < all.cloud.size(); ++i)
    if ((all.cloud.xyz[i].cast<double>() - centre).norm() < 0.8) {
      m.merged.cloud.xyz.push_back(all.cloud.xyz[i]);
      m.merged.cloud.bgr.push_back(all.cloud.bgr[i]);
      m.merged.apple.push_back(all.apple[i]);
    }
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : m.merged.cloud.xyz) pts.push_back(p.cast<double>());
  for (size_t t = 0; t < m.world.apples.size(); ++t) {
    std::vector<int> idx;
    for (size_t i = 0; i < m.merged.apple.size(); ++i)
      if (m.merged.apple[i] == static_cast<int>(t)) idx.push_back(static_cast<int>(i));
    m.coverage.push_back(cloud3d::sphereCoverage(pts, idx, m.world.apples[t].center_m));
  }
  return m;
}

}  // namespace

TEST(FindApples3d, RecallAndSizeOnAMergedTree) {
  // The targets: recall >= 0.9 for apples >= 50 % covered, diameter MAE <= 3 mm. Most
  // false spheres sit where branches meet or end (docs/benchmarks.md); PCL's pipeline on the
  // same clouds is below 0.5.
  int visible = 0, found = 0, estimates = 0, correct = 0;
  double abs_diam = 0;
  for (std::uint64_t seed : {3u, 4u}) {
    const MergedScene m = mergedScene(seed, 6);
    cloud3d::FindApplesOptions o;
    o.voxel_m = 0.004;  // coarser than the automatic grid on this cropped tree (~2.5 mm), for speed; the bench uses the
                        // automatic one
    const cloud3d::FindApplesResult r = cloud3d::findApples(m.merged.cloud, o);
    EXPECT_GT(r.point_noise_m, 0) << r.summary();
    std::vector<bool> used(m.world.apples.size(), false);
    estimates += static_cast<int>(r.fruits.size());
    for (const Fruit& f : r.fruits) {
      EXPECT_GT(f.center_sigma_m.minCoeff(), 0);
      int best = -1;
      double bd = 1e9;
      for (size_t t = 0; t < m.world.apples.size(); ++t) {
        const double d = (*f.center_m - m.world.apples[t].center_m).norm();
        if (!used[t] && d < 0.5 * m.world.apples[t].radius_m && d < bd) bd = d, best = static_cast<int>(t);
      }
      if (best < 0) continue;
      used[static_cast<size_t>(best)] = true;
      ++correct;
      if (m.coverage[static_cast<size_t>(best)] >= 0.5)
        ++found, abs_diam += 2000 * std::abs(f.radius_m - m.world.apples[static_cast<size_t>(best)].radius_m);
    }
    for (double c : m.coverage) visible += c >= 0.5;
  }
  ASSERT_GT(visible, 10);
  EXPECT_GE(static_cast<double>(found) / visible, 0.9) << found << " of " << visible;
  EXPECT_LE(abs_diam / found, 3.0);
  EXPECT_GE(static_cast<double>(correct) / estimates, 0.65)
      << correct << " of " << estimates << " estimates are apples";
}

TEST(FindApples3d, CoverageOfAHemisphereIsAboutHalf) {
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> idx;
  for (int i = 0; i < 4000; ++i) {
    const double z = -1 + 2 * (i + 0.5) / 4000, phi = i * 2.399963;
    const Eigen::Vector3d d(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
    if (d.z() > 0) pts.push_back(0.04 * d), idx.push_back(static_cast<int>(pts.size()) - 1);
  }
  // The cells cut by the hemisphere's rim count as hit: 256 cells overstate it by about 0.06.
  const double c = cloud3d::sphereCoverage(pts, idx, Eigen::Vector3d::Zero());
  EXPECT_GE(c, 0.5);
  EXPECT_LE(c, 0.6);
  EXPECT_EQ(cloud3d::sphereCoverage(pts, {}, Eigen::Vector3d::Zero()), 0.0);
}

TEST(FindApples3d, BadInputIsAClearError) {
  PointCloud empty;
  EXPECT_THROW(cloud3d::findApples(empty), Error);
  PointCloud nan;
  nan.xyz.assign(50, Eigen::Vector3f::Constant(std::nanf("")));
  EXPECT_THROW(cloud3d::findApples(nan), Error);
  PointCloud mismatched;
  mismatched.xyz.assign(50, Eigen::Vector3f::Zero());
  mismatched.bgr.resize(3);
  EXPECT_THROW(cloud3d::findApples(mismatched), Error);
  cloud3d::FindApplesOptions o;
  o.min_radius_m = 0.1, o.max_radius_m = 0.05;
  EXPECT_FALSE(o.IsValid());
  PointCloud flat;  // a plane: no apple, no crash
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 100; ++x) flat.xyz.emplace_back(0.004f * x, 0.004f * y, 1.0f);
  EXPECT_TRUE(cloud3d::findApples(flat).fruits.empty());
}
