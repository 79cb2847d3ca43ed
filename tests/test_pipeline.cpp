// pipeline: detections + organized cloud -> fruits (localize.hpp), and the controller's Pipeline
// (pipeline.hpp: one config, targets in the base frame, fusion over frames), on generated scenes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <thread>

#include "pomona/error.hpp"
#include "pomona/fit/sphere_checks.hpp"
#include "pomona/geometry.hpp"
#include "pomona/localize.hpp"
#include "pomona/sim/render.hpp"
#include "scene_util.hpp"
#include "pomona/io/pipeline_config_yaml.hpp"
#include "pomona/pipeline.hpp"
#include "pomona/pose.hpp"
#include "test_util.hpp"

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

namespace {

struct Bias {
  double diam_bias = 0, diam_abs = 0;
  int n = 0, failed = 0;
};

// A rendered frame's truth boxes as bench_localize gives them (every apple with 20 visible
// pixels), and in *truth each one's apple.
std::vector<Detection2D> truthBoxes(const sim::Rendered& r, std::vector<const sim::AppleTruth*>* truth) {
  std::vector<Detection2D> dets;
  for (const auto& t : r.truth)
    if (t.visible_px >= 20) {
      Detection2D d;
      d.box_px = t.box_px;
      dets.push_back(d), truth->push_back(&t);
    }
  return dets;
}

// Every real-frame artefact of issue 12 at once (sim::realWorldArtefacts), each frame's truth
// boxes through localizeFruits (per-frame alignment included), scored on fruit 0.4-1.2 m away
// and up to 60 % hidden, as bench_localize's artefact rows. centre_errors (optional): each
// scored fruit's centre error in metres, in order, NaN where it failed.
Bias artefactScenes(const std::string& camera, const LocalizeOptions& lo, int scenes,
                    const sim::Artefacts& artefacts = sim::realWorldArtefacts(),
                    std::vector<double>* centre_errors = nullptr, double zmin = 0.4, double zmax = 1.2) {
  const sim::CameraModel cam = sim::cameraModel(camera);
  Bias b;
  for (int k = 0; k < scenes; ++k) {
    sim::SceneOptions so;
    so.seed = 1000 + static_cast<std::uint64_t>(k);
    so.n_apples = 20;
    const double zmid = 0.5 * (zmin + zmax);  // half the scenes in each half of the range
    so.min_distance_m = k % 2 ? zmid : zmin, so.max_distance_m = k % 2 ? zmax : zmid;
    so.max_occlusion = 0.6;
    so.artefacts = artefacts;
    const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
    std::vector<const sim::AppleTruth*> scored;
    const std::vector<Detection2D> dets = truthBoxes(r, &scored);
    for (const sim::AppleTruth*& t : scored)  // scored: those in range and up to 60 % hidden
      if (!(1 - t->visible_fraction <= 0.6 && t->center_m.z() >= zmin && t->center_m.z() <= zmax)) t = nullptr;
    const std::vector<Fruit> fruits = localizeFruits(*r.frame.cloud, r.frame.intrinsics, dets, lo);
    for (size_t i = 0; i < dets.size(); ++i) {
      if (!scored[i]) continue;
      if (centre_errors)
        centre_errors->push_back(fruits[i].center_m ? (*fruits[i].center_m - scored[i]->center_m).norm()
                                                    : std::numeric_limits<double>::quiet_NaN());
      if (!fruits[i].center_m) {
        ++b.failed;
        continue;
      }
      const double e = 2 * (fruits[i].radius_m - scored[i]->radius_m);
      b.diam_bias += e, b.diam_abs += std::abs(e), ++b.n;
    }
  }
  b.diam_bias /= std::max(b.n, 1), b.diam_abs /= std::max(b.n, 1);
  return b;
}

// The fruit without a centre in `before` that have one in `now` (centre errors per fruit, NaN:
// none), each expected within `limit` metres of the truth (farther: a sphere on another
// surface) and printed; returns their count, and adds those beyond 12 mm to *far.
int newlyCentred(const std::string& camera, const char* what, const std::vector<double>& before_err,
                 const std::vector<double>& now_err, double limit, int* far) {
  int n = 0;
  for (size_t k = 0; k < now_err.size() && k < before_err.size(); ++k) {
    if (!(std::isnan(before_err[k]) && !std::isnan(now_err[k]))) continue;
    ++n;
    *far += now_err[k] > 0.012;
    EXPECT_LT(now_err[k], limit) << camera << " fruit " << k;
    std::printf("%s: fruit %zu %s, %.1f mm off\n", camera.c_str(), k, what, 1000 * now_err[k]);
  }
  return n;
}

// The defaults against them with one step off (switch_off), on 8 scenes per camera with every
// artefact at 1.0-1.6 m (the real Kinect set's range), the sensors' presets: fewer failures on
// each camera, the diameter MAE within 1.1x, the newly centred fruit within `limit` of the truth;
// returns how many were newly centred, *far those more than 12 mm off.
int defaultsAgainstOneOffAtRange(const char* what, const std::function<void(LocalizeOptions&)>& switch_off,
                                 double limit, int* far) {
  int centred = 0;
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    LocalizeOptions off = lo;
    switch_off(off);
    std::vector<double> now_err, before_err;
    const Bias now = artefactScenes(camera, lo, 8, sim::realWorldArtefacts(), &now_err, 1.0, 1.6);
    const Bias before = artefactScenes(camera, off, 8, sim::realWorldArtefacts(), &before_err, 1.0, 1.6);
    EXPECT_EQ(now_err.size(), before_err.size());
    EXPECT_LT(now.failed, before.failed) << camera;
    centred += newlyCentred(camera, what, before_err, now_err, limit, far);
    EXPECT_LT(now.diam_abs, 1.1 * before.diam_abs) << camera;
    std::printf("%s: failures %d -> %d of %zu, diameter MAE %.1f -> %.1f mm\n", camera.c_str(), before.failed,
                now.failed, now_err.size(), 1000 * before.diam_abs, 1000 * now.diam_abs);
  }
  return centred;
}

}  // namespace

TEST(Localize, RealFrameArtefactsTogetherDoNotGrowTheFit) {
  // With canopy against the fruit, no-depth bands at outlines, correlated noise, sparse depth,
  // misregistered loose boxes and oblate fruit all at once, a sphere grown into the canopy fits
  // the points best where nothing in the depth image refutes it. The defences, on by default
  // (the colour pass, the first depth past a no-depth band, the box outline term, hypotheses
  // from the box's angular size, in a second pass on such fits), cut the diameter bias by half
  // or more and the absolute error by a fifth or more against the plain fit
  // (withoutRealFrameDefences; measured here +7.4 -> +2.3 mm RealSense, +6.0 -> +2.4 mm Kinect,
  // MAE 9.8 -> 5.9 and 8.4 -> 5.2 mm; the sanitizer build's arithmetic takes other RANSAC paths:
  // +7.8 -> +0.0 and +4.7 -> +0.7 mm, MAE 9.9 -> 4.6 and 8.2 -> 5.8 mm; before the colour pass
  // the bias cut was 27 % and 60 %) and fail on no more fruits (11 -> 11, 12 -> 9).
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    const LocalizeOptions without = withoutRealFrameDefences(lo);
    const Bias now = artefactScenes(camera, lo, 6), before = artefactScenes(camera, without, 6);
    ASSERT_GE(now.n, 50) << camera;
    EXPECT_LT(now.diam_bias, 0.5 * before.diam_bias) << camera << ": " << now.diam_bias << " vs " << before.diam_bias;
    EXPECT_LT(now.diam_abs, 0.8 * before.diam_abs) << camera;
    EXPECT_LT(now.diam_bias, 0.004) << camera;
    EXPECT_LE(now.failed, before.failed) << camera;
    std::printf("%s: diameter bias %+.1f -> %+.1f mm, MAE %.1f -> %.1f mm, failures %d -> %d\n", camera.c_str(),
                1000 * before.diam_bias, 1000 * now.diam_bias, 1000 * before.diam_abs, 1000 * now.diam_abs,
                before.failed, now.failed);
  }
}

TEST(Localize, LeavesOfAnotherColourAgainstTheRimStayOutOfTheFit) {
  // Canopy pressed against the fruit, boxes drawn loose and no-depth bands at the outlines: the
  // leaves inside the box lie in the fruit's depth window, and a sphere grown past the fruit
  // absorbs them. Their colour differs from the fruit's; the colour pass refits without them
  // (cloud/fruit_colour.hpp), and the boxes are sized to the fruit's colour first
  // (cloud/box_looseness.hpp). Against the same defaults with the colour off, the diameter bias
  // falls by a third or more (measured on these scenes: RealSense +6.5 -> +2.1 mm, Kinect +4.4
  // -> +1.2 mm), the absolute error by a fifth or more (7.0 -> 3.6, 4.9 -> 2.1 mm); failures
  // 8 -> 1 and 4 -> 1 (the rescue); a fruit or two may change status through the frame's box
  // alignment, which re-estimates from the changed fits.
  const sim::Artefacts art = sim::artefactsByNames({"canopy", "loose_boxes", "silhouette_bands"});
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    LocalizeOptions grey = lo;
    grey.colour.enabled = false;
    const Bias now = artefactScenes(camera, lo, 6, art), before = artefactScenes(camera, grey, 6, art);
    ASSERT_GE(now.n, 50) << camera;
    EXPECT_LT(now.diam_bias, 0.67 * before.diam_bias) << camera << ": " << now.diam_bias << " vs " << before.diam_bias;
    EXPECT_LT(now.diam_abs, 0.8 * before.diam_abs) << camera << ": " << now.diam_abs << " vs " << before.diam_abs;
    EXPECT_LE(now.failed, before.failed + 2) << camera;
    std::printf("%s: diameter bias %+.1f -> %+.1f mm, MAE %.1f -> %.1f mm, failures %d -> %d of %d\n", camera.c_str(),
                1000 * before.diam_bias, 1000 * now.diam_bias, 1000 * before.diam_abs, 1000 * now.diam_abs,
                before.failed, now.failed, now.n + now.failed);
  }
}

