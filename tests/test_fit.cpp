// fit/: the sphere fitter (accuracy on caps, outliers, honest sigmas, every status), its
// spheroid refinement for oblate fruit and the papers' baselines on exact geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pomona/error.hpp"
#include "pomona/fit/baselines.hpp"
#include "pomona/fit/sphere_checks.hpp"
#include "pomona/fit/sphere_fit.hpp"
#include "pomona/fit/spheroid_fit.hpp"
#include "pomona/localize.hpp"
#include "scene_util.hpp"
#include "test_util.hpp"

using namespace pomona;
using pomona::test::sphereDepth;

namespace {

// Camera-facing surface points of a sphere, sampled on the pixel grid of K, keeping pixels
// whose disc coordinate u (-1..1, left to right) is <= keep_u_max; depth noise along rays.
std::vector<Eigen::Vector3d> capPoints(const Eigen::Vector3d& c, double r, double sigma, unsigned seed,
                                       double keep_u_max = 1.0, std::vector<Eigen::Vector2i>* px = nullptr,
                                       double* visible_share = nullptr) {
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  const Box box = test::sphereBox(K, c, r);
  std::mt19937 g(seed);
  std::normal_distribution<double> n(0, 1);
  std::vector<Eigen::Vector3d> pts;
  int total = 0;
  for (int y = static_cast<int>(box.y0); y <= static_cast<int>(box.y1); ++y)
    for (int x = static_cast<int>(box.x0); x <= static_cast<int>(box.x1); ++x) {
      const Eigen::Vector3d v = K.ray({double(x), double(y)});
      const double z = sphereDepth(v, c, r);
      if (!std::isfinite(z)) continue;
      ++total;
      if ((x - box.x0) / box.width() * 2 - 1 > keep_u_max) continue;
      pts.push_back(v * (z + sigma * n(g)));
      if (px) px->emplace_back(x, y);
    }
  if (visible_share) *visible_share = double(pts.size()) / total;
  return pts;
}

}  // namespace

TEST(SphereFit, AlgebraicIsExactOnNoiseFreePoints) {
  const Eigen::Vector3d c(0.1, -0.05, 0.9);
  const auto pts = capPoints(c, 0.04, 0, 1);
  std::vector<int> idx(pts.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  Sphere s;
  ASSERT_TRUE(fit::fitSphereAlgebraic(pts, idx, &s));
  EXPECT_LT((s.center - c).norm(), 1e-6);
  EXPECT_NEAR(s.radius, 0.04, 1e-6);
  // Coplanar points have no sphere.
  std::vector<Eigen::Vector3d> plane;
  for (int i = 0; i < 10; ++i) plane.emplace_back(0.01 * i, 0.003 * i * i, 1.0);
  EXPECT_FALSE(fit::fitSphereAlgebraic(plane, {0, 1, 2, 3, 4, 5}, &s));
}

TEST(SphereFit, NoisyFullCapIsCentredWithinAMillimetre) {
  const Eigen::Vector3d c(0.05, 0.02, 0.8);
  std::vector<Eigen::Vector2i> px;
  const auto pts = capPoints(c, 0.038, 0.002, 2, 1.0, &px);
  const fit::SphereFitResult r = fit::fitSphere(pts, {}, &px);
  ASSERT_EQ(r.status, fit::SphereFitStatus::ok) << r.reason;
  EXPECT_LT((r.sphere.center - c).cwiseAbs().maxCoeff(), 0.001);
  EXPECT_NEAR(r.sphere.radius, 0.038, 0.001);
  EXPECT_GT(r.inlier_ratio, 0.9);
  EXPECT_GT(r.center_sigma_m.minCoeff(), 0);
  EXPECT_NEAR(r.rms_residual_m, 0.002, 0.0007);
}

TEST(SphereFit, ThirtyPercentCapIsCentredWithinThreeMillimetres) {
  const Eigen::Vector3d c(-0.04, 0.03, 0.7);
  std::vector<Eigen::Vector2i> px;
  double share = 0;
  const auto pts = capPoints(c, 0.04, 0.0015, 3, -0.3, &px, &share);  // left part of the disc
  ASSERT_NEAR(share, 0.30, 0.04);
  const fit::SphereFitResult r = fit::fitSphere(pts, {}, &px);
  ASSERT_EQ(r.status, fit::SphereFitStatus::ok) << r.reason;
  EXPECT_LT((r.sphere.center - c).norm(), 0.003);
  EXPECT_NEAR(r.sphere.radius, 0.04, 0.003);
}

TEST(SphereFit, TwentyPercentOutliersAreRejected) {
  const Eigen::Vector3d c(0.0, 0.0, 0.9);
  auto pts = capPoints(c, 0.035, 0.0015, 4);
  std::mt19937 g(5);
  std::uniform_real_distribution<double> u(-0.06, 0.06), dz(-0.15, 0.15);
  const size_t n_out = pts.size() / 4;  // 20 % of the final set
  for (size_t k = 0; k < n_out; ++k) pts.emplace_back(u(g), u(g), 0.9 + dz(g));
  const fit::SphereFitResult r = fit::fitSphere(pts);
  ASSERT_EQ(r.status, fit::SphereFitStatus::ok) << r.reason;
  EXPECT_LT((r.sphere.center - c).norm(), 0.0015);
  EXPECT_NEAR(r.sphere.radius, 0.035, 0.0015);
  EXPECT_NEAR(r.inlier_ratio, 0.8, 0.05);
}

TEST(SphereFit, ThreeSigmaCoversTheTrueCentre) {
  int covered = 0, trials = 60;
  for (int t = 0; t < trials; ++t) {
    const Eigen::Vector3d c(0.02 * (t % 5 - 2), 0.01 * (t % 3 - 1), 0.5 + 0.01 * t);
    std::vector<Eigen::Vector2i> px;
    const auto pts = capPoints(c, 0.03 + 0.0002 * t, 0.0025, 100 + t, t % 2 ? 1.0 : 0.0, &px);
    const fit::SphereFitResult r = fit::fitSphere(pts, {}, &px);
    ASSERT_EQ(r.status, fit::SphereFitStatus::ok) << r.reason;
    covered += ((r.sphere.center - c).cwiseAbs().array() <= 3 * r.center_sigma_m.array()).all();
  }
  EXPECT_GE(covered, trials * 95 / 100);
}

TEST(SphereFit, StatusPaths) {
  const Eigen::Vector3d c(0, 0, 0.8);
  auto pts = capPoints(c, 0.04, 0.001, 6);
  // too few points
  std::vector<Eigen::Vector3d> few(pts.begin(), pts.begin() + 10);
  EXPECT_EQ(fit::fitSphere(few).status, fit::SphereFitStatus::too_few_points);
  // NaN points do not count
  std::vector<Eigen::Vector3d> nan(100, Eigen::Vector3d::Constant(std::nan("")));
  const auto rn = fit::fitSphere(nan);
  EXPECT_EQ(rn.status, fit::SphereFitStatus::too_few_points);
  EXPECT_NE(rn.reason.find("0 valid points"), std::string::npos) << rn.reason;
  // a plane is no apple
  std::vector<Eigen::Vector3d> plane;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 30; ++x) plane.emplace_back(0.002 * x, 0.002 * y, 0.8);
  EXPECT_EQ(fit::fitSphere(plane).status, fit::SphereFitStatus::degenerate);
  // a sphere larger than the bounds
  auto big = capPoints(c, 0.08, 0.0005, 7);
  const auto rb = fit::fitSphere(big);
  EXPECT_NE(rb.status, fit::SphereFitStatus::ok) << "an 80 mm sphere fitted as an apple";  // a small cap of it may fit
  EXPECT_FALSE(rb.reason.empty());
  fit::SphereFitOptions bounds;
  bounds.max_radius_m = 0.0395;  // just under the truth: the fit ends at the bound
  bounds.prior_sigma_m = 0;
  const auto rbound = fit::fitSphere(pts, bounds);
  EXPECT_EQ(rbound.status, fit::SphereFitStatus::radius_out_of_bounds) << rbound.reason;
  EXPECT_NE(rbound.reason.find("bound"), std::string::npos);
  // invalid options are the caller's error: thrown, naming the option, never used
  fit::SphereFitOptions bad;
  bad.min_radius_m = 0.07;  // above the default max
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(test::errorOf([&] { fit::fitSphere(pts, bad); }).find("radius bounds"), std::string::npos);
  const std::vector<Eigen::Vector2i> two_pixels(2, Eigen::Vector2i::Zero());
  EXPECT_NE(test::errorOf([&] { fit::fitSphere(pts, {}, &two_pixels); }).find("pixels for"), std::string::npos);
  EXPECT_EQ(fit::toString(fit::SphereFitStatus::not_converged), "not_converged");
}

