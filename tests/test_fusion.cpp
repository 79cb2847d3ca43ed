// fusion: one apple seen from several poses is one fruit (fusion/fruit_tracker.hpp), and the
// fused centre beats a single frame on synthetic multi-view sequences.
#include <gtest/gtest.h>

#include <iostream>

#include "multi_view_eval.hpp"
#include "pomona/error.hpp"
#include "pomona/fusion/fruit_tracker.hpp"

using namespace pomona;
using fusion::FruitObservation;

namespace {

FruitObservation obs(const Eigen::Vector3d& c, double sigma, double r = 0.04) {
  FruitObservation o;
  o.center_m = c;
  o.covariance_m2 = Eigen::Matrix3d::Identity() * sigma * sigma;
  o.radius_m = r;
  o.radius_sigma_m = 0.001;
  return o;
}

}  // namespace

TEST(FruitTracker, InformationWeightedFusion) {
  fusion::FusionOptions o;
  o.pose_sigma_m = 0;
  fusion::FruitTracker t(o);
  const int a = t.update({obs({0, 0, 1}, 0.002)}, 0).at(0);
  const int b = t.update({obs({0.003, 0, 1}, 0.001)}, 1).at(0);
  EXPECT_EQ(a, b);
  const fusion::TrackedFruit& f = *t.find(a);
  // Weights 1/4 and 1: (0 * 0.25 + 0.003 * 1) / 1.25 = 0.0024.
  EXPECT_NEAR(f.center_m.x(), 0.0024, 1e-9);
  EXPECT_NEAR(f.centerSigma().x(), std::sqrt(1 / (1 / 4e-6 + 1 / 1e-6)), 1e-9);
  EXPECT_EQ(f.n_views, 2);
  EXPECT_EQ(f.first_frame, 0);
  EXPECT_EQ(f.last_frame, 1);
}

TEST(FruitTracker, DistinctApplesAreNeverMerged) {
  // 1.5 radii apart with sigmas so large that the gate alone would accept: still two apples.
  fusion::FruitTracker t;
  const int a = t.update({obs({0, 0, 1}, 0.05)}, 0).at(0);
  const int b = t.update({obs({0.06, 0, 1}, 0.05)}, 1).at(0);
  EXPECT_NE(a, b);
  // Two apples in one frame each keep their own fruit (one-to-one, nearest first): the first fit
  // is within 1.5 radii of both fruits and takes the nearer, b.
  const std::vector<int> ids = t.update({obs({0.035, 0, 1}, 0.002), obs({-0.03, 0, 1}, 0.002)}, 2);
  EXPECT_EQ(ids[0], b);
  EXPECT_EQ(ids[1], a);
  EXPECT_EQ(t.fruits().size(), 2u);
}

TEST(FruitTracker, TwoFitsOfOneAppleInOneFrameShareItsFruit) {
  // Crowded canopies: a neighbour's box fits the same apple. Two fits 3 mm apart cannot be two
  // apples: one fruit, one id, fused once (the two fits share the frame's points).
  fusion::FruitTracker t;
  const std::vector<int> first = t.update({obs({0, 0, 1}, 0.003), obs({0.003, 0, 1}, 0.002)}, 0);
  EXPECT_EQ(first[0], first[1]);
  ASSERT_EQ(t.fruits().size(), 1u);
  EXPECT_NEAR(t.fruits()[0].center_m.x(), 0.003, 1e-12) << "the more certain fit founds the fruit";
  const std::vector<int> next = t.update({obs({0.001, 0, 1}, 0.002), obs({0.002, 0, 1}, 0.002)}, 1);
  EXPECT_EQ(next[0], first[0]);
  EXPECT_EQ(next[1], first[0]);
  EXPECT_EQ(t.fruits().size(), 1u);
  EXPECT_EQ(t.fruits()[0].n_views, 2);
}

TEST(FruitTracker, FruitsThatFusionBringsTogetherAreMerged) {
  // Two fruits 6.5 cm apart (more than 1.5 radii), both uncertain; a sure fit between them joins
  // the nearer, which moves to within 1.5 radii of the other: one apple, one fruit, with the
  // views of both.
  fusion::FusionOptions o;
  o.pose_sigma_m = 0;
  fusion::FruitTracker t(o);
  const std::vector<int> ab = t.update({obs({0, 0, 1}, 0.01), obs({0.065, 0, 1}, 0.01)}, 0);
  ASSERT_NE(ab[0], ab[1]);
  for (int k = 1; k <= 2; ++k) t.update({obs({0.065, 0, 1}, 0.01)}, k);  // b seen again: more views
  ASSERT_EQ(t.fruits().size(), 2u);
  const std::vector<int> ids = t.update({obs({0.024, 0, 1}, 0.0005)}, 3);  // joins a (nearer)
  ASSERT_EQ(t.fruits().size(), 1u);
  EXPECT_EQ(ids[0], ab[1]) << "the fruit with more views keeps its id";
  EXPECT_EQ(t.fruits()[0].n_views, 5);
  EXPECT_EQ(t.fruits()[0].first_frame, 0);
  EXPECT_EQ(t.fruits()[0].last_frame, 3);
  // Fruits that stay 1.5 radii apart are never merged, however uncertain.
  fusion::FruitTracker u(o);
  u.update({obs({0, 0, 1}, 0.05), obs({0.0601, 0, 1}, 0.05)}, 0);
  EXPECT_EQ(u.fruits().size(), 2u);
}