TEST(Localize, TheColourPassMendsAFitThatDriftedIntoTheCanopy) {
  // Every artefact at once: RANSAC's sphere passes the image checks, but its refinement takes
  // the points of the canopy pressed against the fruit and grows out of them ("inconsistent",
  // fit::SphereFitResult::hypothesis_admitted). The colour pass refits such a drifted fit
  // without the points of another colour where the depth can tell a fruit from a leaf. Against
  // the colour pass on ok fits only, on bench_localize's `all` scenes: failures never rise,
  // some fruit are mended, most within 12 mm of the truth and none on another surface (60 mm),
  // the diameter MAE within 15 % (mended fits move the frame's box alignment, and with it other
  // fits, both ways). Measured (the rescue off in both): failures 21 -> 17 RealSense,
  // 19 -> 18 Kinect, mended 3.4-4.7 mm off but one: a leaf behind a fruit 42 % hidden, 53 mm off,
  // whose points read the fruit's colour through the colour-to-depth offset the frame's alignment
  // left (4.7 px read for 6.5; docs/benchmarks.md, the fourteenth session). Before the boxes were
  // sized from colour 16 -> 14 and 23 -> 19, each within 12 mm. The sanitizer build, whose
  // arithmetic takes other RANSAC paths: 20 -> 19 and 13 -> 11, mended 2.7-16.1 mm off, MAE
  // 3.8 -> 4.0 and 3.7 -> 4.1 mm.
  int mended = 0, mended_far = 0;
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    lo.colour.rescue_failures = false;  // this mechanism alone (the rescue finds some of them too)
    lo.colour.inner_refit_share = 0;    // ... and the inner refit (it takes what the colour pass leaves)
    lo.grow_to_admit_sigmas = 0;        // ... and the growth of fits too small for the checks (likewise)
    LocalizeOptions ok_only = lo;
    ok_only.colour.refit_drifted = false;
    std::vector<double> now_err, before_err;
    const Bias now = artefactScenes(camera, lo, 12, sim::realWorldArtefacts(), &now_err);
    const Bias before = artefactScenes(camera, ok_only, 12, sim::realWorldArtefacts(), &before_err);
    ASSERT_EQ(now_err.size(), before_err.size());
    EXPECT_LE(now.failed, before.failed) << camera;
    mended += newlyCentred(camera, "mended", before_err, now_err, 0.060, &mended_far);
    EXPECT_LT(now.diam_abs, 1.15 * before.diam_abs) << camera;
    std::printf("%s: failures %d -> %d, diameter MAE %.1f -> %.1f mm\n", camera.c_str(), before.failed, now.failed,
                1000 * before.diam_abs, 1000 * now.diam_abs);
  }
  EXPECT_GE(mended, 1);
  EXPECT_LE(3 * mended_far, mended);  // most within 12 mm
}

TEST(Localize, TheInnerRefitCentresFruitWhoseFitDriftedAtRange) {
  // Every artefact at once, 1.0-1.6 m (the real Kinect set's range): RANSAC's sphere passes the
  // image checks and its refinement leaves them, grown by the canopy pressed against the fruit or
  // shrunk by the mixed depth at its outline. Where neither the colour pass nor the rescue mends
  // it, it is refitted on the fruit-coloured points of the inner half of its box
  // (FruitColourOptions::inner_refit_share) with the full checks. Against that off: failures fall
  // on each camera, the newly centred fruit lie mostly within 12 mm of the truth and none on
  // another surface (40 mm), the diameter MAE no worse than 1.1x. Measured (8 scenes each):
  // failures 49 -> 41 of 143 RealSense, 31 -> 29 of 151 Kinect; the 12 centred 0.7-11.5 mm off;
  // diameter MAE 7.2 -> 6.8 and 6.6 -> 6.4 mm (the frame's box alignment moves with the new fits).
  // With the growth of fits too small for their box (twentieth session): 48 -> 40 and 25 -> 22,
  // MAE 5.4 -> 5.3 and 5.4 -> 4.9 mm.
  int centred_far = 0;
  const int centred = defaultsAgainstOneOffAtRange(
      "centred", [](LocalizeOptions& off) { off.colour.inner_refit_share = 0; }, 0.040, &centred_far);
  EXPECT_LE(3 * centred_far, centred);  // most within 12 mm
}

TEST(Localize, AFitTooSmallForItsBoxAtRangeIsGrownWithinItsSigma) {
  // Every artefact at once, 1.0-1.6 m: the depth of a far fruit's middle (the no-depth band eats
  // its outline) reads the curvature of a flattened fruit, tighter than its equator, and the box
  // test refuses the fit (25-27 mm for fruit of 30-33 mm). Grown with its front kept within its
  // radius sigma (LocalizeOptions::grow_to_admit_sigmas), it is a fit. Against that off: fewer
  // failures on each camera, no diameter MAE worse than 1.1x, the newly centred fruit mostly
  // within 12 mm, none beyond 60 mm. A few land on a neighbouring surface the checks admit once
  // grown (bench_localize, 3 x 20 scenes at 1.0-1.6 m: 4 of the 95 newly centred Kinect fruit
  // 22-52 mm off). Measured (8 scenes each, the sensors' presets): failures 41 -> 40 of 143
  // RealSense (only where the depth can tell a fruit from a leaf: Kinect's band is far
  // narrower), 29 -> 22 of 151 Kinect, the 9 newly centred 1.1-9.4 mm off; diameter MAE 5.3 ->
  // 5.3 and 5.5 -> 4.9 mm (the frame's box alignment and size prior move with the new fits). The
  // sanitizer build, whose arithmetic takes other RANSAC paths: 43 -> 42 and 25 -> 20, the 6
  // newly centred 4.4-15.2 mm off but one, 46.6 mm; MAE 7.1 -> 7.1 and 5.2 -> 5.6 mm.
  int centred_far = 0;
  const int centred = defaultsAgainstOneOffAtRange(
      "grown", [](LocalizeOptions& off) { off.grow_to_admit_sigmas = 0; }, 0.060, &centred_far);
  EXPECT_GT(centred, 0);
  EXPECT_LE(3 * centred_far, centred);  // most within 12 mm
  // The option is checked; withoutRealFrameDefences turns it off.
  LocalizeOptions bad;
  std::string why;
  bad.grow_to_admit_sigmas = -1;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("grow_to_admit_sigmas"), std::string::npos) << why;
  EXPECT_EQ(withoutRealFrameDefences(LocalizeOptions{}).grow_to_admit_sigmas, 0);
  EXPECT_GT(withRealFrameDefences(withoutRealFrameDefences(LocalizeOptions{})).grow_to_admit_sigmas, 0);
}

TEST(Localize, TheInnerRefitShareIsChecked) {
  LocalizeOptions lo;
  std::string why;
  for (double bad : {-0.1, 1.5, std::nan("")}) {
    lo.colour.inner_refit_share = bad;
    EXPECT_FALSE(lo.IsValid(&why)) << bad;
    EXPECT_NE(why.find("inner_refit_share"), std::string::npos) << why;
  }
  lo.colour.inner_refit_share = 0;
  EXPECT_TRUE(lo.IsValid(&why)) << why;
}

TEST(Localize, TheColourRescueFindsAFruitHalfHiddenBehindTheLeavesOfItsDepthWindow) {
  // No-depth bands at every depth edge leave a fruit half hidden by leaves a quarter of its
  // pixels' depth; the leaves in its depth window outnumber its points and RANSAC finds no sphere
  // the checks admit ("inconsistent"). The rescue fits the points whose colour the surround does
  // not hold. Against it off, on bench_localize's `silhouette_bands` and `all` scenes: no more
  // failures on any camera and fewer over all, rescued fruit mostly within 15 mm of the truth and
  // none on another surface (40 mm), the diameter MAE no worse than 1.15x. Measured when it
  // landed: silhouette_bands 7 -> 3 RealSense, 5 -> 1 Kinect; all 11 -> 5 and 10 -> 6; rescued
  // 0.3-12.2 mm off but one, 23.6 mm (Kinect, every artefact: a fit grown 21 mm on a fruit's points
  // and the canopy's beside it); the MAE within 0.2 mm. Since the second pass takes the first's
  // fits as hints (twenty-second session) it finds most of the Kinect's itself: 6 -> 3, 2 -> 0;
  // 6 -> 3, 2 -> 2.
  int rescued = 0, rescued_far = 0, failed_now = 0, failed_before = 0;
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    for (const char* artefact : {"silhouette_bands", "all"}) {
      LocalizeOptions lo;
      lo.fit.depth_noise = sensorPreset(camera).noise;
      LocalizeOptions off = lo;
      off.colour.rescue_failures = false;
      const sim::Artefacts a =
          std::string(artefact) == "all" ? sim::realWorldArtefacts() : sim::artefactsByName(artefact);
      std::vector<double> now_err, before_err;
      const Bias now = artefactScenes(camera, lo, 8, a, &now_err);
      const Bias before = artefactScenes(camera, off, 8, a, &before_err);
      ASSERT_EQ(now_err.size(), before_err.size());
      EXPECT_LE(now.failed, before.failed) << camera << " " << artefact;
      failed_now += now.failed, failed_before += before.failed;
      for (size_t k = 0; k < now_err.size(); ++k) {
        if (!(std::isnan(before_err[k]) && !std::isnan(now_err[k]))) continue;
        ++rescued;
        rescued_far += now_err[k] > 0.015;
        EXPECT_LT(now_err[k], 0.040) << camera << " " << artefact << " fruit " << k;
        std::printf("%s %s: fruit %zu rescued, %.1f mm off\n", camera.c_str(), artefact, k, 1000 * now_err[k]);
      }
      EXPECT_LT(now.diam_abs, 1.15 * before.diam_abs) << camera << " " << artefact;
      std::printf("%s %s: failures %d -> %d, diameter MAE %.1f -> %.1f mm\n", camera.c_str(), artefact, before.failed,
                  now.failed, 1000 * before.diam_abs, 1000 * now.diam_abs);
    }
  }
  EXPECT_LT(failed_now, failed_before);
  EXPECT_GE(rescued, 4);
  EXPECT_LE(5 * rescued_far, rescued);  // mostly within 15 mm
}