namespace {
// Admits spheres of at least min_radius only (a stand-in for image checks that a refinement
// can leave).
struct AtLeast : fit::SphereHypothesisCheck {
  explicit AtLeast(double r) : min_radius(r) {}
  bool admits(const Sphere& s) const override { return s.radius >= min_radius; }
  double min_radius;
};
struct AtMost : fit::SphereHypothesisCheck {
  explicit AtMost(double r) : max_radius(r) {}
  bool admits(const Sphere& s) const override { return s.radius <= max_radius; }
  double max_radius;
};
// growToAdmit and shrinkToAdmit: r is `from` resized with its front (the point nearest the
// camera) kept, its move joined to the covariance on every axis and the radius, as model spread.
void expectResizedFrontKept(const fit::SphereFitResult& r, const fit::SphereFitResult& from) {
  const auto front = [](const Sphere& s) -> Eigen::Vector3d { return s.center - s.radius * s.center.normalized(); };
  EXPECT_LT((front(r.sphere) - front(from.sphere)).norm(), 1e-12);
  const double moved = (r.sphere.center - from.sphere.center).norm();
  EXPECT_GT(moved, 0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.model_spread(k, k) - from.model_spread(k, k), moved * moved, 1e-15);
  EXPECT_NEAR(r.covariance(3, 3) - from.covariance(3, 3), std::pow(r.sphere.radius - from.sphere.radius, 2), 1e-15);
  EXPECT_GT(r.center_sigma_m.minCoeff(), moved);
}
}  // namespace

TEST(SphereFit, AnInconsistentFitSaysWhetherAHypothesisPassedTheChecks) {
  // localizeFruit's colour pass revisits a drifted fit: one whose hypothesis the checks admitted
  // and whose refinement left them. A check that admits nothing gives no hypothesis at all.
  const Eigen::Vector3d c(0, 0, 0.8);
  std::vector<Eigen::Vector2i> px;
  const auto pts = capPoints(c, 0.04, 0.001, 9, 1.0, &px);
  const AtLeast any(0.0), none(1.0), larger(0.046);
  const auto ok = fit::fitSphere(pts, {}, &px, &any);
  ASSERT_EQ(ok.status, fit::SphereFitStatus::ok) << ok.reason;
  EXPECT_TRUE(ok.hypothesis_admitted);
  const auto nothing = fit::fitSphere(pts, {}, &px, &none);
  EXPECT_EQ(nothing.status, fit::SphereFitStatus::inconsistent);
  EXPECT_FALSE(nothing.hypothesis_admitted);
  // A seed of 50 mm passes, the points pull the refinement to 40 mm, which does not.
  const std::vector<Sphere> seeds = {{c + Eigen::Vector3d(0, 0, 0.01), 0.05}};
  const auto drifted = fit::fitSphere(pts, {}, &px, &larger, nullptr, &seeds);
  EXPECT_EQ(drifted.status, fit::SphereFitStatus::inconsistent) << drifted.reason;
  EXPECT_TRUE(drifted.hypothesis_admitted);
  EXPECT_NEAR(drifted.sphere.radius, 0.04, 0.002);  // the refined sphere is kept for the caller
  EXPECT_NE(drifted.reason.find("refined sphere"), std::string::npos) << drifted.reason;
}

TEST(SphereFit, ARefusedFitTooSmallForTheChecksIsGrownWithinItsSigmaFrontKept) {
  // A 40 mm fit refused by checks that want 41 mm: grown in quarter-sigma steps, its front (the
  // point nearest the camera) kept, to the first admitted size; with a limit the growth cannot
  // reach, or no limit, it stays refused and untouched.
  const Eigen::Vector3d c(0.02, -0.01, 0.9);
  std::vector<Eigen::Vector2i> px;
  const auto pts = capPoints(c, 0.04, 0.002, 4, 1.0, &px);
  const AtLeast needs(0.041);
  fit::SphereFitResult refused = fit::fitSphere(pts, {}, &px, &needs);
  ASSERT_EQ(refused.status, fit::SphereFitStatus::inconsistent) << refused.reason;
  ASSERT_GT(refused.radius_sigma_m, 0);
  const double sigma = refused.radius_sigma_m;
  const int steps = static_cast<int>(std::ceil((0.041 - refused.sphere.radius) / (0.25 * sigma)));
  const double max_r = fit::SphereFitOptions{}.max_radius_m;
  fit::SphereFitResult r = refused;
  EXPECT_FALSE(fit::growToAdmit(needs, 0, max_r, r));  // off
  EXPECT_EQ(r.status, fit::SphereFitStatus::inconsistent);
  EXPECT_FALSE(fit::growToAdmit(needs, 0.25 * (steps - 1), max_r, r));  // one step short
  EXPECT_EQ(r.sphere.radius, refused.sphere.radius);
  EXPECT_EQ(r.covariance, refused.covariance);
  ASSERT_TRUE(fit::growToAdmit(needs, 0.25 * steps + 1, max_r, r));
  EXPECT_EQ(r.status, fit::SphereFitStatus::ok);
  EXPECT_TRUE(r.reason.empty());
  EXPECT_NEAR(r.sphere.radius, refused.sphere.radius + 0.25 * steps * sigma, 1e-12);
  EXPECT_GE(r.sphere.radius, 0.041);
  expectResizedFrontKept(r, refused);
  // Never past the radius bound.
  fit::SphereFitResult capped = refused;
  EXPECT_FALSE(fit::growToAdmit(needs, 0.25 * steps + 1, 0.0405, capped));
  EXPECT_EQ(capped.status, fit::SphereFitStatus::inconsistent);
  // The limit is checked.
  try {
    fit::growToAdmit(needs, 11, max_r, capped);
    FAIL() << "a limit of 11 sigmas was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_sigmas"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit::growToAdmit(needs, 1, 0, capped), Error);
}

