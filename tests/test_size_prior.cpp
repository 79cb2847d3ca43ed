// The frame's size prior (size_prior.hpp): its arithmetic on hand-made fruit, and what it does
// to the fits of generated frames, with every artefact of the simulator and without any.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "pomona/localize.hpp"
#include "pomona/size_prior.hpp"
#include "pomona/sim/camera_model.hpp"
#include "pomona/sim/render.hpp"
#include "pomona/sim/scene.hpp"

namespace pomona {
namespace {

// An ok fruit on the ray through (x, 0, 1) whose radius both the depth and the box read: the
// depth reads r + disagreement / 2, the box r - disagreement / 2, each with sigma `sigma`.
Fruit sizedFruit(double x, double r, double sigma, double disagreement = 0) {
  Fruit f;
  f.status = FruitStatus::ok;
  f.center_m = Eigen::Vector3d(x, 0, 1).normalized() * 1.0;
  f.radius_m = r;
  f.depth_radius_m = r + disagreement / 2;
  f.box_radius_m = r - disagreement / 2;
  f.box_radius_sigma_m = sigma;
  f.radius_sigma_m = f.radius_reading_sigma_m = sigma / std::sqrt(2.0);  // the two readings combined
  f.measured_radius_m = f.radius_m, f.measured_radius_sigma_m = f.radius_sigma_m;
  return f;
}

// An ok fruit whose box read no size (one side of each axis cut short): the depth's alone.
Fruit unsizedFruit(double r, double sigma) {
  Fruit f;
  f.status = FruitStatus::ok;
  f.center_m = Eigen::Vector3d(0, 0.1, 1.2);
  f.radius_m = f.depth_radius_m = f.measured_radius_m = r;
  f.radius_sigma_m = f.radius_reading_sigma_m = f.measured_radius_sigma_m = sigma;
  return f;
}

TEST(SizePrior, EachFruitGetsTheOtherSizedFruitsMeanAndSpread) {
  std::vector<Fruit> fruits;
  for (double r : {0.034, 0.036, 0.038, 0.040, 0.042}) fruits.push_back(sizedFruit(0.01 * fruits.size(), r, 0.002));
  fruits.push_back(unsizedFruit(0.050, 0.010));
  Fruit failed;
  failed.status = FruitStatus::inconsistent;
  fruits.push_back(failed);
  const std::vector<SizePrior> p = frameSizePriors(fruits, {});
  ASSERT_EQ(p.size(), fruits.size());
  // The unsized fruit: all five, mean 38 mm, population spread sqrt(8) mm.
  EXPECT_EQ(p[5].n_sized, 5);
  EXPECT_NEAR(p[5].radius_m, 0.038, 1e-12);
  EXPECT_NEAR(p[5].sigma_m, std::sqrt(8.0) * 1e-3, 1e-9);
  // A sized fruit leaves itself out: the first one sees 36..42 mm.
  EXPECT_EQ(p[0].n_sized, 4);
  EXPECT_NEAR(p[0].radius_m, 0.039, 1e-12);
  EXPECT_NEAR(p[0].sigma_m, std::sqrt(5.0) * 1e-3, 1e-9);
  EXPECT_EQ(p[6].sigma_m, 0) << "a fruit without a fit gets no prior";
}

TEST(SizePrior, APoorlyMeasuredFruitMovesMostOfTheWayAndKeepsItsFront) {
  std::vector<Fruit> fruits;
  // Readings that agree with their sigmas (depth - box = the sigma of the difference: z^2 = 1)
  // scale the sigmas by sqrt(1 / 0.4549): spread the disagreements so their median z^2 is 0.4549.
  const double sigma = 0.002, z = std::sqrt(0.4549) * std::sqrt(2.0) * sigma;
  for (int k = 0; k < 5; ++k) fruits.push_back(sizedFruit(0.01 * k, 0.036 + 0.001 * k, sigma, k % 2 ? z : -z));
  EXPECT_NEAR(readingScale(fruits, {}), 1.0, 1e-9);
  fruits.push_back(unsizedFruit(0.050, 0.012));  // 12 mm against a prior of 38 +- 1.9 (5 % floor)
  const Fruit before = fruits[5];
  applyFrameSizePrior(&fruits, {});
  const Fruit& f = fruits[5];
  const double prior = 0.038, spread = std::max(std::sqrt(2.0) * 1e-3, 0.05 * prior);
  const double w_own = 1 / (0.012 * 0.012), w_prior = 1 / (spread * spread);
  EXPECT_NEAR(f.radius_m, (w_own * 0.050 + w_prior * prior) / (w_own + w_prior), 1e-9);
  EXPECT_LT(f.radius_m - prior, 0.05 * (0.050 - prior)) << "nearly all the way";
  EXPECT_NEAR(f.radius_sigma_m, 1 / std::sqrt(w_own + w_prior), 1e-9);
  EXPECT_EQ(f.measured_radius_m, 0.050);
  EXPECT_EQ(f.measured_radius_sigma_m, 0.012);
  EXPECT_NEAR(f.size_prior_m, prior, 1e-12);
  EXPECT_NEAR(f.size_prior_sigma_m, spread, 1e-12);
  // The front stays where the depth read it; the centre's sigmas are the fit's.
  const Eigen::Vector3d ray = before.center_m->normalized();
  EXPECT_NEAR((*f.center_m - f.radius_m * ray - (*before.center_m - before.radius_m * ray)).norm(), 0, 1e-12);
  EXPECT_EQ(f.center_sigma_m, before.center_sigma_m);
  // A better-measured sized fruit moves less: 1.4 mm against the others' 38.5 +- 1.9 (the 5 %
  // floor): about a third of the way.
  EXPECT_NEAR((fruits[0].radius_m - 0.036) / (fruits[0].size_prior_m - 0.036), 2.0 / (2.0 + 1.925 * 1.925), 0.01);
}

TEST(SizePrior, ReadingsBetterThanTheirSigmasScaleThemDown) {
  std::vector<Fruit> agree, disagree;
  for (int k = 0; k < 6; ++k) {
    agree.push_back(sizedFruit(0.01 * k, 0.036 + 0.001 * k, 0.003, 1e-5));  // a clean frame
    disagree.push_back(sizedFruit(0.01 * k, 0.036 + 0.001 * k, 0.003, 0.02));
  }
  EXPECT_NEAR(readingScale(agree, {}), 0.1, 1e-12) << "bounded below by min_reading_scale";
  EXPECT_GT(readingScale(disagree, {}), 3);
  agree.push_back(unsizedFruit(0.045, 0.004));
  applyFrameSizePrior(&agree, {});
  // 4 mm scaled to 0.4 against 1.9: 4 % of the way to the others' 38.5 mm.
  EXPECT_NEAR(agree.back().radius_m, 0.045, 0.0004) << "trusted as the frame's readings prove to be";
  std::vector<Fruit> few(agree.begin(), agree.begin() + 3);
  EXPECT_EQ(readingScale(few, {}), 1) << "too few sized fruit to tell";
}

TEST(SizePrior, NoFruitMovesByMoreThanItsOwnSigma) {
  // Efron and Morris's limited translation (SizePriorOptions::max_move_sigmas): a sphere 25 mm
  // larger than the others, read to 5 mm, moves 5 mm (without the limit: 22 mm).
  std::vector<Fruit> fruits;
  const double sigma = 0.002, z = std::sqrt(0.4549) * std::sqrt(2.0) * sigma;  // readingScale 1
  for (int k = 0; k < 5; ++k) fruits.push_back(sizedFruit(0.01 * k, 0.036 + 0.001 * k, sigma, k % 2 ? z : -z));
  fruits.push_back(unsizedFruit(0.063, 0.005));
  std::vector<Fruit> unlimited = fruits;
  applyFrameSizePrior(&fruits, {});
  EXPECT_NEAR(fruits.back().radius_m, 0.058, 1e-9);
  SizePriorOptions o;
  o.max_move_sigmas = 0;
  applyFrameSizePrior(&unlimited, o);
  EXPECT_NEAR(unlimited.back().radius_m, 0.0412, 0.0001);
}

TEST(SizePrior, TooFewSizedFruitOrOffChangesNothing) {
  std::vector<Fruit> fruits;
  for (int k = 0; k < 4; ++k) fruits.push_back(sizedFruit(0.01 * k, 0.036 + 0.001 * k, 0.002));
  fruits.push_back(unsizedFruit(0.050, 0.010));
  std::vector<Fruit> off = fruits;
  SizePriorOptions o;
  o.enabled = false;
  applyFrameSizePrior(&off, o);
  EXPECT_EQ(off[4].radius_m, 0.050);
  EXPECT_EQ(off[4].size_prior_sigma_m, 0);
  applyFrameSizePrior(&fruits, {});  // the unsized fruit sees 4 sized ones; each sized one 3
  EXPECT_LT(fruits[4].radius_m, 0.050);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(fruits[k].size_prior_sigma_m, 0) << k;
}

TEST(SizePrior, OptionsAreChecked) {
  std::string why;
  EXPECT_TRUE(SizePriorOptions{}.IsValid(&why)) << why;
  // Each bad value is refused, its field named.
  auto refused = [&](void (*spoil)(SizePriorOptions&), const std::string& field) {
    SizePriorOptions o;
    spoil(o);
    EXPECT_FALSE(o.IsValid(&why)) << field;
    EXPECT_NE(why.find("size_prior." + field), std::string::npos) << why;
  };
  refused([](SizePriorOptions& o) { o.min_sized = 1; }, "min_sized");
  refused([](SizePriorOptions& o) { o.min_spread_fraction = 0; }, "min_spread_fraction");
  refused([](SizePriorOptions& o) { o.max_move_sigmas = -1; }, "max_move_sigmas");
  refused([](SizePriorOptions& o) { o.min_reading_scale = std::nan(""); }, "min_reading_scale");
  LocalizeOptions lo;
  lo.size_prior.min_sized = 0;
  EXPECT_FALSE(lo.IsValid(&why));
  EXPECT_NE(why.find("size_prior.min_sized"), std::string::npos) << why;
}

// Diameter MAE (mm) of the fits of `scenes` generated Azure Kinect frames, scored in [lo, hi] m
// and up to 60 % leaf cover, with and without the prior; fixed seeds.
struct Mae {
  double with = 0, without = 0;
  int n = 0;
};
Mae diameterMae(const std::vector<std::string>& artefacts, double lo, double hi, int scenes) {
  const sim::CameraModel cam = sim::cameraModel("azure-kinect");
  Mae m;
  for (int k = 0; k < scenes; ++k) {
    sim::SceneOptions so;
    so.seed = 1000 + static_cast<std::uint64_t>(k), so.n_apples = 20;
    so.min_distance_m = lo, so.max_distance_m = hi, so.max_occlusion = 0.6;
    so.artefacts = sim::artefactsByNames(artefacts);
    const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
    std::vector<Detection2D> dets;
    std::vector<const sim::AppleTruth*> truth;
    for (const sim::AppleTruth& t : r.truth) {
      if (t.visible_px < 20) continue;
      Detection2D d;
      d.box_px = t.box_px, d.id = t.id;
      dets.push_back(d), truth.push_back(&t);
    }
    LocalizeOptions with;
    with.fit.depth_noise = sensorPreset("azure-kinect").noise;
    LocalizeOptions without = with;
    without.size_prior.enabled = false;
    const std::vector<Fruit> a = localizeFruits(*r.frame.cloud, r.frame.intrinsics, dets, with);
    const std::vector<Fruit> b = localizeFruits(*r.frame.cloud, r.frame.intrinsics, dets, without);
    for (size_t i = 0; i < dets.size(); ++i) {
      const sim::AppleTruth& t = *truth[i];
      if (!a[i].center_m || !b[i].center_m || t.center_m.z() < lo || t.center_m.z() > hi ||
          1 - t.visible_fraction > 0.6)
        continue;
      EXPECT_EQ(a[i].measured_radius_m, b[i].radius_m) << "the prior only adds to the fruit's own reading";
      m.with += 2e3 * std::abs(a[i].radius_m - t.radius_m);
      m.without += 2e3 * std::abs(b[i].radius_m - t.radius_m);
      ++m.n;
    }
  }
  m.with /= m.n, m.without /= m.n;
  return m;
}

TEST(SizePrior, SizesPartlyHiddenFarFruitFromTheFramesOthers) {
  // Every artefact at 1.0-1.6 m (issue 12's Kinect range): 6.2-6.4 -> 5.2-5.5 mm over 40 frames
  // (docs/benchmarks.md); here 4 frames.
  const Mae m = diameterMae({"all"}, 1.0, 1.6, 4);
  ASSERT_GT(m.n, 40);
  EXPECT_LT(m.with, 0.9 * m.without) << m.with << " against " << m.without << " mm over " << m.n;
}

TEST(SizePrior, LeavesTheFitsOfACleanFrameAsTheyWere) {
  // No artefact: the depth and box agree far better than their sigmas say, so the prior is
  // weighed against sigmas scaled down to that (readingScale) and moves nothing that matters.
  const Mae m = diameterMae({"none"}, 0.5, 1.2, 3);
  ASSERT_GT(m.n, 30);
  EXPECT_LT(m.with, m.without + 0.05) << m.with << " against " << m.without << " mm over " << m.n;
}

}  // namespace
}  // namespace pomona