TEST(Localize, TheOptInSpheroidReadsAnOblateFruitsEquatorialDiameter) {
  // Oblate fruit (height / width 0.85-1, stem up within 25 degrees): a sphere on the visible cap
  // reads the diameter short (measured on these scenes: RealSense -2.3 mm, Kinect -2.4 mm); the
  // spheroid about the camera's up axis, where the cap shows one at 3 sigma towards both poles,
  // takes a third to a half of that away (-1.5, -1.3 mm; MAE 2.6 -> 2.1 and 2.7 -> 1.9 mm: fruit
  // near round and caps hidden on one side keep the sphere; the sanitizer build, whose arithmetic
  // takes other RANSAC paths: -2.1 -> -1.5 and -1.9 -> -1.0 mm). Spheres stay spheres: on round
  // fruit the error grows by at most a fifth (measured 0.73 -> 0.77 and 0.46 -> 0.47 mm).
  const sim::Artefacts oblate = sim::artefactsByName("oblate"), round = sim::artefactsByName("none");
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    LocalizeOptions sphere;
    sphere.fit.depth_noise = sensorPreset(camera).noise;
    ASSERT_FALSE(sphere.shape.enabled);  // opt-in
    // The spheroid takes no box reading, so no frame size prior (size_prior.hpp) either: the
    // sphere it is measured against is the one without it (with it, the sanitizer build's RealSense
    // sphere read these scenes at MAE 2.46 mm against the spheroid's 2.22, not the 0.9x asked).
    sphere.size_prior.enabled = false;
    // Nor the box sigma the frame measures (box_sigma_from_colour): the spheroid's own box term
    // weighs the box by the edge model, and so does the sphere it is measured against (with the
    // frame's sigma the sanitizer build's round Kinect spheres read 0.32 mm against its 0.40).
    sphere.box_sigma_from_colour = false;
    LocalizeOptions spheroid = sphere;
    spheroid.shape.enabled = true;
    const Bias before = artefactScenes(camera, sphere, 6, oblate), now = artefactScenes(camera, spheroid, 6, oblate);
    ASSERT_GE(now.n, 50) << camera;
    EXPECT_LT(before.diam_bias, -0.0015) << camera;
    EXPECT_LT(std::abs(now.diam_bias), 0.8 * std::abs(before.diam_bias)) << camera << ": " << now.diam_bias;
    EXPECT_LT(now.diam_abs, 0.9 * before.diam_abs) << camera;
    EXPECT_EQ(now.failed, before.failed) << camera;
    const Bias round_before = artefactScenes(camera, sphere, 4, round), round_now = artefactScenes(camera, spheroid, 4, round);
    EXPECT_LT(round_now.diam_abs, 1.2 * round_before.diam_abs) << camera;
    std::printf("%s oblate: diameter bias %+.1f -> %+.1f mm, MAE %.1f -> %.1f mm; round MAE %.2f -> %.2f mm\n",
                camera.c_str(), 1000 * before.diam_bias, 1000 * now.diam_bias, 1000 * before.diam_abs,
                1000 * now.diam_abs, 1000 * round_before.diam_abs, 1000 * round_now.diam_abs);
  }
}

TEST(Localize, TheBoxsAngularSizeJoinsTheRadiusWhereTheDepthCapIsSmall) {
  // At the real set's range (1.0-1.6 m) with every artefact, a 5 px band on a 14 px fruit leaves
  // a cap whose curvature reads the radius to about 10 mm; the box's angular size at the
  // depth's front range reads it to a few. Combined, the diameter error falls (measured here
  // 10.9 -> 8.0 mm RealSense, 8.0 -> 6.4 mm Kinect), and no fruit's status changes: the box
  // only joins a fit that is ok, after the box alignment was estimated from the depth's own
  // spheres.
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    LocalizeOptions off = lo;
    off.fuse_box_radius = false;
    const sim::Artefacts all = sim::realWorldArtefacts();
    const Bias now = artefactScenes(camera, lo, 4, all, nullptr, 1.0, 1.6);
    const Bias before = artefactScenes(camera, off, 4, all, nullptr, 1.0, 1.6);
    ASSERT_GE(now.n, 40) << camera;
    EXPECT_EQ(now.failed, before.failed) << camera;
    EXPECT_LT(now.diam_abs, 0.9 * before.diam_abs) << camera;
    EXPECT_LT(std::abs(now.diam_bias), std::abs(before.diam_bias) + 0.0015) << camera;
    std::printf("%s at 1.0-1.6 m: diameter MAE %.1f -> %.1f mm, bias %+.1f -> %+.1f mm\n", camera.c_str(),
                1000 * before.diam_abs, 1000 * now.diam_abs, 1000 * before.diam_bias, 1000 * now.diam_bias);
  }
}

TEST(Localize, TheBoxIsReadOnlyOnAxesWhoseSidesAreTheFruitsOutline) {
  // One ball 1.5 m away (14 px in radius at f = 560) before a far wall, 3 mm of depth noise.
  const Intrinsics K = test::testIntrinsics(640, 480, 560);
  const Eigen::Vector3d c(0.05, -0.02, 1.5);
  const double r = 0.037;
  test::AnalyticScene scene;
  scene.balls = {{c, r}};
  scene.background_z = 3.0;
  LocalizeOptions lo;
  lo.fit.depth_noise = {0.003, 0.0, 0.0};
  const Box exact = test::sphereBox(K, c, r);
  double depth_abs = 0, fused_abs = 0;
  int big_fitted = 0;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const OrganizedCloud cloud = scene.render(K, 0.003, seed);
    Detection2D d;
    d.box_px = exact;
    const Fruit f = localizeFruits(cloud, K, {d}, lo)[0];
    ASSERT_TRUE(f.center_m) << toString(f.status);
    ASSERT_GT(f.box_radius_sigma_m, 0);
    EXPECT_NEAR(f.box_radius_m, r, 0.02 * r);  // an exact box reads the radius within 2 %
    EXPECT_LT(f.radius_sigma_m, f.box_radius_sigma_m);
    // The front stays where the depth read it: the centre moved along its ray by the change.
    const Fruit d_only = localizeFruits(cloud, K, {d}, [&] {
      LocalizeOptions o = lo;
      o.fuse_box_radius = false;
      return o;
    }())[0];
    ASSERT_TRUE(d_only.center_m);
    EXPECT_DOUBLE_EQ(f.depth_radius_m, d_only.radius_m);
    EXPECT_NEAR(f.center_m->norm() - f.radius_m, d_only.center_m->norm() - d_only.radius_m, 1e-9);
    EXPECT_LT(f.center_m->normalized().cross(d_only.center_m->normalized()).norm(), 1e-9);
    depth_abs += std::abs(d_only.radius_m - r), fused_abs += std::abs(f.radius_m - r);
    // A box half again the fruit's size (two fruit in one box, say) is not read.
    Detection2D big;
    big.box_px = {exact.x0 - 0.3 * exact.width(), exact.y0 - 0.3 * exact.height(), exact.x1 + 0.3 * exact.width(),
                  exact.y1 + 0.3 * exact.height()};
    const Fruit g = localizeFruits(cloud, K, {big}, lo)[0];
    if (g.center_m) {
      ++big_fitted;
      EXPECT_EQ(g.box_radius_sigma_m, 0);
      EXPECT_EQ(g.radius_m, g.depth_radius_m);
    }
  }
  EXPECT_GE(big_fitted, 2);
  EXPECT_LT(fused_abs, depth_abs);
  // A leaf in front of the ball's left third: the box of the visible part is cut on the left, a
  // side the strip outside shows hidden, so only the vertical axis is read (both would read
  // about a sixth low).
  scene.patches = {{0, 0, static_cast<int>(exact.x0 + exact.width() / 3), 480, 1.3}};
  const OrganizedCloud cloud = scene.render(K, 0.003, 9);
  Detection2D cut;
  cut.box_px = {exact.x0 + exact.width() / 3, exact.y0, exact.x1, exact.y1};
  const Fruit f = localizeFruits(cloud, K, {cut}, lo)[0];
  ASSERT_TRUE(f.center_m) << toString(f.status);
  ASSERT_GT(f.box_radius_sigma_m, 0) << "the vertical axis is the fruit's outline on both sides";
  EXPECT_NEAR(f.box_radius_m, r, 0.03 * r);
}

// A scene of bench_localize's artefact rows: every artefact, 20 apples up to 60 % hidden, between
// min_m and max_m away.
sim::Rendered artefactScene(const sim::CameraModel& cam, std::uint64_t seed, double min_m, double max_m) {
  sim::SceneOptions so;
  so.seed = seed;
  so.n_apples = 20;
  so.min_distance_m = min_m, so.max_distance_m = max_m;
  so.max_occlusion = 0.6;
  so.artefacts = sim::realWorldArtefacts();
  return sim::render(sim::generateScene(so, cam), cam, so.seed);
}

// Scene k of the rows at the real set's range (--artefact-range 1.0 1.6): the even scenes at
// 1.0-1.3 m, the odd at 1.3-1.6 m.
sim::Rendered farArtefactScene(const sim::CameraModel& cam, int k, std::uint64_t seed) {
  return k % 2 ? artefactScene(cam, seed, 1.3, 1.6) : artefactScene(cam, seed, 1.0, 1.3);
}

TEST(Localize, ABoxMuchSmallerThanASphereGrownIntoTheCanopyStillReadsTheRadius) {
  // At 1.0-1.6 m with every artefact a sphere fitted to a fruit's small cap grows into the leaves
  // pressed against its rim: its image half again as wide as a box whose sides are the fruit's own
  // outline (touchSides). Until the twenty-second session such a box was not read (its reading
  // under 1 / 1.5 of the depth's) and those fits kept the depth's size, tens of millimetres off
  // (docs/benchmarks.md). Read, it carries their size by its weight.
  int n = 0;
  double depth_abs = 0, fused_abs = 0;
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    const sim::CameraModel cam = sim::cameraModel(camera);
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    for (int k = 0; k < 20; ++k) {
      const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(k);
      const sim::Rendered r = farArtefactScene(cam, k, seed);
      std::vector<const sim::AppleTruth*> truth;
      const std::vector<Detection2D> dets = truthBoxes(r, &truth);
      const std::vector<Fruit> fruits = localizeFruits(*r.frame.cloud, r.frame.intrinsics, dets, lo);
      for (size_t i = 0; i < fruits.size(); ++i) {
        const Fruit& f = fruits[i];
        if (!f.center_m || !(f.box_radius_sigma_m > 0) || !(1.5 * f.box_radius_m < f.depth_radius_m)) continue;
        ++n;
        const double r_true = truth[i]->radius_m;
        // The fused radius (before the frame's size prior moved it) lies between the two readings.
        EXPECT_LT(f.measured_radius_m, f.depth_radius_m) << camera << " seed " << seed;
        EXPECT_GT(f.measured_radius_m, f.box_radius_m - 1e-9) << camera << " seed " << seed;
        depth_abs += std::abs(f.depth_radius_m - r_true), fused_abs += std::abs(f.measured_radius_m - r_true);
      }
    }
  }
  ASSERT_GE(n, 3) << "the scenes hold fits half again as large as their box, read";
  EXPECT_LT(fused_abs, 0.5 * depth_abs);
  std::printf("%d fits half again their box's size: radius MAE %.1f (depth) -> %.1f mm (with the box)\n", n,
              1000 * depth_abs / n, 1000 * fused_abs / n);
}