TEST(SphereFit, ARefusedFitTooLargeForTheChecksIsShrunkFrontKeptToTheLargestAdmittedSize) {
  // A 40 mm fit that checks wanting at most 33 mm refuse: shrunk in 2 % steps of its radius, its
  // front kept, to the first (largest) admitted size; not past min_share of its radius nor
  // min_radius_m, and untouched where no size is admitted.
  const Eigen::Vector3d c(0.02, -0.01, 0.9);
  std::vector<Eigen::Vector2i> px;
  const auto pts = capPoints(c, 0.04, 0.002, 4, 1.0, &px);
  const fit::SphereFitResult fitted = fit::fitSphere(pts, {}, &px);
  ASSERT_EQ(fitted.status, fit::SphereFitStatus::ok) << fitted.reason;
  fit::SphereFitResult refused = fitted;
  refused.status = fit::SphereFitStatus::inconsistent;  // as a check that refuses it leaves it
  const double r0 = refused.sphere.radius;
  const AtMost needs(0.033);
  const int steps = static_cast<int>(std::ceil((1 - 0.033 / r0) / 0.02 - 1e-9));
  fit::SphereFitResult r = refused;
  ASSERT_TRUE(fit::shrinkToAdmit(needs, 0.5, 0.015, r));
  EXPECT_EQ(r.status, fit::SphereFitStatus::ok);
  EXPECT_NEAR(r.sphere.radius, r0 * (1 - 0.02 * steps), 1e-12);
  EXPECT_LE(r.sphere.radius, 0.033);
  EXPECT_GT(r.sphere.radius, 0.033 - 0.02 * r0) << "the largest size admitted, not a smaller one";
  expectResizedFrontKept(r, refused);
  // Not past min_share of the radius, nor min_radius_m: refused and untouched.
  for (const auto& [share, min_r] : {std::pair{0.9, 0.015}, std::pair{0.5, 0.034}}) {
    fit::SphereFitResult kept = refused;
    EXPECT_FALSE(fit::shrinkToAdmit(needs, share, min_r, kept)) << share << " " << min_r;
    EXPECT_EQ(kept.status, fit::SphereFitStatus::inconsistent);
    EXPECT_EQ(kept.sphere.radius, r0);
    EXPECT_EQ(kept.covariance, refused.covariance);
  }
  // A fit without a sphere is left as it is; the limits are checked.
  fit::SphereFitResult none = refused;
  none.sphere.center.setConstant(std::nan(""));
  EXPECT_FALSE(fit::shrinkToAdmit(needs, 0.5, 0.015, none));
  try {
    fit::shrinkToAdmit(needs, 1.0, 0.015, none);
    FAIL() << "a min_share of 1 was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("min_share"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit::shrinkToAdmit(needs, 0.5, 0, none), Error);
}

TEST(SphereFit, DeterministicForTheSameSeed) {
  auto pts = capPoints({0.01, 0, 0.9}, 0.04, 0.003, 8);
  const auto a = fit::fitSphere(pts), b = fit::fitSphere(pts);
  EXPECT_EQ(a.sphere.center, b.sphere.center);
  EXPECT_EQ(a.sphere.radius, b.sphere.radius);
}

TEST(Baselines, PapersMethodsOnAnExactSphere) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  const Eigen::Vector3d c(0, 0, 0.8);
  s.balls.push_back({c, 0.04});
  const OrganizedCloud cloud = s.render(K);
  const Box box = test::sphereBox(K, c, 0.04);
  // s000: centre-pixel depth (the front, z - r) plus r from the box.
  const auto hu = fit::baselineHu2023(cloud, K, box);
  ASSERT_TRUE(hu.ok) << hu.reason;
  EXPECT_NEAR(hu.center_m.z(), 0.8, 0.003);
  EXPECT_NEAR(hu.radius_m, 0.04, 0.003);
  // s001: the surface point itself.
  const auto an = fit::baselineAndriyanov2023(cloud, K, box);
  ASSERT_TRUE(an.ok) << an.reason;
  EXPECT_NEAR(an.center_m.z(), 0.76, 0.002);
  // Far depths are discarded by s000.
  test::AnalyticScene far;
  far.balls.push_back({{0, 0, 2.5}, 0.04});
  EXPECT_FALSE(fit::baselineHu2023(far.render(K), K, test::sphereBox(K, {0, 0, 2.5}, 0.04)).ok);
  // Invalid boxes are refused.
  EXPECT_FALSE(fit::baselineHu2023(cloud, K, {10, 10, 5, 5}).ok);
  EXPECT_FALSE(fit::baselineAndriyanov2023(cloud, K, {1000, 1000, 1010, 1010}).ok);
  // PCL RANSAC on the exact points.
  std::vector<Eigen::Vector3d> pts;
  for (size_t i = 0; i < cloud.xyz.size(); ++i)
    if (cloud.valid(i)) pts.push_back(cloud.xyz[i].cast<double>());
  const auto pr = fit::baselinePclRansacSphere(pts, 0.025, 0.055);
  ASSERT_TRUE(pr.ok) << pr.reason;
  EXPECT_LT((pr.center_m - c).norm(), 0.002);
}

// fit/sphere_checks: which sphere hypotheses the depth image allows.
TEST(VisibilityCheck, RejectsSpheresTheDepthImageContradicts) {
  const Intrinsics K = test::testIntrinsics();
  const Eigen::Vector3d c(0, 0, 0.8), near(0.03, 0, 0.6);
  test::AnalyticScene s;
  s.balls.push_back({c, 0.04});
  s.balls.push_back({near, 0.04});  // a nearer apple overlapping the target's box
  s.background_z = 1.5;
  const OrganizedCloud cloud = s.render(K);
  const Box box = test::sphereBox(K, c, 0.04);
  const fit::VisibilityCheck check(cloud, K, box, 0.55, 0.055);
  EXPECT_TRUE(check.admits({c, 0.04}));
  // The nearer apple shows its own surface far outside the target's box.
  EXPECT_FALSE(check.admits({near, 0.04}));
  EXPECT_GT(check.evidence({near, 0.04}).outsideBox(), 0.25);
  // A sphere floating in front of the apple: the apple is seen through it.
  EXPECT_FALSE(check.admits({{0, 0, 0.7}, 0.04}));
  EXPECT_GT(check.evidence({{0, 0, 0.7}, 0.04}).seeThrough(), 0.15);
  // A sphere whose disc cannot hold the box.
  EXPECT_FALSE(check.admits({{0.05, 0, 0.8}, 0.02}));
}