TEST(FruitTracker, OutlierViewIsDownWeighted) {
  fusion::FruitTracker t;
  const int a = t.update({obs({0, 0, 1}, 0.001)}, 0).at(0);
  for (int k = 1; k < 4; ++k) t.update({obs({0, 0, 1}, 0.001)}, k);
  t.update({obs({0.03, 0, 1}, 0.001)}, 4);  // a bad fit 30 mm off, claiming 1 mm
  const fusion::TrackedFruit& f = *t.find(a);
  EXPECT_EQ(f.n_views, 5);
  EXPECT_EQ(f.n_downweighted, 1);
  // Plain averaging would move it 6 mm, inverse-variance weighting 6 mm too: the weight cuts that.
  EXPECT_LT(f.center_m.x(), 0.003);
}

TEST(FruitTracker, PickedFruitLeavesAndIdsAreNotReused) {
  fusion::FruitTracker t;
  const int a = t.update({obs({0, 0, 1}, 0.002)}, 0).at(0);
  EXPECT_TRUE(t.markPicked(a));
  EXPECT_FALSE(t.markPicked(a));
  EXPECT_TRUE(t.fruits().empty());
  const int b = t.update({obs({0, 0, 1}, 0.002)}, 1).at(0);  // seen again (not picked after all)
  EXPECT_NE(a, b);
}

TEST(FruitTracker, PhantomsMissedMoreThanSeenAreDropped) {
  fusion::FruitTracker t;
  const int real = t.update({obs({0, 0, 1}, 0.002)}, 0).at(0);
  for (int k = 1; k < 4; ++k) t.update({obs({0, 0, 1}, 0.002)}, k);
  const int phantom = t.update({obs({0, 0, 1}, 0.002), obs({0.1, 0, 1}, 0.002)}, 4).at(1);
  EXPECT_TRUE(t.miss({phantom, real}).empty());  // one miss each: neither goes yet
  const std::vector<int> dropped = t.miss({phantom, real, 12345});
  EXPECT_EQ(dropped, std::vector<int>{phantom});  // 2 misses > 1 view; the real one has 4 views
  EXPECT_NE(t.find(real), nullptr);
  EXPECT_EQ(t.find(real)->n_misses, 2);
  fusion::FusionOptions keep;
  keep.drop_after_misses = 0;
  fusion::FruitTracker never(keep);
  const int a = never.update({obs({0, 0, 1}, 0.002)}, 0).at(0);
  for (int k = 0; k < 5; ++k) EXPECT_TRUE(never.miss({a}).empty());
}

TEST(FruitTracker, DisabledFusionKeepsFramesApart) {
  fusion::FusionOptions o;
  o.enabled = false;
  fusion::FruitTracker t(o);
  const int a = t.update({obs({0, 0, 1}, 0.002)}, 0).at(0);
  const int b = t.update({obs({0, 0, 1}, 0.002)}, 1).at(0);
  EXPECT_NE(a, b);
  EXPECT_EQ(t.fruits().size(), 1u);
}

TEST(FruitTracker, BadObservationsAndOptionsAreRefused) {
  fusion::FruitTracker t;
  FruitObservation o = obs({0, 0, 1}, 0.002);
  o.center_m.x() = std::nan("");
  EXPECT_THROW(t.update({o}, 0), Error);
  o = obs({0, 0, 1}, 0.002);
  o.covariance_m2(0, 0) = -1;
  try {
    t.update({obs({0, 0, 1}, 0.002), o}, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("observation 1"), std::string::npos) << e.what();
  }
  o = obs({0, 0, 1}, 0.002, 0);
  EXPECT_THROW(t.update({o}, 0), Error);
  EXPECT_TRUE(t.fruits().empty());  // nothing half-applied
  fusion::FusionOptions bad;
  bad.gate_chi2 = -1;
  EXPECT_THROW(fusion::FruitTracker{bad}, Error);
  bad = {};
  bad.distinct_radii = 3;  // would merge touching apples
  EXPECT_THROW(fusion::FruitTracker{bad}, Error);
}

TEST(Fusion, MultiViewSequencesBeatSingleFrames) {
  // Issue 10 targets: fused centre error <= 0.6x the single-frame error of the same apples
  // (seen >= 3 times); duplicates <= 1 %; no two apples' correct fits merged.
  test::FusionEval total;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    sim::SceneOptions so;
    so.seed = seed;
    so.n_apples = 15;
    sim::MultiViewOptions mv;
    mv.n_views = 5;
    mv.seed = seed;
    PipelineConfig c;
    c.detector.kind = "colour";  // detections are given; no model needs loading
    total.add(test::evaluateFusion(so, mv, "realsense-d415", c));
  }
  std::cout << "fused " << total.fused_n << " apples: " << total.fusedMean() * 1000 << " mm vs single-frame "
            << total.singleMean() * 1000 << " mm over " << total.single_n << " fits; " << total.known << " fruits, "
            << total.duplicates << " duplicates, " << total.merged << " merged (" << total.merged_misfit
            << " holding a misfit), " << total.merge_risk_pairs << " close pairs\n";
  ASSERT_GT(total.fused_n, 20);
  EXPECT_LE(total.fusedMean(), 0.6 * total.singleMean())
      << "fused " << total.fusedMean() * 1000 << " mm vs single " << total.singleMean() * 1000 << " mm";
  EXPECT_LE(total.duplicates, 0.01 * total.known) << total.duplicates << " of " << total.known;
  EXPECT_EQ(total.merged, 0);
}