TEST(Localize, AFitTheFullChecksRefuteIsShrunkToTheLargestSizeTheyAdmit) {
  // At 1.0-1.6 m with every artefact, pass 1's checks (the no-depth sides left out) admit spheres
  // grown into the canopy pressed against the fruit, which the full checks refute; where pass 2's
  // refit failed too, such a fit stayed ok at its grown size (the twenty-second session: 47 of 666
  // ok Kinect fits, those without a box reading +27.5 mm). Now, where depth seen past the box's sides refutes it,
  // it is shrunk, its front kept, until the full checks admit it. Each fruit is fitted alone with
  // the frame's alignment, with the shrink and without it.
  const std::string camera = "azure-kinect";
  const sim::CameraModel cam = sim::cameraModel(camera);
  LocalizeOptions on;
  on.fit.depth_noise = sensorPreset(camera).noise;
  LocalizeOptions off = on;
  off.shrink_to_admit_share = 0;
  int n = 0, n_ok = 0;
  double before_abs = 0, after_abs = 0, depth_before_abs = 0, depth_after_abs = 0;
  for (int k = 0; k < 20; ++k) {
    const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(k);
    const sim::Rendered r = farArtefactScene(cam, k, seed);
    const OrganizedCloud& cloud = *r.frame.cloud;
    const Intrinsics& K = r.frame.intrinsics;
    std::vector<const sim::AppleTruth*> truth;
    const std::vector<Detection2D> dets = truthBoxes(r, &truth);
    BoxAlignment aligned;
    localizeFruits(cloud, K, dets, on, &aligned);
    LocalizeOptions a = on, b = off;
    a.box_alignment = b.box_alignment = aligned;
    for (size_t i = 0; i < dets.size(); ++i) {
      fit::SphereFitResult shrunk_fit;
      const Fruit shrunk = localizeFruit(cloud, K, dets[i], a, nullptr, &shrunk_fit),
                  kept = localizeFruit(cloud, K, dets[i], b);
      ASSERT_EQ(shrunk.status, kept.status) << "seed " << seed << " fruit " << i << ": the shrink changes no status";
      if (!kept.center_m) continue;
      ++n_ok;
      if (shrunk.depth_radius_m == kept.depth_radius_m) continue;
      ++n;
      EXPECT_LT(shrunk.depth_radius_m, kept.depth_radius_m) << "seed " << seed << " fruit " << i;
      // The move is in the depth's sigma (the box's reading may narrow the fused one).
      EXPECT_GE(shrunk_fit.radius_sigma_m, kept.depth_radius_m - shrunk.depth_radius_m);
      const double r_true = truth[i]->radius_m;
      depth_before_abs += std::abs(kept.depth_radius_m - r_true);
      depth_after_abs += std::abs(shrunk.depth_radius_m - r_true);
      before_abs += std::abs(kept.measured_radius_m - r_true);
      after_abs += std::abs(shrunk.measured_radius_m - r_true);
    }
  }
  ASSERT_GE(n, 3) << "the scenes hold fits the full checks refute";
  EXPECT_LT(n, n_ok / 10) << "only a few fits are refuted";
  EXPECT_LT(depth_after_abs, 0.6 * depth_before_abs);
  EXPECT_LT(after_abs, 0.7 * before_abs);
  std::printf("%d of %d fits shrunk: depth's radius MAE %.1f -> %.1f mm, the fit's (box joined) %.1f -> %.1f mm\n", n,
              n_ok, 1000 * depth_before_abs / n, 1000 * depth_after_abs / n, 1000 * before_abs / n,
              1000 * after_abs / n);
}

TEST(Localize, AFruitWhoseSideAnOccluderTooNearForDepthHidesIsNotShrunk) {
  // A RealSense fruit at 0.41 m, a third hidden by a leaf inside the D415's 0.3 m least range:
  // past the box's left side the leaf has no depth, which the full checks take as open, so they
  // refute even the true sphere. Its fit is right, and the shrink must not move it: no depth past
  // a side is no evidence that the fruit ends there.
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = 1015;
  so.n_apples = 20;
  so.min_distance_m = 0.4, so.max_distance_m = 0.8;
  so.max_occlusion = 0.8;
  const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
  const OrganizedCloud& cloud = *r.frame.cloud;
  const Intrinsics& K = r.frame.intrinsics;
  const sim::AppleTruth* truth = nullptr;
  for (const auto& t : r.truth)
    if (t.id == "a11") truth = &t;
  ASSERT_NE(truth, nullptr);
  Detection2D d;
  d.box_px = truth->box_px;
  LocalizeOptions on;
  on.fit.depth_noise = sensorPreset("realsense-d415").noise;
  LocalizeOptions off = on;
  off.shrink_to_admit_share = 0;
  cloud::FruitPoints pts;
  const Fruit f = localizeFruit(cloud, K, d, on, &pts), kept = localizeFruit(cloud, K, d, off);
  ASSERT_TRUE(f.center_m) << toString(f.status);
  // The case in point: the full checks refute the true sphere.
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& sp : pts.surfaces) nearest = std::min(nearest, sp.near_m);
  fit::VisibilityCheckOptions vo = on.visibility;
  vo.depth_noise = on.fit.depth_noise;
  const fit::VisibilityCheck full(cloud, K, pts.box_clipped, nearest, on.fit.max_radius_m, vo);
  ASSERT_FALSE(full.admits({truth->center_m, truth->radius_m})) << "the scene no longer shows the case";
  EXPECT_NEAR(f.radius_m, truth->radius_m, 0.001);
  EXPECT_LT((*f.center_m - truth->center_m).norm(), 0.002);
  EXPECT_EQ(f.radius_m, kept.radius_m);
}

TEST(Localize, AHintIsOneMoreHypothesisKeptOnlyWhereItFitsBest) {
  // One ball 1.2 m away before a wall: the right hint gives the fit RANSAC finds; a hint on the
  // wall behind, sized to the box there, is not taken (a box's checks and its points decide).
  const Intrinsics K = test::testIntrinsics(640, 480, 560);
  const Eigen::Vector3d c(0.04, 0.03, 1.2);
  const double r = 0.036;
  test::AnalyticScene scene;
  scene.balls = {{c, r}};
  scene.background_z = 2.4;
  const OrganizedCloud cloud = scene.render(K, 0.002, 3);
  Detection2D d;
  d.box_px = test::sphereBox(K, c, r);
  LocalizeOptions lo;
  lo.fit.depth_noise = {0.002, 0.0, 0.0};
  const Fruit plain = localizeFruit(cloud, K, d, lo);
  ASSERT_TRUE(plain.center_m) << toString(plain.status);
  const Sphere right{c, r}, wall{c * (2.4 / c.z()), r * (2.4 / c.z())};
  const Fruit hinted = localizeFruit(cloud, K, d, lo, nullptr, nullptr, &right);
  ASSERT_TRUE(hinted.center_m);
  EXPECT_LT((*hinted.center_m - c).norm(), 0.002);
  const Fruit misled = localizeFruit(cloud, K, d, lo, nullptr, nullptr, &wall);
  ASSERT_TRUE(misled.center_m) << toString(misled.status);
  EXPECT_LT((*misled.center_m - c).norm(), 0.002) << "the hint on the wall took the fit";
  EXPECT_NEAR(misled.radius_m, plain.radius_m, 1e-4);
  // A hint that is no sphere is ignored.
  const Sphere nan{Eigen::Vector3d::Constant(std::nan("")), r};
  const Fruit ignored = localizeFruit(cloud, K, d, lo, nullptr, nullptr, &nan);
  ASSERT_TRUE(ignored.center_m);
  EXPECT_NEAR((*ignored.center_m - *plain.center_m).norm(), 0, 1e-12);
}

TEST(Localize, APassThatDoesNotFitEveryDetectionIsNamed) {
  const Intrinsics K = test::testIntrinsics(640, 480, 560);
  test::AnalyticScene scene;
  scene.balls = {{Eigen::Vector3d(0.0, 0.0, 1.0), 0.035}};
  const OrganizedCloud cloud = scene.render(K, 0.001, 1);
  Detection2D d;
  d.box_px = test::sphereBox(K, scene.balls[0].c, scene.balls[0].r);
  try {
    localizeAligned(cloud, K, {d, d}, LocalizeOptions{},
                    [](const LocalizeOptions&, const std::vector<Fruit>*) { return std::vector<Fruit>(1); });
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("1 fruits for 2 detections"), std::string::npos) << e.what();
  }
}

TEST(Localize, ASecondPassKeepsTheFruitTheFirstFoundWhenItsBoxMoves) {
  // Tight boxes drawn on a misregistered colour image (issue 12's artefacts but the loose boxes),
  // Azure Kinect at 1.3-1.6 m: the first pass fits a fruit 27 % hidden whose own depth the bands,
  // dropouts and sun have thinned; the second, its box moved 5.7 px by the frame's alignment,
  // fitted the ground behind it (a sphere sized to the box there, 1.2 m off, status ok) until it
  // was given the first pass's sphere as a hint. Without the hints (a pass that ignores them) the
  // Release build's arithmetic gives that fit here (1,227 mm off); the sanitizer build's takes
  // other RANSAC paths and finds the fruit in both passes (13 mm), so only the bound with the
  // hints is asserted.
  const std::string camera = "azure-kinect";
  const sim::CameraModel cam = sim::cameraModel(camera);
  sim::Artefacts tight = sim::realWorldArtefacts();
  tight.box_grow_x = tight.box_grow_y = tight.box_jitter_px = 0;
  double worst_now = 0, worst_unhinted = 0;
  for (std::uint64_t seed : {1001, 1003, 1005}) {
    sim::SceneOptions so;
    so.seed = seed;
    so.n_apples = 20;
    so.min_distance_m = 1.3, so.max_distance_m = 1.6;
    so.max_occlusion = 0.6;
    so.artefacts = tight;
    const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
    std::vector<const sim::AppleTruth*> truth;
    const std::vector<Detection2D> dets = truthBoxes(r, &truth);
    const OrganizedCloud& cloud = *r.frame.cloud;
    const Intrinsics& K = r.frame.intrinsics;
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    const std::vector<Fruit> now = localizeFruits(cloud, K, dets, lo);
    const std::vector<Fruit> unhinted =
        localizeAligned(cloud, K, dets, lo, [&](const LocalizeOptions& o, const std::vector<Fruit>*) {
          std::vector<Fruit> out;
          for (const Detection2D& d : dets) out.push_back(localizeFruit(cloud, K, d, o));
          return out;
        });
    for (size_t i = 0; i < dets.size(); ++i) {
      if (1 - truth[i]->visible_fraction > 0.6) continue;
      if (now[i].center_m) worst_now = std::max(worst_now, (*now[i].center_m - truth[i]->center_m).norm());
      if (unhinted[i].center_m)
        worst_unhinted = std::max(worst_unhinted, (*unhinted[i].center_m - truth[i]->center_m).norm());
    }
  }
  EXPECT_LT(worst_now, 0.1);
  std::printf("worst centre error of a fruit up to 60 %% hidden: %.0f mm without the hints, %.0f mm with them\n",
              1000 * worst_unhinted, 1000 * worst_now);
}