TEST(VisibilityCheck, TwoSidedOutlineRefutesASphereGrownIntoTouchingCanopy) {
  // Canopy right behind the fruit's rim (a plane at its centre depth): a bigger sphere through
  // the same cap reaches beyond the box where nothing nearer hides it, so it is refuted; the
  // true sphere is admitted. (The allowance for loose, misregistered boxes, 5 % + 3 px a side,
  // lets a sphere some 30 % too big pass on a fruit this size: see docs/benchmarks.md.)
  const Intrinsics K = test::testIntrinsics(640, 480, 600);  // the apple ~26 px in radius
  const Eigen::Vector3d c(0, 0, 0.8);
  const double r = 0.035;
  test::AnalyticScene s;
  s.balls.push_back({c, r});
  s.background_z = 0.8;
  const OrganizedCloud cloud = s.render(K);
  const Box box = test::sphereBox(K, c, r);
  const fit::VisibilityCheck check(cloud, K, box, 0.76, 0.065);
  EXPECT_TRUE(check.admits({c, r}));
  const Sphere big{{0, 0, 0.765 + 0.05}, 0.05};  // same front point, radius 50 mm
  const auto ev = check.evidence(big);
  EXPECT_GT(ev.refutedSides(6, 0.5), 2);
  EXPECT_FALSE(check.admits(big));
}

namespace {

// A fruit 35 mm in radius at 0.8 m over a background at 1.2 m, its left half hidden by a nearer
// patch (a leaf at 0.7 m); *box: the box of its visible part.
OrganizedCloud leftHalfHiddenFruit(const Intrinsics& K, const Eigen::Vector3d& c, double r, Box* box) {
  const Box full = test::sphereBox(K, c, r);
  const int cut = static_cast<int>(full.center().x());
  test::AnalyticScene s;
  s.balls.push_back({c, r});
  s.background_z = 1.2;
  s.patches.push_back({0, 0, cut, K.height, 0.70});
  *box = full;
  box->x0 = cut;
  return s.render(K);
}

}  // namespace

TEST(VisibilityCheck, TwoSidedOutlineAdmitsAFruitCutShortByAnOccluder) {
  // A nearer patch hides the fruit's left part; the box covers the visible part only. The true
  // sphere reaches beyond the box's left side, where the occluder hides it: admitted.
  const Intrinsics K = test::testIntrinsics();
  const Eigen::Vector3d c(0, 0, 0.8);
  const double r = 0.035;
  Box box;
  const OrganizedCloud cloud = leftHalfHiddenFruit(K, c, r, &box);
  const fit::VisibilityCheck check(cloud, K, box, 0.7, 0.065);
  EXPECT_TRUE(check.admits({c, r}));
  EXPECT_EQ(check.evidence({c, r}).refutedSides(6, 0.5), 0);
}

namespace {

// A fruit at c with radius r rendered over `beyond` (its depth; NaN = none, as sky), with a
// band of band_px pixels without depth on both sides of its outline, as depth sensors leave
// along depth edges (issue 12).
OrganizedCloud fruitWithOutlineBand(const Intrinsics& K, const Eigen::Vector3d& c, double r, float beyond,
                                    int band_px) {
  test::AnalyticScene s;
  s.balls.push_back({c, r});  // no background: beyond the outline is `beyond`
  OrganizedCloud cloud = s.render(K);
  const Box img = test::sphereBox(K, c, r);
  const Eigen::Vector2d ctr = img.center();
  const double rad = img.width() / 2;
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) {
      const double d = (Eigen::Vector2d(x, y) - ctr).norm();
      auto& p = cloud.xyz[cloud.index(x, y)];
      if (std::abs(d - rad) <= band_px) {
        p = Eigen::Vector3f::Constant(std::nanf(""));
      } else if (d > rad) {
        const Eigen::Vector3d v = K.ray({double(x), double(y)});
        p = std::isnan(beyond) ? Eigen::Vector3f(Eigen::Vector3f::Constant(std::nanf("")))
                               : Eigen::Vector3f((v * beyond).cast<float>());
      }
    }
  return cloud;
}

}  // namespace

TEST(VisibilityCheck, ANoDepthBandAtTheOutlineDoesNotHideAGrownSphere) {
  // An 8 px band without depth around the fruit covers where a sphere grown into the
  // canopy overshoots the box: the first depth outwards past the band (canopy at the fruit's
  // centre depth), or none at all (sky), says nothing nearer hides it there.
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  const Eigen::Vector3d c(0, 0, 0.8);
  const double r = 0.035;
  const Box box = test::sphereBox(K, c, r);
  const Sphere big{{0, 0, 0.765 + 0.05}, 0.05};  // same front point, radius 50 mm
  const fit::VisibilityCheckOptions seeing;  // the defaults: 8 px past a band, no depth = open
  ASSERT_GT(seeing.band_search_px, 0);
  ASSERT_TRUE(seeing.no_depth_is_open);
  fit::VisibilityCheckOptions blind = seeing;  // the plain check (withoutRealFrameDefences)
  blind.band_search_px = 0, blind.no_depth_is_open = false;
  for (const float beyond : {0.8f, std::nanf("")}) {
    const OrganizedCloud cloud = fruitWithOutlineBand(K, c, r, beyond, 8);
    const fit::VisibilityCheck check(cloud, K, box, 0.76, 0.065, seeing);
    EXPECT_TRUE(check.admits({c, r})) << "beyond " << beyond;
    EXPECT_FALSE(check.admits(big)) << "beyond " << beyond;
    // Without the search past the band (no-depth samples ignored) nothing refutes it, whether
    // the options turn it off or the caller asks for the plain check of the same grid.
    const fit::VisibilityCheck blind_check(cloud, K, box, 0.76, 0.065, blind);
    EXPECT_TRUE(blind_check.admits(big)) << "beyond " << beyond;
    EXPECT_TRUE(check.admitsIgnoringNoDepthSides(big)) << "beyond " << beyond;
    EXPECT_TRUE(check.admitsIgnoringNoDepthSides({c, r})) << "beyond " << beyond;
    // On seen depth only: the canopy past the band refutes the grown sphere, no depth at all
    // does not (an occluder nearer than the sensor's least range has none either).
    EXPECT_EQ(check.admitsOnSeenDepth(big), std::isnan(beyond)) << "beyond " << beyond;
    EXPECT_TRUE(check.admitsOnSeenDepth({c, r})) << "beyond " << beyond;
  }
  // A 12 px band: the full checks' 8 px search finds nothing past it and takes the side as open;
  // the seen-depth test searches twice as far, finds the canopy and refutes on it.
  const OrganizedCloud wide = fruitWithOutlineBand(K, c, r, 0.8f, 12);
  const fit::VisibilityCheck check(wide, K, box, 0.76, 0.065, seeing);
  EXPECT_FALSE(check.admits(big));
  EXPECT_FALSE(check.admitsOnSeenDepth(big));
  EXPECT_TRUE(check.admitsOnSeenDepth({c, r}));
  const OrganizedCloud sky = fruitWithOutlineBand(K, c, r, std::nanf(""), 12);
  EXPECT_TRUE(fit::VisibilityCheck(sky, K, box, 0.76, 0.065, seeing).admitsOnSeenDepth(big));
}