TEST(Localize, TheBoxReadsTheRadiusOfAFruitFarOffAWideAngleCamerasAxis) {
  // A wide-angle camera (f = 320 at 640x480, 90 degrees across) and a ball in the image's
  // corner, 34 degrees off axis. The image of a sphere off the axis is an ellipse wider than
  // its angular size: read from the box's half-angle, this exact box said 37.6 mm for 37.0
  // (+1.6 %); solved through the sphere's projected box it reads the radius.
  const Intrinsics K = test::testIntrinsics(640, 480, 320);
  const double r = 0.037;
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(0.45, 0.3, 0.8), Eigen::Vector3d(-0.4, -0.28, 0.75)}) {
    test::AnalyticScene scene;
    scene.balls = {{c, r}};
    scene.background_z = 2.0;
    const OrganizedCloud cloud = scene.render(K, 0.0005, 3);
    LocalizeOptions lo;
    lo.fit.depth_noise = {0.0005, 0.0, 0.0};
    Detection2D d;
    d.box_px = projectedBox(K, {c, r});  // the sphere's exact image box (test::sphereBox is the on-axis one's)
    const Fruit f = localizeFruits(cloud, K, {d}, lo)[0];
    ASSERT_TRUE(f.center_m) << toString(f.status);
    ASSERT_GT(f.box_radius_sigma_m, 0);
    EXPECT_NEAR(f.box_radius_m, r, 0.006 * r) << c.transpose();
    EXPECT_NEAR(f.radius_m, r, 0.01 * r) << c.transpose();
  }
}

TEST(Localize, TheFramesOwnBoxesSayHowWellTheyReadTheFruitsSize) {
  // LocalizeOptions::box_sigma_from_colour: the box's reading of the radius weighed by the
  // frame's boxes' scatter against their fruit's colour (cloud::BoxLooseness), not the edge
  // model for loose, jittered annotations. Boxes drawn on the fruit's outline read its size
  // far better than that model says; where the no-depth bands at depth edges leave the depth
  // only the middle of the fruit (issue 12's real Kinect frames), the box should carry the
  // radius (measured here: diameter MAE 2.0 -> 1.1 mm).
  const sim::Artefacts bands = sim::artefactsByNames({"silhouette_bands"});
  LocalizeOptions on;
  on.fit.depth_noise = sensorPreset("azure-kinect").noise;
  LocalizeOptions off = on;
  off.box_sigma_from_colour = false;
  const Bias banded_on = artefactScenes("azure-kinect", on, 4, bands);
  const Bias banded_off = artefactScenes("azure-kinect", off, 4, bands);
  ASSERT_GE(banded_on.n, 60);
  EXPECT_EQ(banded_on.failed, banded_off.failed);
  EXPECT_LT(banded_on.diam_abs, 0.8 * banded_off.diam_abs);
  // Clean frames: no worse.
  const Bias clean_on = artefactScenes("azure-kinect", on, 4, sim::Artefacts{});
  const Bias clean_off = artefactScenes("azure-kinect", off, 4, sim::Artefacts{});
  EXPECT_LT(clean_on.diam_abs, clean_off.diam_abs + 0.0002);
  std::printf("silhouette bands: diameter MAE %.2f -> %.2f mm; clean %.2f -> %.2f mm\n", 1000 * banded_off.diam_abs,
              1000 * banded_on.diam_abs, 1000 * clean_off.diam_abs, 1000 * clean_on.diam_abs);
  // The reading's sigma follows the frame: smaller than the edge model's on boxes that fit.
  const sim::CameraModel cam = sim::cameraModel("azure-kinect");
  sim::SceneOptions so;
  so.seed = 1003, so.n_apples = 20, so.max_occlusion = 0.6;
  const sim::Rendered scene = sim::render(sim::generateScene(so, cam), cam, so.seed);
  std::vector<Detection2D> dets;
  for (const auto& t : scene.truth) {
    if (t.visible_px < 20) continue;
    Detection2D d;
    d.box_px = t.box_px;
    dets.push_back(d);
  }
  const std::vector<Fruit> a = localizeFruits(*scene.frame.cloud, scene.frame.intrinsics, dets, on);
  const std::vector<Fruit> b = localizeFruits(*scene.frame.cloud, scene.frame.intrinsics, dets, off);
  int both = 0;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].box_radius_sigma_m > 0 && b[i].box_radius_sigma_m > 0) {
      ++both;
      EXPECT_LT(a[i].box_radius_sigma_m, 0.7 * b[i].box_radius_sigma_m) << i;
    }
  EXPECT_GE(both, 5);
}

TEST(Localize, SilhouetteSeedsFitFruitWhoseCapTheDepthBandsShrink) {
  // No-depth bands along every depth edge (leaf over fruit, fruit over sky) shrink a partly
  // hidden fruit's visible cap; the true sphere passes every check, but RANSAC's minimal
  // samples on the small cap may never draw one the checks admit ("inconsistent"). The seeds
  // from the box's angular size at the depth's range find it: fewer failures, no larger errors.
  for (const std::string camera : {"realsense-d415", "azure-kinect"}) {
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset(camera).noise;
    const sim::Artefacts bands = sim::artefactsByName("silhouette_bands");
    const Bias now = artefactScenes(camera, lo, 6, bands);
    const Bias before = artefactScenes(camera, withoutRealFrameDefences(lo), 6, bands);
    ASSERT_GE(now.n, 50) << camera;
    EXPECT_LT(now.failed, before.failed) << camera;
    EXPECT_LT(now.diam_abs, 1.15 * before.diam_abs) << camera;
  }
}

TEST(Localize, ARefitFruitsSigmaCoversTheMoveFromItsFirstReading) {
  // Where pass 2 refits a sphere grown into the canopy, the two readings of the fruit differ by
  // far more than the points' noise; the fit's sigma takes that spread in, so the centre's
  // 1-sigma covers the move on every axis (checked against the plain fit, which is pass 1's
  // reading wherever the seeds did not change it).
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  int moved = 0, covered = 0;
  for (std::uint64_t seed : {1000u, 1001u, 1002u, 1003u}) {
    const sim::Rendered r = seed % 2 ? artefactScene(cam, seed, 0.8, 1.2) : artefactScene(cam, seed, 0.4, 0.8);
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset("realsense-d415").noise;
    for (const auto& t : r.truth) {
      if (t.visible_px < 20) continue;
      Detection2D d;
      d.box_px = t.box_px;
      const Fruit a = localizeFruit(*r.frame.cloud, r.frame.intrinsics, d, withoutRealFrameDefences(lo));
      const Fruit b = localizeFruit(*r.frame.cloud, r.frame.intrinsics, d, lo);
      if (!a.center_m || !b.center_m || std::abs(a.radius_m - b.radius_m) < 0.003) continue;
      ++moved;
      const Eigen::Vector3d move = (*b.center_m - *a.center_m).cwiseAbs();
      covered += (b.center_sigma_m.array() >= 0.999 * move.array()).all();
    }
  }
  ASSERT_GE(moved, 5);
  EXPECT_GE(covered, 0.8 * moved) << covered << " of " << moved;
}

TEST(Localize, TheDefencesNeverTurnAFailureIntoAFitWhereTheDepthCannotTellAFruit) {
  // On far, heavily hidden fruit seen in passive stereo (ZED 2, 1.2-2.0 m: the fit's inlier
  // band is wider than half a fruit's radius, so a sphere sized to the box would pass on a
  // leaf in front), the defences' seeds stay out of the first pass and the second revisits only
  // fits: every plain failure stays a failure with the same status, and a fruit whose plain fit
  // neither overshoots its box's outline nor meets a refuting no-depth side keeps that fit.
  const sim::CameraModel cam = sim::cameraModel("zed2");
  int failures = 0, kept = 0, changed = 0;
  for (std::uint64_t seed : {1020u, 1035u}) {
    sim::SceneOptions so;
    so.seed = seed;
    so.n_apples = 20;
    so.min_distance_m = 1.2, so.max_distance_m = 2.0;
    so.max_occlusion = 0.8;
    const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
    LocalizeOptions lo;
    lo.fit.depth_noise = sensorPreset("zed2").noise;
    const LocalizeOptions plain = withoutRealFrameDefences(lo);
    for (const auto& t : r.truth) {
      if (t.visible_px < 20) continue;
      Detection2D d;
      d.box_px = t.box_px;
      const Fruit a = localizeFruit(*r.frame.cloud, r.frame.intrinsics, d, plain);
      const Fruit b = localizeFruit(*r.frame.cloud, r.frame.intrinsics, d, lo);
      if (!a.center_m) {
        ++failures;
        EXPECT_FALSE(b.center_m) << t.id << " seed " << seed;
        EXPECT_EQ(b.status, a.status) << t.id << " seed " << seed;
        continue;
      }
      ASSERT_TRUE(b.center_m) << t.id << " seed " << seed;  // a fit stays a fit
      const bool same = (*a.center_m - *b.center_m).norm() == 0 && a.radius_m == b.radius_m;
      (same ? kept : changed) += 1;
    }
  }
  EXPECT_GT(failures, 5);  // the scenes do hold failures to keep
  EXPECT_GT(kept, 0);  // fits not revisited come back the same
  EXPECT_GT(changed, 0);
}

TEST(PipelineConfig, TheFruitSpheroidIsOptInAndIndependentOfTheDefences) {
  PipelineConfig c;
  EXPECT_FALSE(c.fruit_spheroid);
  EXPECT_FALSE(c.localizeOptions().shape.enabled);
  EXPECT_FALSE(LocalizeOptions{}.shape.enabled);
  c.fruit_spheroid = true;
  EXPECT_TRUE(c.localizeOptions().shape.enabled);
  c.real_frame_defences = false;  // the plain fit, with the spheroid asked for
  EXPECT_TRUE(c.localizeOptions().shape.enabled);
  EXPECT_EQ(c.localizeOptions().shape.axis_camera, -Eigen::Vector3d::UnitY());
}

TEST(PipelineConfig, RealFrameDefencesAreOnByDefaultAndCanBeTurnedOff) {
  PipelineConfig c;
  EXPECT_TRUE(c.real_frame_defences);
  const LocalizeOptions on = c.localizeOptions();
  EXPECT_GT(on.visibility.edge_strip_px, 0);
  EXPECT_GT(on.visibility.band_search_px, 0);
  EXPECT_TRUE(on.visibility.no_depth_is_open);
  EXPECT_TRUE(on.silhouette_seeds);
  EXPECT_TRUE(on.colour.enabled);
  EXPECT_TRUE(on.fuse_box_radius);
  const LocalizeOptions plain;  // the library's defaults are the same
  EXPECT_TRUE(plain.fuse_box_radius);
  EXPECT_EQ(plain.visibility.edge_strip_px, on.visibility.edge_strip_px);
  EXPECT_EQ(plain.visibility.band_search_px, on.visibility.band_search_px);
  EXPECT_EQ(plain.silhouette_seeds, on.silhouette_seeds);
  c.real_frame_defences = false;
  const LocalizeOptions off = c.localizeOptions();
  EXPECT_EQ(off.visibility.edge_strip_px, 0);
  EXPECT_EQ(off.visibility.band_search_px, 0);
  EXPECT_FALSE(off.visibility.no_depth_is_open);
  EXPECT_FALSE(off.silhouette_seeds);
  EXPECT_FALSE(off.colour.enabled);
  EXPECT_FALSE(off.fuse_box_radius);
  c.real_frame_defences = true, c.box_radius = false;  // the box's size alone turned off
  EXPECT_FALSE(c.localizeOptions().fuse_box_radius);
  EXPECT_TRUE(c.localizeOptions().silhouette_seeds);
  std::string why;
  EXPECT_TRUE(on.IsValid(&why)) << why;
  LocalizeOptions bad = on;
  bad.visibility.edge_sigma_px = 0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("visibility"), std::string::npos) << why;
  bad = on;
  bad.colour.ring_inner = 0.5;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("colour.ring_inner"), std::string::npos) << why;
}

TEST(Localize, ABallSeenOnlyThroughTheSurfaceThatFillsTheBoxIsRefused) {
  // LocalizeOptions::background_window_ratio: a surface that is no apple (a 150 mm ball, so its
  // window's fit fails) fills the box at 1.15 m, and a ball 0.85 m behind it shows through two
  // rows in fourteen. That ball fits, and every image check admits it (the surface in front hides
  // it), but it is the background seen around what the box shows: refused, unless turned off.
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  const Eigen::Vector3d behind(0, 0, 2.0);
  const double r = 0.04;
  test::AnalyticScene back, front;
  back.balls.push_back({behind, r});
  back.background_z = 3.0;
  front.balls.push_back({{0, 0, 1.3}, 0.15});
  OrganizedCloud cloud = back.render(K, 0.001);
  const OrganizedCloud near = front.render(K, 0.001, 2);
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x)
      if (y % 14 >= 2 && near.valid(near.index(x, y))) cloud.xyz[cloud.index(x, y)] = near.xyz[near.index(x, y)];
  Detection2D det;
  det.box_px = test::sphereBox(K, behind, r);
  det.id = "a0";
  LocalizeOptions o;
  o.colour.enabled = false;  // the test scene has one colour
  ASSERT_GT(o.background_window_ratio, 0);
  const Fruit refused = localizeFruit(cloud, K, det, o);
  EXPECT_FALSE(refused.center_m.has_value());
  EXPECT_EQ(refused.status, FruitStatus::inconsistent);
  o.background_window_ratio = 0;
  const Fruit taken = localizeFruit(cloud, K, det, o);
  ASSERT_TRUE(taken.center_m.has_value());
  EXPECT_NEAR(taken.center_m->z(), behind.z(), 0.01);
  o.background_window_ratio = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("background_window_ratio"), std::string::npos) << why;
}

TEST(Localize, IdsStatusesAndBadDetections) {
  const Intrinsics K = test::testIntrinsics();
  test::AnalyticScene s;
  const Eigen::Vector3d c(0.02, 0, 0.8);
  s.balls.push_back({c, 0.04});
  s.background_z = 1.5;
  const OrganizedCloud cloud = s.render(K, 0.001);
  std::vector<Detection2D> dets(6);
  dets[5].box_px = {10, 10, 40, 40};  // a box on the flat background: no apple there
  dets[0].box_px = test::sphereBox(K, c, 0.04);
  dets[0].id = "apple-7";
  dets[1].box_px = {10, 10, 5, 5};        // inverted
  dets[2].box_px = {500, 500, 520, 520};  // outside the image
  dets[3].box_px = {0, 0, 0, 0};          // empty
  dets[4].box_px = {std::nan(""), 1, 2, 3};
  const std::vector<Fruit> fruits = localizeFruits(cloud, K, dets);
  ASSERT_EQ(fruits.size(), 6u);
  EXPECT_EQ(fruits[0].id, "apple-7");
  ASSERT_EQ(toString(fruits[0].status), "ok");
  EXPECT_LT((*fruits[0].center_m - c).norm(), 0.002);
  EXPECT_GT(fruits[0].visible_fraction, 0.8);
  EXPECT_EQ(fruits[1].id, "d1");
  EXPECT_EQ(toString(fruits[1].status), "invalid_box");
  EXPECT_EQ(toString(fruits[2].status), "out_of_image");
  EXPECT_EQ(toString(fruits[3].status), "invalid_box");
  EXPECT_EQ(toString(fruits[4].status), "invalid_box");
  // Flat background: no sphere the image admits fits it, or only one at the radius bound.
  EXPECT_TRUE(fruits[5].status == FruitStatus::inconsistent || fruits[5].status == FruitStatus::radius_out_of_bounds)
      << toString(fruits[5].status);
  for (size_t i = 1; i < fruits.size(); ++i) EXPECT_FALSE(fruits[i].center_m.has_value());
}

// ---- box alignment (issue 12: colour-depth misregistration, boxes drawn loose) ---------------

namespace {
// A fruit fitted exactly at `c`, whose detection box is its image moved by `shift` and grown by
// (gx, gy) (total share), plus a deterministic jitter of +-0.5 px.
Fruit fittedFruit(const Intrinsics& K, const Eigen::Vector3d& c, double r, const Eigen::Vector2d& shift, double gx,
                  double gy, int k) {
  Fruit f;
  f.status = FruitStatus::ok;
  f.center_m = c;
  f.radius_m = r;
  const Box img = projectedBox(K, {c, r});
  const double j = 0.5 * std::sin(1.7 * k);
  const Eigen::Vector2d m = img.center() - shift + Eigen::Vector2d(j, -j);
  const double hw = img.width() * (1 + gx) / 2, hh = img.height() * (1 + gy) / 2;
  f.detection.box_px = {m.x() - hw, m.y() - hh, m.x() + hw, m.y() + hh};
  return f;
}
}  // namespace

TEST(BoxAlignment, RecoversOffsetAndLoosenessFromTheFits) {
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  std::vector<Fruit> fruits;
  for (int k = 0; k < 12; ++k)
    fruits.push_back(
        fittedFruit(K, {-0.25 + 0.05 * k, 0.1 * std::cos(k), 0.8 + 0.03 * k}, 0.035, {2.0, 6.5}, 0.06, 0.12, k));
  // Two boxes cut short by an occluder, one fit that failed: none of them may sway it.
  for (int k = 0; k < 2; ++k) {
    Fruit f = fittedFruit(K, {0.1 * k, -0.1, 0.9}, 0.04, {2.0, 6.5}, 0.06, 0.12, k);
    f.detection.box_px.x1 = f.detection.box_px.center().x();
    fruits.push_back(f);
  }
  fruits.emplace_back();
  const BoxAlignment a = estimateBoxAlignment(fruits, K, BoxAlignment{});
  EXPECT_EQ(a.n_fits, 12);
  EXPECT_NEAR(a.offset_px.x(), 2.0, 0.4);
  EXPECT_NEAR(a.offset_px.y(), 6.5, 0.4);
  EXPECT_NEAR(a.width_ratio, 1.06, 0.015);
  EXPECT_NEAR(a.height_ratio, 1.12, 0.015);
  EXPECT_TRUE(worthRealigning(a, BoxAlignmentOptions{}));
  // Applied, the box sits on the fruit's image.
  const Box img = projectedBox(K, {*fruits[3].center_m, fruits[3].radius_m});
  const Box on = a.apply(fruits[3].detection.box_px);
  EXPECT_LT((on.center() - img.center()).norm(), 1.0);
  EXPECT_NEAR(on.width(), img.width(), 1.0);
  // Estimated again on aligned boxes: nothing left to do.
  const BoxAlignment rest = estimateBoxAlignment(fruits, K, a);
  EXPECT_FALSE(worthRealigning(rest, BoxAlignmentOptions{}));
  const BoxAlignment both = a.followedBy(rest);
  EXPECT_NEAR(both.offset_px.y(), 6.5, 0.5);
  // Composed over many frames, it stays within what one estimate may say.
  BoxAlignment drift = a;
  for (int k = 0; k < 10; ++k) drift = drift.followedBy(a).limitedTo(BoxAlignmentOptions{}, K);
  EXPECT_LE(drift.width_ratio, BoxAlignmentOptions{}.max_size_ratio);
  EXPECT_LE(drift.offset_px.norm(), 0.05 * K.width + 1e-9);
}

TEST(BoxAlignment, ReadsTheDepthsOwnSpheresNotTheOnesTheBoxJoined) {
  // Where the box's angular size joined a fit's radius (LocalizeOptions::fuse_box_radius) the
  // sphere moved towards the box; estimated from those, the boxes' looseness would vouch for
  // itself. The estimate reads each fruit's depth sphere (depth_radius_m, the front kept).
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  std::vector<Fruit> depth_only, joined;
  for (int k = 0; k < 10; ++k) {
    const Fruit f =
        fittedFruit(K, {-0.25 + 0.05 * k, 0.1 * std::cos(k), 0.8 + 0.03 * k}, 0.035, {0.0, 6.5}, 0.06, 0.12, k);
    depth_only.push_back(f);
    Fruit g = f;  // moved halfway to the loose box's reading, along its ray
    g.depth_radius_m = f.radius_m;
    g.box_radius_m = 1.09 * f.radius_m, g.box_radius_sigma_m = 0.002;
    g.radius_m = 0.5 * (f.radius_m + g.box_radius_m);
    *g.center_m += (g.radius_m - f.radius_m) * f.center_m->normalized();
    joined.push_back(g);
  }
  const BoxAlignment a = estimateBoxAlignment(depth_only, K, BoxAlignment{});
  const BoxAlignment b = estimateBoxAlignment(joined, K, BoxAlignment{});
  EXPECT_NEAR(a.width_ratio, 1.06, 0.015);
  EXPECT_NEAR(b.width_ratio, a.width_ratio, 1e-9);
  EXPECT_NEAR(b.height_ratio, a.height_ratio, 1e-9);
  EXPECT_NEAR((b.offset_px - a.offset_px).norm(), 0, 1e-9);
}