TEST(VisibilityCheck, TheMixedRingAtTheEndOfAnOutlineBandIsNotSeenThrough) {
  // Issue 12 at 1.0-1.6 m: the no-depth band along the outline ends, inside the fruit, in a
  // pixel of depth mixed with what lies behind (real Azure Kinect frames); at 1.5 m that ring is
  // a sixth of the disc the see-through test samples. It reads behind the true sphere (within
  // its diameter) but is a depth edge, not something seen through: the true sphere is admitted.
  // A sphere floating in front of the fruit still sees the fruit through it.
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  const Eigen::Vector3d c(0, 0, 1.5);
  const double r = 0.037;  // 14.8 px
  OrganizedCloud cloud = fruitWithOutlineBand(K, c, r, 1.8f, 5);
  const Box box = test::sphereBox(K, c, r);
  int mixed = 0;
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) {
      const double d = (Eigen::Vector2d(x, y) - box.center()).norm();
      if (d < box.width() / 2 - 5 && d >= box.width() / 2 - 6.5) {  // the ring inside the band: 5 cm behind
        auto& p = cloud.xyz[cloud.index(x, y)];
        p *= (p.z() + 0.05f) / p.z();
        ++mixed;
      }
    }
  ASSERT_GT(mixed, 40);
  fit::VisibilityCheckOptions every_pixel;
  every_pixel.skip_edge_pixels = false;
  every_pixel.depth_noise = fit::VisibilityCheckOptions{}.depth_noise;
  const fit::VisibilityCheck plain(cloud, K, box, 1.45, 0.065, every_pixel);
  EXPECT_GT(plain.evidence({c, r}).seeThrough(), 0.15);  // the ring alone refuses the fruit
  EXPECT_FALSE(plain.admitsIgnoringNoDepthSides({c, r}));
  const fit::VisibilityCheck check(cloud, K, box, 1.45, 0.065);
  EXPECT_LT(check.evidence({c, r}).seeThrough(), 0.05);
  EXPECT_TRUE(check.admitsIgnoringNoDepthSides({c, r}));
  EXPECT_TRUE(check.admits({c, r}));
  const Sphere floating{{0, 0, 1.4}, r};
  EXPECT_GT(check.evidence(floating).seeThrough(), 0.5);
  EXPECT_FALSE(check.admits(floating));
}

TEST(VisibilityCheck, OutlineSidesAreTheBoxSidesNoOccluderBorders) {
  const Intrinsics K = test::testIntrinsics();
  const Eigen::Vector3d c(0, 0, 0.8);
  const double r = 0.035;
  Box box;
  const OrganizedCloud cloud = leftHalfHiddenFruit(K, c, r, &box);  // a nearer leaf hides the left half
  const fit::VisibilityCheckOptions outline;  // the defaults: a 12 px strip
  ASSERT_GT(outline.edge_strip_px, 0);
  const fit::VisibilityCheck check(cloud, K, box, 0.7, 0.065, outline);
  fit::VisibilityCheckOptions off = outline;
  off.edge_strip_px = 0;
  EXPECT_EQ(fit::VisibilityCheck(cloud, K, box, 0.7, 0.065, off).outlineSides({c, r}), 0u);  // no term
  const unsigned sides = check.outlineSides({c, r});
  EXPECT_EQ(sides, 0b1110u);  // top, right and bottom; not the left, which the leaf cuts
  double out[4];
  check.outlineResiduals({c, r}, sides, out);  // the true sphere reaches beyond the left only
  for (double v : out) EXPECT_LT(v, 0.5);
  check.outlineResiduals({{0, 0, 0.815}, 0.05}, sides, out);  // grown: beyond the open sides
  EXPECT_GT(out[1], 1.0);
  EXPECT_GT(out[2], 1.0);
  EXPECT_GT(out[3], 1.0);
  // A side on the image's edge is cut by it, never an outline.
  const fit::VisibilityCheck at_edge(cloud, K, {0, box.y0, box.x1, box.y1}, 0.7, 0.065, outline);
  EXPECT_EQ(at_edge.outlineSides({c, r}) & 1u, 0u);
}

TEST(VisibilityCheck, TouchSidesAreWhereTheFruitsOutlineMeetsItsBox) {
  // A ball 0.8 m away before a wall, its box exact. Leaves in front beside the box's left side,
  // above and below its middle (where the ball's outline has curved away from that side), border
  // the side without cutting the ball's extent: outlineSides counts them (two thirds of the
  // strip), touchSides, which reads the strip's middle only, does not. Moved down to cover the
  // side's middle, the leaf cuts the box there for both.
  const Intrinsics K = test::testIntrinsics();
  const Eigen::Vector3d c(0, 0, 0.8);
  const double r = 0.035;
  const Box box = test::sphereBox(K, c, r);
  test::AnalyticScene scene;
  scene.balls = {{c, r}};
  scene.background_z = 1.5;
  const int x1 = static_cast<int>(box.x0) - 1, h = static_cast<int>(box.height());
  const int mid = static_cast<int>(box.center().y());
  scene.patches = {{x1 - 10, mid - h / 2, x1, mid - h / 10 - 2, 0.7},
                   {x1 - 10, mid + h / 10 + 3, x1, mid + h / 2, 0.7}};
  const fit::VisibilityCheckOptions o;
  {
    const OrganizedCloud cloud = scene.render(K);
    const fit::VisibilityCheck check(cloud, K, box, 0.7, 0.065, o);
    EXPECT_EQ(check.outlineSides({c, r}) & 1u, 0u);
    EXPECT_EQ(check.touchSides({c, r}), 0b1111u);
  }
  scene.patches = {{x1 - 10, mid - h / 8, x1, mid + h / 8, 0.7}};
  const OrganizedCloud cloud = scene.render(K);
  const fit::VisibilityCheck check(cloud, K, box, 0.7, 0.065, o);
  EXPECT_EQ(check.touchSides({c, r}), 0b1110u);
  fit::VisibilityCheckOptions bad = o;
  bad.touch_span = 0.5;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("touch_span"), std::string::npos) << why;
}