TEST(BoxAlignment, NoEstimateFromTooFewOrScatteredFits) {
  const Intrinsics K = test::testIntrinsics(640, 480, 600);
  std::vector<Fruit> few;
  for (int k = 0; k < 3; ++k) few.push_back(fittedFruit(K, {0.05 * k, 0, 0.8}, 0.035, {0, 6}, 0, 0, k));
  const BoxAlignment none = estimateBoxAlignment(few, K, BoxAlignment{});
  EXPECT_EQ(none.n_fits, 0);
  EXPECT_FALSE(worthRealigning(none, BoxAlignmentOptions{}));
  // Offsets that scatter about zero (occlusion, fit error) are no frame-wide offset.
  std::vector<Fruit> scattered;
  for (int k = 0; k < 12; ++k)
    scattered.push_back(
        fittedFruit(K, {-0.2 + 0.04 * k, 0, 0.8}, 0.035, {k % 2 ? 4.0 : -4.0, k % 3 ? 3.0 : -5.0}, 0, 0, k));
  const BoxAlignment s = estimateBoxAlignment(scattered, K, BoxAlignment{});
  EXPECT_EQ(s.offset_px.x(), 0.0);
  // Tight boxes are never grown (the lift reaches past them; a small ratio may be the fits').
  std::vector<Fruit> tight;
  for (int k = 0; k < 8; ++k) tight.push_back(fittedFruit(K, {-0.2 + 0.05 * k, 0, 0.8}, 0.035, {0, 0}, -0.1, -0.1, k));
  EXPECT_EQ(estimateBoxAlignment(tight, K, BoxAlignment{}).width_ratio, 1.0);
  // Disabled: identity.
  BoxAlignmentOptions off;
  off.enabled = false;
  EXPECT_EQ(estimateBoxAlignment(tight, K, BoxAlignment{}, off).n_fits, 0);
  std::string why;
  BoxAlignmentOptions bad;
  bad.min_size_ratio = 2;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("size ratios"), std::string::npos);
  BoxAlignmentOptions no_cover;
  no_cover.min_colour_cover = 0;
  EXPECT_FALSE(no_cover.IsValid(&why));
  EXPECT_NE(why.find("min_colour_cover"), std::string::npos);
  LocalizeOptions lo;
  lo.box_alignment.width_ratio = 0;
  EXPECT_FALSE(lo.IsValid(&why));
  EXPECT_NE(why.find("box_alignment"), std::string::npos);
}

TEST(Localize, AlignsMisregisteredLooseBoxesPerFrame) {
  // The simulator's measured misregistration (depth centre 6.5 px below the colour box's) and
  // loose boxes (6 % wider, 12 % taller); boxes as drawn on colour.
  const sim::CameraModel cam = sim::cameraModel("azure-kinect");
  int failed_on = 0, failed_off = 0, n = 0;
  double sq_on = 0;
  for (std::uint64_t seed = 700; seed < 702; ++seed) {
    sim::SceneOptions so;
    so.seed = seed;
    so.n_apples = 20;
    so.min_distance_m = 0.5, so.max_distance_m = 1.1, so.max_occlusion = 0.5;
    so.artefacts = sim::artefactsByNames({"misregistration", "loose_boxes"});
    const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, seed);
    const std::vector<Detection2D> dets = sim::truthDetections(r.truth);
    LocalizeOptions on, off;
    on.fit.depth_noise = off.fit.depth_noise = sensorPreset("azure-kinect").noise;
    off.align.enabled = false;
    BoxAlignment used;
    const std::vector<Fruit> a = localizeFruits(*r.frame.cloud, r.frame.intrinsics, dets, on, &used);
    const std::vector<Fruit> b = localizeFruits(*r.frame.cloud, r.frame.intrinsics, dets, off);
    EXPECT_NEAR(used.offset_px.y(), 6.5, 2.0) << "seed " << seed;
    EXPECT_GT(used.height_ratio, 1.04) << "seed " << seed;
    for (size_t i = 0; i < dets.size(); ++i) {
      EXPECT_EQ(a[i].detection.box_px.y0, dets[i].box_px.y0);  // the detection as given
      ++n;
      failed_on += !a[i].center_m, failed_off += !b[i].center_m;
      if (!a[i].center_m) continue;
      for (const auto& t : r.truth)
        if (t.id == dets[i].id) sq_on += (*a[i].center_m - t.center_m).squaredNorm();
    }
  }
  ASSERT_GE(n, 25);
  EXPECT_LE(failed_on, failed_off);
  EXPECT_LE(failed_on, n / 20);
  EXPECT_LT(std::sqrt(sq_on / (n - failed_on) / 3), 0.002);
}

TEST(Localize, AllNanCloudAndBadArguments) {
  const Intrinsics K = test::testIntrinsics();
  OrganizedCloud cloud = test::AnalyticScene{}.render(K);
  std::vector<Detection2D> dets(1);
  dets[0].box_px = {100, 100, 140, 140};
  EXPECT_EQ(toString(localizeFruits(cloud, K, dets)[0].status), "no_valid_depth");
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
  LocalizeOptions shrinking;
  shrinking.box_radius_max_ratio = 0.5;  // a box "more than half the fit's size" is no bound
  const std::string why = test::errorOf([&] { localizeFruits(cloud, K, dets, shrinking); });
  EXPECT_NE(why.find("box_radius_max_ratio"), std::string::npos) << why;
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
  EXPECT_NE(toString(f.status), "ok");
  EXPECT_FALSE(f.center_m.has_value());
}

// visibleFraction counts each row's run of pixels by bisection: it must equal a test of every
// pixel, on spheres anywhere (centred, off-axis, cut by the image border, sub-pixel, huge).
TEST(Localize, VisibleFractionEqualsAPerPixelCount) {
  const Intrinsics K = test::testIntrinsics();
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int k = 0; k < 400; ++k) {
    const double z = 0.3 + 2.5 * u01(gen);
    const Sphere s{{(u01(gen) - 0.5) * 1.6 * z, (u01(gen) - 0.5) * 1.2 * z, z}, 0.002 + 0.15 * u01(gen)};
    const Box img = projectedBox(K, s);
    ASSERT_GT(img.area(), 0);
    const Eigen::Vector2d c = img.center();
    const double rx = img.width() / 2, ry = img.height() / 2;
    long expected = 0;
    for (int y = std::max(0, int(std::floor(img.y0))); y <= std::min(K.height - 1, int(std::ceil(img.y1))); ++y)
      for (int x = std::max(0, int(std::floor(img.x0))); x <= std::min(K.width - 1, int(std::ceil(img.x1))); ++x) {
        const double dx = (x - c.x()) / rx, dy = (y - c.y()) / ry;
        expected += dx * dx + dy * dy <= 1;
      }
    const size_t inliers = static_cast<size_t>(u01(gen) * 2 * double(std::max(expected, 1L)));
    const double want = expected > 0 ? std::min(1.0, double(inliers) / double(expected)) : 0.0;
    ASSERT_EQ(visibleFraction(s, K, inliers), want) << "sphere " << k;
  }
}

// ---- Pipeline: one object, one config (issue 10) ----------------------------------------

namespace {

struct SimFrame {
  Frame frame;
  std::vector<Detection2D> dets;
  std::vector<sim::AppleTruth> truth;
};

SimFrame simFrame(std::uint64_t seed, int n_apples = 12) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = seed;
  so.n_apples = n_apples;
  sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, seed);
  SimFrame s{std::move(r.frame), sim::truthDetections(r.truth), r.truth};
  return s;
}

PipelineConfig colourConfig() {
  PipelineConfig c;
  c.detector.kind = "colour";
  return c;
}

// A scratch directory of this test's own (ctest runs tests in parallel processes).
std::string scratchForTest(const std::string& what) {
  return test::scratch(std::string("cfg_") + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
                       what);
}