namespace {

// Camera-facing surface points of a spheroid (equatorial radius a, polar ratio rho, unit axis
// u) on the pixel grid of K, depth noise sigma(z) of the default model along the rays.
std::vector<Eigen::Vector3d> spheroidCapPoints(const Eigen::Vector3d& c, double a, double rho, const Eigen::Vector3d& u,
                                               unsigned seed, std::vector<Eigen::Vector2i>* px,
                                               const DepthNoise& noise = DepthNoise{}) {
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  const Box box = test::sphereBox(K, c, a);
  std::mt19937 g(seed);
  std::normal_distribution<double> n(0, 1);
  const double k = 1 / rho - 1;
  auto S = [&](const Eigen::Vector3d& v) { return Eigen::Vector3d(v + k * v.dot(u) * u); };
  std::vector<Eigen::Vector3d> pts;
  for (int y = static_cast<int>(box.y0); y <= static_cast<int>(box.y1); ++y)
    for (int x = static_cast<int>(box.x0); x <= static_cast<int>(box.x1); ++x) {
      const Eigen::Vector3d v = K.ray({double(x), double(y)});  // z = 1
      const double z = sphereDepth(S(v), S(c), a);                // the ray keeps its depth in the stretched frame
      if (!std::isfinite(z)) continue;
      pts.push_back(v * (z + noise.sigma(z) * n(g)));
      px->emplace_back(x, y);
    }
  return pts;
}

fit::SphereFitResult fitThenSpheroid(const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector2i>& px,
                                     fit::SphereFitResult* sphere_out = nullptr) {
  const fit::SphereFitOptions fo;
  fit::SpheroidFitOptions so;
  so.enabled = true;
  const fit::SphereFitResult sphere = fit::fitSphere(pts, fo, &px);
  if (sphere_out) *sphere_out = sphere;
  return fit::refineSpheroid(pts, sphere, fo, so, &px);
}

}  // namespace

TEST(SpheroidFit, AnOblateCapReadsItsEquatorialRadiusAndShape) {
  // An apple 85 % as tall as wide at 0.7 m: the sphere's radius reads short and its centre in
  // front; the spheroid about the camera's up axis recovers both.
  const Eigen::Vector3d c(0.05, -0.02, 0.7), up = -Eigen::Vector3d::UnitY();
  std::vector<Eigen::Vector2i> px;
  const auto pts = spheroidCapPoints(c, 0.04, 0.85, up, 3, &px);
  fit::SphereFitResult sphere;
  const fit::SphereFitResult s = fitThenSpheroid(pts, px, &sphere);
  ASSERT_EQ(sphere.status, fit::SphereFitStatus::ok) << sphere.reason;
  ASSERT_EQ(s.status, fit::SphereFitStatus::ok) << s.reason;
  EXPECT_LT(sphere.sphere.radius, 0.04 - 0.0015);  // the sphere's short reading
  EXPECT_NEAR(s.sphere.radius, 0.04, 0.0006);
  EXPECT_NEAR(s.polar_ratio, 0.85, 0.03);
  EXPECT_GT(s.polar_ratio_sigma, 0);
  EXPECT_LT((s.sphere.center - c).norm(), 0.001);
  EXPECT_LT((s.sphere.center - c).norm(), (sphere.sphere.center - c).norm());
  EXPECT_GE(s.n_inliers, sphere.n_inliers);
}

TEST(SpheroidFit, ItsSigmasCoverTheTruthOnTiltedOblateCaps) {
  // 3 sigma (centre per axis, equatorial radius) covers the truth on caps 0.85-0.95 flat, axes
  // tilted up to 15 degrees from the camera's up (the refinement assumes none).
  int covered = 0, total = 0;
  for (unsigned seed = 0; seed < 16; ++seed) {
    std::mt19937 g(100 + seed);
    std::uniform_real_distribution<double> U(0, 1);
    const double rho = 0.85 + 0.1 * U(g), tilt = 0.26 * U(g), az = 6.283 * U(g);
    const Eigen::Vector3d u(std::sin(tilt) * std::cos(az), -std::cos(tilt), std::sin(tilt) * std::sin(az));
    const Eigen::Vector3d c(-0.1 + 0.2 * U(g), -0.1 + 0.2 * U(g), 0.5 + 0.5 * U(g));
    std::vector<Eigen::Vector2i> px;
    const auto pts = spheroidCapPoints(c, 0.035 + 0.01 * U(g), rho, u, seed, &px);
    const fit::SphereFitResult s = fitThenSpheroid(pts, px);
    ASSERT_EQ(s.status, fit::SphereFitStatus::ok) << s.reason;
    for (int k = 0; k < 3; ++k) covered += std::abs(s.sphere.center[k] - c[k]) <= 3 * s.center_sigma_m[k], ++total;
  }
  EXPECT_GE(covered, 0.9 * total) << covered << " of " << total;
}

TEST(SphereFit, ItsSigmasAllowForFlattenedFruit) {
  // Apples 0.85-0.9 as tall as wide, axes within 15 degrees of the camera's up, half of them
  // with their top behind a leaf: the sphere's centre and radius are off by what the shape
  // moves, which the points' noise does not show. flattening_rms carries it (the truth: the
  // centre and the equatorial radius, what a caliper reads). Measured: 3 sigma covers 100 %
  // of the 96 coordinates with it, 88.5 % without.
  auto coverage = [](double flattening_rms, int* spread_set) {
    fit::SphereFitOptions fo;
    fo.flattening_rms = flattening_rms;
    fo.jackknife_sectors = 0;  // the allowance alone (the jackknife reads most of this shape error too)
    int covered = 0, total = 0;
    for (unsigned seed = 0; seed < 24; ++seed) {
      std::mt19937 g(300 + seed);
      std::uniform_real_distribution<double> U(0, 1);
      const double rho = 0.85 + 0.05 * U(g), tilt = 0.26 * U(g), az = 6.283 * U(g), a = 0.035 + 0.01 * U(g);
      const Eigen::Vector3d u(std::sin(tilt) * std::cos(az), -std::cos(tilt), std::sin(tilt) * std::sin(az));
      const Eigen::Vector3d c(-0.1 + 0.2 * U(g), -0.1 + 0.2 * U(g), 0.5 + 0.5 * U(g));
      std::vector<Eigen::Vector2i> all_px, px;
      const auto all = spheroidCapPoints(c, a, rho, u, seed, &all_px);
      std::vector<Eigen::Vector3d> pts;
      const bool top_hidden = seed % 2 == 1;
      for (size_t i = 0; i < all.size(); ++i)
        if (!top_hidden || (all[i] - c).dot(-Eigen::Vector3d::UnitY()) < 0.2 * a)
          pts.push_back(all[i]), px.push_back(all_px[i]);
      const fit::SphereFitResult s = fit::fitSphere(pts, fo, &px);
      EXPECT_EQ(s.status, fit::SphereFitStatus::ok) << s.reason;
      if (s.status != fit::SphereFitStatus::ok) continue;
      *spread_set += s.shape_spread.norm() > 0;
      for (int k = 0; k < 3; ++k) covered += std::abs(s.sphere.center[k] - c[k]) <= 3 * s.center_sigma_m[k], ++total;
      covered += std::abs(s.sphere.radius - a) <= 3 * s.radius_sigma_m, ++total;
    }
    return double(covered) / total;
  };
  int with_spread = 0, without_spread = 0;
  const double on = coverage(fit::SphereFitOptions{}.flattening_rms, &with_spread);
  const double off = coverage(0, &without_spread);
  EXPECT_GE(on, 0.95) << "off: " << off;
  EXPECT_LT(off, on - 0.1) << "on: " << on;
  EXPECT_EQ(with_spread, 24);
  EXPECT_EQ(without_spread, 0);
}