std::string writeText(const std::string& name, const std::string& text) {
  const std::string path = scratchForTest(name) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

void expectError(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one with '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(PipelineConfig, SharedSettingsReachEveryStage) {
  PipelineConfig c;
  c.setSensor("azure-kinect");
  c.radius = {0.02, 0.05};
  const LocalizeOptions lo = c.localizeOptions();
  const HarvestOptions ho = c.harvestOptions();
  EXPECT_EQ(lo.fit.depth_noise.per_m, sensorPreset("azure-kinect").noise.per_m);
  EXPECT_EQ(ho.map.depth_noise.sigma0_m, sensorPreset("azure-kinect").noise.sigma0_m);
  EXPECT_EQ(lo.lift.max_radius_m, 0.05);
  EXPECT_EQ(lo.fit.min_radius_m, 0.02);
  EXPECT_EQ(lo.fit.max_radius_m, 0.05);
  EXPECT_EQ(lo.fit.flattening_rms, fit::SphereFitOptions{}.flattening_rms);  // the fits' allowance for flat fruit
  c.fruit_flattening_rms = 0;                                                // round fruit: none
  EXPECT_EQ(c.localizeOptions().fit.flattening_rms, 0);
  EXPECT_THROW(c.setSensor("kinect-one"), Error);
}

TEST(PipelineConfig, YamlRoundTripAndDumpListsEveryKey) {
  PipelineConfig c;
  c.setSensor("zed2");
  c.radius.max_m = 0.06;
  c.detector.kind = "colour";
  c.detector.classes = {47, 49};
  c.fusion.gate_chi2 = 11.34;
  c.classify_leaves = false;
  c.threads = 2;
  c.fruit_flattening_rms = 0.05;
  const std::string path = scratchForTest("round") + "/round.yaml";
  io::writePipelineConfig(path, c);
  const PipelineConfig r = io::readPipelineConfig(path);
  EXPECT_EQ(r.sensor, "zed2");
  EXPECT_EQ(r.depth_noise.per_m2, c.depth_noise.per_m2);
  EXPECT_EQ(r.radius.max_m, 0.06);
  EXPECT_EQ(r.detector.classes, (std::vector<int>{47, 49}));
  EXPECT_EQ(r.fusion.gate_chi2, 11.34);
  EXPECT_FALSE(r.classify_leaves);
  EXPECT_EQ(r.threads, 2);
  EXPECT_EQ(r.fruit_flattening_rms, 0.05);
  EXPECT_EQ(io::pipelineConfigYaml(r), io::pipelineConfigYaml(c));
  const std::string dump = io::pipelineConfigYaml(PipelineConfig{});
  for (const char* key : {"sensor:", "sigma0_m:", "min_m:", "kind:", "gate_chi2:", "hand_eye_file:", "standoff_m:"})
    EXPECT_NE(dump.find(key), std::string::npos) << key;
  EXPECT_NE(dump.find("# smallest plausible apple radius"), std::string::npos);
}

TEST(PipelineConfig, SensorSetsNoiseUnlessNoiseIsGiven) {
  const PipelineConfig a = io::readPipelineConfig(writeText("a.yaml", "%YAML:1.0\n---\nsensor: \"azure-kinect\"\n"));
  EXPECT_EQ(a.depth_noise.per_m, sensorPreset("azure-kinect").noise.per_m);
  const PipelineConfig b = io::readPipelineConfig(
      writeText("b.yaml", "%YAML:1.0\n---\ndepth_noise:\n   sigma0_m: 0.002\n   per_m2: 0.001\n"));
  EXPECT_EQ(b.sensor, "custom");
  EXPECT_EQ(b.depth_noise.sigma0_m, 0.002);
}

TEST(PipelineConfig, BadYamlNamesKeyAndType) {
  expectError([] { io::readPipelineConfig(writeText("t.yaml", "%YAML:1.0\n---\nradius:\n   min_m: \"small\"\n")); },
              "key 'radius.min_m': expected a number, got a string");
  expectError([] { io::readPipelineConfig(writeText("u.yaml", "%YAML:1.0\n---\nradious:\n   min_m: 0.02\n")); },
              "key 'radious': unknown key");
  expectError(
      [] { io::readPipelineConfig(writeText("n.yaml", "%YAML:1.0\n---\ndepth_noise:\n   sigma0_m: -0.001\n")); },
      "depth_noise.sigma0_m");
  expectError([] { io::readPipelineConfig(writeText("i.yaml", "%YAML:1.0\n---\nthreads: 1.5\n")); },
              "key 'threads': expected an integer, got a number");
  expectError([] { io::readPipelineConfig(writeText("s.yaml", "%YAML:1.0\n---\nsensor: \"kinect\"\n")); },
              "'kinect' is not one of");
  expectError([] { io::readPipelineConfig(writeText("b.yaml", "%YAML:1.0\n---\nfusion: 3\n")); },
              "key 'fusion': expected a section");
  expectError([] { io::readPipelineConfig(scratchForTest("missing") + "/missing.yaml"); }, "missing.yaml");
  expectError([] { io::readPipelineConfig(writeText("f.yaml", "%YAML:1.0\n---\nfruit_flattening_rms: 0.8\n")); },
              "fruit_flattening_rms: must be in [0, 0.5]");
  PipelineConfig c;
  c.depth_noise.per_m2 = -0.01;
  expectError([&] { Pipeline p(c); }, "depth_noise.per_m2");
}

TEST(Pipeline, ProcessLocatesPlansAndTargetsInTheBaseFrame) {
  const SimFrame s = simFrame(3);
  Pipeline p(colourConfig());
  Pose T_base_camera = Pose::Identity();
  T_base_camera.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_base_camera.translation() = Eigen::Vector3d(0.5, -0.2, 0.3);
  p.setHandEye(calib::HandEyeMode::eye_to_hand, T_base_camera);
  const Scene scene = p.process(s.frame, s.dets);
  EXPECT_EQ(scene.world_frame, "base");
  ASSERT_FALSE(scene.targets.empty());
  int located = 0;
  for (size_t i = 0; i < scene.fruits.size(); ++i) {
    const Fruit& f = scene.fruits[i];
    if (!f.center_m) continue;
    ++located;
    ASSERT_TRUE(f.center_base_m);
    EXPECT_LT((*f.center_base_m - T_base_camera * *f.center_m).norm(), 1e-9);
    EXPECT_GE(scene.fruit_ids[i], 0);
  }
  EXPECT_EQ(static_cast<int>(scene.known.size()), located);
  for (const GripperTarget& t : scene.targets) {
    const KnownFruit* k = nullptr;
    for (const KnownFruit& kf : scene.known)
      if (kf.id == t.fruit_id) k = &kf;
    ASSERT_NE(k, nullptr);
    EXPECT_LT((t.T_world_target.translation() - k->center_m).norm(), 1e-9);
    EXPECT_TRUE(isRigid(t.T_world_target));
    // Pre-grasp: radius + stand-off back along the approach (z), on the camera's side.
    const Eigen::Vector3d back = t.T_world_target.translation() - t.T_world_pregrasp.translation();
    EXPECT_NEAR(back.norm(), t.radius_m + p.config().standoff_m, 1e-9);
    EXPECT_LT((back.normalized() - t.T_world_target.linear().col(2)).norm(), 1e-9);
    EXPECT_LT((t.T_world_pregrasp.translation() - T_base_camera.translation()).norm(),
              (t.T_world_target.translation() - T_base_camera.translation()).norm());
  }
  // Picking removes the fruit; the next frame does not plan it again... unless it is seen again.
  const int first = scene.targets.front().fruit_id;
  EXPECT_TRUE(p.markPicked(first));
  EXPECT_FALSE(p.markPicked(first));
  const Scene again = p.process(s.frame, s.dets);
  EXPECT_EQ(again.known.size(), scene.known.size());  // the same frame sees the apple again: new id
  for (const KnownFruit& k : again.known) EXPECT_NE(k.id, first);
}

TEST(Pipeline, EyeInHandNeedsThePoseAndBadInputNamesTheField) {
  const SimFrame s = simFrame(4, 4);
  Pipeline p(colourConfig());
  expectError([&] { p.process(s.frame, s.dets, Pose::Identity()); }, "no hand-eye calibration");
  p.setHandEye(calib::HandEyeMode::eye_in_hand, Pose::Identity());
  expectError([&] { p.process(s.frame, s.dets); }, "T_base_gripper");
  Pose nan_pose = Pose::Identity();
  nan_pose.translation().x() = std::nan("");
  expectError([&] { p.process(s.frame, s.dets, nan_pose); },
              "T_base_gripper: not a rigid transform: has a non-finite entry");
  Pose sheared = Pose::Identity();
  sheared.linear()(0, 1) = 0.2;
  expectError([&] { p.process(s.frame, s.dets, sheared); },
              "T_base_gripper: not a rigid transform: rotation is not orthonormal");
  expectError([&] { p.process(Frame{}, s.dets, Pose::Identity()); }, "frame.intrinsics");
  Frame empty;
  empty.intrinsics = s.frame.intrinsics;
  expectError([&] { p.process(empty, s.dets, Pose::Identity()); }, "frame: empty");
  Frame small = s.frame;
  small.color.width /= 2;
  expectError([&] { p.process(small, s.dets, Pose::Identity()); }, "frame.color");
  Frame cut = s.frame;
  cut.cloud->xyz.resize(10);
  expectError([&] { p.process(cut, s.dets, Pose::Identity()); }, "frame.cloud");
  expectError([&] { p.setHandEye(calib::HandEyeMode::eye_to_hand, sheared); }, "hand-eye transform");
  // Eye-to-hand refuses a gripper pose: it does not move the camera.
  p.setHandEye(calib::HandEyeMode::eye_to_hand, Pose::Identity());
  expectError([&] { p.process(s.frame, s.dets, Pose::Identity()); }, "eye-to-hand");
}

TEST(Pipeline, CarriesTheBoxAlignmentAcrossFrames) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = 710;
  so.n_apples = 20;
  so.artefacts = sim::artefactsByName("misregistration");
  const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, so.seed);
  const std::vector<Detection2D> dets = sim::truthDetections(r.truth);
  PipelineConfig c = colourConfig();
  for (int threads : {1, 2}) {
    c.threads = threads;
    Pipeline p(c);
    const Scene first = p.process(r.frame, dets), second = p.process(r.frame, dets);
    // One frame's estimate scatters by about 2 px (the colour is also magnified 1 %, so the
    // offset varies across the image); clang -O1 and gcc -O3 fits differ in their last bits.
    EXPECT_GT(first.box_alignment.n_fits, 4);
    EXPECT_NEAR(first.box_alignment.offset_px.y(), 6.5, 2.5);
    // The next frame starts from it, and finds nothing left to correct.
    EXPECT_EQ(second.box_alignment.offset_px, first.box_alignment.offset_px);
  }
  c.align_boxes = false;
  Pipeline off(c);
  EXPECT_EQ(off.process(r.frame, dets).box_alignment.n_fits, 0);
}

TEST(Pipeline, InstancesOnTwoThreadsMatchOneThread) {
  const SimFrame a = simFrame(5), b = simFrame(6);
  auto run = [](const SimFrame& s, int threads) {
    PipelineConfig c = colourConfig();
    c.threads = threads;
    Pipeline p(c);
    std::vector<Scene> out{p.process(s.frame, s.dets), p.process(s.frame, s.dets)};
    return out;
  };
  auto same = [](const std::vector<Scene>& x, const std::vector<Scene>& y) {
    ASSERT_EQ(x.size(), y.size());
    for (size_t f = 0; f < x.size(); ++f) {
      ASSERT_EQ(x[f].known.size(), y[f].known.size());
      for (size_t i = 0; i < x[f].known.size(); ++i) {
        EXPECT_EQ(x[f].known[i].id, y[f].known[i].id);
        EXPECT_EQ(x[f].known[i].center_m, y[f].known[i].center_m);
        EXPECT_EQ(x[f].known[i].pick_rank, y[f].known[i].pick_rank);
      }
      ASSERT_EQ(x[f].targets.size(), y[f].targets.size());
    }
  };
  const std::vector<Scene> ra = run(a, 1), rb = run(b, 1);
  std::vector<Scene> ta, tb;
  std::thread t1([&] { ta = run(a, 2); });
  std::thread t2([&] { tb = run(b, 2); });
  t1.join();
  t2.join();
  same(ra, ta);
  same(rb, tb);
  ASSERT_FALSE(ra[1].known.empty());
  EXPECT_EQ(ra[1].known[0].n_views, 2);  // the second frame fused into the first
}

TEST(Pipeline, CloudOnlyFramesWithAndWithoutColour) {
  // A ZED-style frame: the organized cloud alone (no colour image, no depth image).
  const SimFrame s = simFrame(7, 6);
  Frame cloud_only;
  cloud_only.intrinsics = s.frame.intrinsics;
  cloud_only.cloud = s.frame.cloud;
  Pipeline p(colourConfig());
  const Scene with_colour = p.process(cloud_only, s.dets);
  int located = 0;
  for (const Fruit& f : with_colour.fruits) located += f.center_m.has_value();
  EXPECT_GE(located, 3);
  EXPECT_NO_THROW(p.process(cloud_only));  // the detector sees the points' colours
  cloud_only.cloud->bgr.clear();           // a cloud without colour: geometry only
  Pipeline q(colourConfig());
  EXPECT_EQ(q.process(cloud_only, s.dets).fruits.size(), s.dets.size());
  EXPECT_NO_THROW(q.process(cloud_only));
  cloud_only.cloud->bgr.resize(5);
  expectError([&] { q.process(cloud_only, s.dets); }, "colours for");
}