TEST(SphereFit, ItsSigmasReadErrorSharedByABandOfTheFruitFromTheData) {
  // Round fruit, a ToF camera's noise, and a band across the fruit one radius wide whose depth
  // reads 4-5.2 mm near together (error shared along a stripe: stereo matching streaks,
  // multipath; the real Kinect frames' noise is correlated over 4-8 px): the sphere moves by
  // what the band pulls, which neither the noise model nor the points' scatter shows (the
  // design effect's tiles are smaller), and which no allowance for flattening covers. Leaving
  // groups of the points out (jackknife_sectors) reads it from the data. Measured: 3 sigma
  // covers 72 % of the 96 coordinates without it, 98 % with it; on the same caps without the
  // band the jackknife leaves the sigmas as they were (median ratio 1.00).
  struct Coverage {
    double band = 0, clean_sigma_ratio = 0;
  };
  auto run = [](int sectors, const std::vector<double>& clean_sigmas, std::vector<double>* sigmas_out) {
    fit::SphereFitOptions fo;
    fo.depth_noise = sensorPreset("azure-kinect").noise;  // a ToF camera's: 2 mm at 1 m
    fo.flattening_rms = 0;
    fo.jackknife_sectors = sectors;
    int covered = 0, total = 0;
    for (unsigned seed = 0; seed < 24; ++seed) {
      std::mt19937 g(700 + seed);
      std::uniform_real_distribution<double> U(0, 1);
      const double a = 0.035 + 0.01 * U(g), az = 6.283 * U(g), push = 0.004 + 0.0012 * U(g);
      const Eigen::Vector3d c(-0.1 + 0.2 * U(g), -0.1 + 0.2 * U(g), 0.5 + 0.5 * U(g));
      const Eigen::Vector3d across(std::cos(az), std::sin(az), 0);
      std::vector<Eigen::Vector2i> px;
      std::vector<Eigen::Vector3d> pts =
          spheroidCapPoints(c, a, 1.0, -Eigen::Vector3d::UnitY(), seed, &px, fo.depth_noise);
      const fit::SphereFitResult clean = fit::fitSphere(pts, fo, &px);
      EXPECT_EQ(clean.status, fit::SphereFitStatus::ok) << clean.reason;
      sigmas_out->push_back(clean.center_sigma_m.norm());
      for (Eigen::Vector3d& p : pts)
        if (std::abs((p - c).dot(across)) < 0.5 * a) p -= push * p / p.z();  // nearer along its ray
      const fit::SphereFitResult s = fit::fitSphere(pts, fo, &px);
      EXPECT_EQ(s.status, fit::SphereFitStatus::ok) << s.reason;
      if (s.status != fit::SphereFitStatus::ok) continue;
      EXPECT_EQ(s.jackknife_variance.norm() > 0, sectors > 0);
      for (int k = 0; k < 3; ++k) covered += std::abs(s.sphere.center[k] - c[k]) <= 3 * s.center_sigma_m[k], ++total;
      covered += std::abs(s.sphere.radius - a) <= 3 * s.radius_sigma_m, ++total;
    }
    Coverage out;
    out.band = double(covered) / total;
    if (!clean_sigmas.empty()) {
      std::vector<double> ratio;
      for (size_t k = 0; k < clean_sigmas.size(); ++k) ratio.push_back((*sigmas_out)[k] / clean_sigmas[k]);
      std::nth_element(ratio.begin(), ratio.begin() + ratio.size() / 2, ratio.end());
      out.clean_sigma_ratio = ratio[ratio.size() / 2];
    }
    return out;
  };
  std::vector<double> off_sigmas, on_sigmas;
  const Coverage off = run(0, {}, &off_sigmas);
  const Coverage on = run(fit::SphereFitOptions{}.jackknife_sectors, off_sigmas, &on_sigmas);
  EXPECT_GE(on.band, 0.95) << "off: " << off.band;
  EXPECT_LT(off.band, on.band - 0.15);
  EXPECT_LE(on.clean_sigma_ratio, 1.5);
}

TEST(SphereFit, TheJackknifeIsChecked) {
  fit::SphereFitOptions fo;
  std::string why;
  for (int bad : {-1, 1, 2, 25}) {
    fo.jackknife_sectors = bad;
    EXPECT_FALSE(fo.IsValid(&why)) << bad;
    EXPECT_NE(why.find("jackknife_sectors"), std::string::npos) << why;
  }
  for (int good : {0, 3, 24}) {
    fo.jackknife_sectors = good;
    EXPECT_TRUE(fo.IsValid(&why)) << good << ": " << why;
  }
}

TEST(SphereFit, TheFlatteningAllowanceIsCheckedAndFollowsItsAxis) {
  fit::SphereFitOptions fo;
  std::string why;
  fo.flattening_rms = -0.01;
  EXPECT_FALSE(fo.IsValid(&why));
  EXPECT_NE(why.find("flattening_rms"), std::string::npos) << why;
  fo = {}, fo.flattening_rms = 0.6;
  EXPECT_FALSE(fo.IsValid(&why));
  fo = {}, fo.flattening_axis = Eigen::Vector3d::Zero();
  EXPECT_FALSE(fo.IsValid(&why));
  EXPECT_NE(why.find("flattening_axis"), std::string::npos) << why;
  fo = {}, fo.flattening_axis = Eigen::Vector3d(0, std::nan(""), 1);
  EXPECT_FALSE(fo.IsValid(&why));
  // A fruit seen below its top (a leaf over it): a flattening about the camera's up moves the
  // centre up or down, not sideways (measured: y 2.6 mm, x 0.06 mm); about the view axis it moves
  // the depth.
  std::vector<Eigen::Vector2i> all_px, px;
  const Eigen::Vector3d c(0.0, 0.0, 0.7);
  const auto all = spheroidCapPoints(c, 0.04, 1.0, -Eigen::Vector3d::UnitY(), 7, &all_px);
  std::vector<Eigen::Vector3d> pts;
  for (size_t i = 0; i < all.size(); ++i)
    if ((all[i] - c).y() > -0.2 * 0.04) pts.push_back(all[i]), px.push_back(all_px[i]);
  fo = {};
  const fit::SphereFitResult up = fit::fitSphere(pts, fo, &px);
  fo.flattening_axis = Eigen::Vector3d::UnitZ();
  const fit::SphereFitResult along = fit::fitSphere(pts, fo, &px);
  ASSERT_EQ(up.status, fit::SphereFitStatus::ok) << up.reason;
  ASSERT_EQ(along.status, fit::SphereFitStatus::ok) << along.reason;
  EXPECT_GT(up.shape_spread(1, 1), 100 * up.shape_spread(0, 0));
  EXPECT_GT(up.shape_spread(1, 1), 10 * up.shape_spread(2, 2));
  EXPECT_GT(along.shape_spread(2, 2), 100 * (along.shape_spread(0, 0) + along.shape_spread(1, 1)));
  EXPECT_EQ(up.sphere.center, along.sphere.center);  // only the sigmas follow the axis
  EXPECT_GT(up.center_sigma_m.y(), 2 * along.center_sigma_m.y());
  // A viewpoint-free cloud has no up: no allowance.
  fo = {}, fo.residual = fit::SphereResidual::kOrthogonal;
  EXPECT_EQ(fit::fitSphere(pts, fo, &px).shape_spread, Eigen::Matrix4d::Zero());
}

TEST(SpheroidFit, ASphereStaysASphere) {
  // Where the cap cannot reject a sphere (the polar ratio within 3 sigma of 1), the sphere fit
  // comes back unchanged: its centre and radius vary less.
  int unchanged = 0;
  for (unsigned seed = 0; seed < 12; ++seed) {
    std::vector<Eigen::Vector2i> px;
    const auto pts = spheroidCapPoints({0.02, 0.03, 0.6 + 0.05 * seed}, 0.038, 1.0, -Eigen::Vector3d::UnitY(), seed, &px);
    fit::SphereFitResult sphere;
    const fit::SphereFitResult s = fitThenSpheroid(pts, px, &sphere);
    ASSERT_EQ(s.status, fit::SphereFitStatus::ok);
    if (s.polar_ratio == 1.0) {
      ++unchanged;
      EXPECT_EQ(s.sphere.center, sphere.sphere.center);
      EXPECT_EQ(s.polar_ratio_sigma, 0);
    } else {
      EXPECT_NEAR(s.sphere.radius, 0.038, 0.002);  // a spheroid by chance: still near the truth
    }
  }
  EXPECT_GE(unchanged, 11);  // measured 12 of 12
}

TEST(SpheroidFit, ACapHiddenOnOneSideOfTheEquatorKeepsTheSphere) {
  // Only the lower part of an oblate fruit in view (a leaf over its top half): the profile
  // towards one pole cannot tell the flattening from the centre's height, so the sphere stays.
  const Eigen::Vector3d c(0.02, 0.0, 0.7), up = -Eigen::Vector3d::UnitY();
  std::vector<Eigen::Vector2i> all_px, px;
  const auto all = spheroidCapPoints(c, 0.04, 0.85, up, 5, &all_px);
  std::vector<Eigen::Vector3d> pts;
  for (size_t i = 0; i < all.size(); ++i)
    if ((all[i] - c).dot(up) < 0.1 * 0.04) pts.push_back(all[i]), px.push_back(all_px[i]);
  const fit::SphereFitResult sphere = fit::fitSphere(pts, {}, &px);
  ASSERT_EQ(sphere.status, fit::SphereFitStatus::ok) << sphere.reason;
  fit::SpheroidFitOptions so;
  so.enabled = true;
  const fit::SphereFitResult s = fit::refineSpheroid(pts, sphere, {}, so, &px);
  EXPECT_EQ(s.polar_ratio, 1.0);
  EXPECT_EQ(s.sphere.center, sphere.sphere.center);
}

TEST(SpheroidFit, OptionsAndInputsAreCheckedAndOtherFitsPassThrough) {
  std::vector<Eigen::Vector2i> px;
  const auto pts = spheroidCapPoints({0, 0, 0.7}, 0.04, 0.85, -Eigen::Vector3d::UnitY(), 1, &px);
  const fit::SphereFitOptions fo;
  const fit::SphereFitResult sphere = fit::fitSphere(pts, fo, &px);
  ASSERT_EQ(sphere.status, fit::SphereFitStatus::ok);
  fit::SpheroidFitOptions so;
  so.enabled = true;
  std::string why;
  EXPECT_TRUE(so.IsValid(&why)) << why;
  fit::SpheroidFitOptions bad = so;
  bad.axis_camera = {0, 2, 0};  // not unit
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("axis_camera"), std::string::npos) << why;
  EXPECT_NE(test::errorOf([&] { fit::refineSpheroid(pts, sphere, fo, bad); }).find("axis_camera"), std::string::npos);
  bad = so, bad.min_polar_ratio = 1.2;
  EXPECT_FALSE(bad.IsValid(&why));
  bad = so, bad.prior_sigma = 0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("prior_sigma"), std::string::npos) << why;
  // Not ok, switched off, or a viewpoint-free fit: the fit comes back as it was.
  const std::vector<Eigen::Vector2i> short_px(px.begin(), px.end() - 1);
  EXPECT_NE(test::errorOf([&] { fit::refineSpheroid(pts, sphere, fo, so, &short_px); }).find("pixels"), std::string::npos);
  fit::SphereFitResult failed = sphere;
  failed.status = fit::SphereFitStatus::inconsistent;
  EXPECT_EQ(fit::refineSpheroid(pts, failed, fo, so).sphere.center, sphere.sphere.center);
  fit::SpheroidFitOptions off = so;
  off.enabled = false;
  EXPECT_EQ(fit::refineSpheroid(pts, sphere, fo, off).polar_ratio, 1.0);
  fit::SphereFitOptions ortho = fo;
  ortho.residual = fit::SphereResidual::kOrthogonal;
  EXPECT_EQ(fit::refineSpheroid(pts, sphere, ortho, so).polar_ratio, 1.0);
  EXPECT_NE(fit::refineSpheroid(pts, sphere, fo, so, &px).polar_ratio, 1.0);  // the same fit, refined
  // Inlier indices that are not the points' are the caller's error.
  fit::SphereFitResult stray = sphere;
  stray.inliers.push_back(static_cast<int>(pts.size()));
  EXPECT_NE(test::errorOf([&] { fit::refineSpheroid(pts, stray, fo, so); }).find("inlier"), std::string::npos);
}
