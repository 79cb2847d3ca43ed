#include <gtest/gtest.h>

#include <array>

#include <cmath>

#include "pomona/error.hpp"
#include "pomona/io/rgbd_frame.hpp"
#include "pomona/io/scene_dir.hpp"
#include "pomona/sim/render.hpp"
#include "test_util.hpp"

using namespace pomona;

namespace {

sim::Rendered renderWith(const std::string& camera, std::uint64_t seed, double max_occ = 0.6, int apples = 14) {
  const sim::CameraModel cam = sim::cameraModel(camera);
  sim::SceneOptions o;
  o.seed = seed;
  o.n_apples = apples;
  o.max_occlusion = max_occ;
  return sim::render(sim::generateScene(o, cam), cam, seed);
}

// Depth at which the pixel's ray meets the sphere (0 if it misses): recomputed here from
// geometry, independently of the renderer's bookkeeping.
double sphereDepth(const Intrinsics& K, int x, int y, const Eigen::Vector3d& c, double r) {
  const Eigen::Vector3d d = K.ray({x, y});
  const double a = d.squaredNorm(), b = d.dot(c), disc = b * b - a * (c.squaredNorm() - r * r);
  return disc < 0 ? 0.0 : (b - std::sqrt(disc)) / a;
}

}  // namespace

TEST(Sim, SameSeedSameBytes) {
  const std::string a = test::scratch("sim_det_a"), b = test::scratch("sim_det_b"), c = test::scratch("sim_det_c");
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions o;
  o.seed = 11;
  for (const auto& dir : {a, b}) {
    const sim::Scene s = sim::generateScene(o, cam);
    io::writeSceneDir(dir, s, cam, sim::render(s, cam, o.seed));
  }
  for (const char* f : {"color.png", "depth.png", "intrinsics.yaml", "cloud.pcd", "truth.json", "labels.png"})
    EXPECT_EQ(test::readBytes(a + "/" + f), test::readBytes(b + "/" + f)) << f;
  o.seed = 12;
  const sim::Scene s = sim::generateScene(o, cam);
  io::writeSceneDir(c, s, cam, sim::render(s, cam, o.seed));
  EXPECT_NE(test::readBytes(a + "/depth.png"), test::readBytes(c + "/depth.png"));
}

// Issue 13: the scene directory labels every pixel (labels.png, legend in truth.json), wires and
// posts among the rigid kinds; scenes without them are as before.
TEST(Sim, PixelLabelsNameWhatEachPixelShows) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions o;
  o.seed = 21;
  o.n_wires = 2, o.n_posts = 1, o.green_wood_fraction = 1.0;
  const sim::Scene s = sim::generateScene(o, cam);
  int wires = 0, posts = 0;
  for (const auto& c : s.branches) wires += c.kind == "wire", posts += c.kind == "post";
  EXPECT_EQ(wires, 2);
  EXPECT_EQ(posts, 1);
  for (const auto& c : s.branches) EXPECT_TRUE(c.kind == "post" || c.green) << c.kind;  // posts: steel or wood
  const sim::Rendered r = sim::render(s, cam, o.seed);
  const std::string dir = test::scratch("sim_labels");
  io::writeSceneDir(dir, s, cam, r);
  const ColorImage labels = io::readColorImage(dir + "/labels.png");
  ASSERT_EQ(labels.width, r.frame.intrinsics.width);
  std::array<int, 9> count{};
  for (size_t i = 0; i < r.surface.size(); ++i) {
    const int v = labels.bgr[3 * i];
    ASSERT_LT(v, 9);
    ++count[static_cast<size_t>(v)];
    if (r.surface[i] == sim::Surface::leaf) {
      ASSERT_EQ(v, 2);
    } else if (r.surface[i] == sim::Surface::apple) {
      ASSERT_EQ(v, 1);
    }
  }
  EXPECT_GT(count[2], 0);  // leaves
  EXPECT_GT(count[3], 0);  // branches
  EXPECT_GT(count[6], 0);  // the post
  const std::string truth = test::readBytes(dir + "/truth.json");
  EXPECT_NE(truth.find("\"labels.png\""), std::string::npos);
  EXPECT_NE(truth.find("\"wire\""), std::string::npos);
  // Without wires, posts and green wood the scene is the one it always was.
  sim::SceneOptions plain = o;
  plain.n_wires = plain.n_posts = 0, plain.green_wood_fraction = 0;
  const sim::Scene p = sim::generateScene(plain, cam);
  EXPECT_EQ(p.branches.size(), s.branches.size() - 3);
  EXPECT_EQ(p.leaves.size(), s.leaves.size());
  EXPECT_TRUE(p.apples[0].center_m.isApprox(s.apples[0].center_m));
}

TEST(Sim, TruthBoxesMatchVisibleSpherePixels) {
  for (const char* camera : {"realsense-d415", "azure-kinect", "zed2"}) {
    const sim::Rendered r = renderWith(camera, 5);
    const Intrinsics& K = r.frame.intrinsics;
    ASSERT_FALSE(r.truth.empty());
    int occluded = 0;
    for (const auto& t : r.truth) {
      // A pixel shows this apple when the noise-free depth equals the sphere's depth there.
      int x0 = K.width, y0 = K.height, x1 = -1, y1 = -1, visible = 0, silhouette = 0;
      for (int y = 0; y < K.height; ++y)
        for (int x = 0; x < K.width; ++x) {
          const double z = sphereDepth(K, x, y, t.center_m, t.radius_m);
          if (z <= 0) continue;
          ++silhouette;
          if (std::abs(r.true_depth_m[static_cast<size_t>(y) * K.width + x] - z) > 1e-5) continue;
          ++visible;
          x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
        }
      EXPECT_EQ(visible, t.visible_px) << camera << " " << t.id;
      EXPECT_EQ(silhouette, t.silhouette_px) << camera << " " << t.id;
      if (visible == 0) continue;
      EXPECT_EQ(t.box_px.x0, x0) << camera << " " << t.id;
      EXPECT_EQ(t.box_px.y0, y0);
      EXPECT_EQ(t.box_px.x1, x1 + 1);
      EXPECT_EQ(t.box_px.y1, y1 + 1);
      EXPECT_NEAR(t.visible_fraction, double(visible) / silhouette, 1e-12);
      occluded += t.visible_fraction < 0.8;
    }
    EXPECT_GT(occluded, 0) << camera << ": occlusion option had no effect";
  }
}

TEST(Sim, UnoccludedCentreDepthIsZMinusRadiusWithinNoise) {
  for (const char* camera : {"realsense-d415", "azure-kinect", "zed2"}) {
    const sim::CameraModel cam = sim::cameraModel(camera);
    const sim::Rendered r = renderWith(camera, 21, 0.0);
    const Intrinsics& K = r.frame.intrinsics;
    int checked = 0;
    for (const auto& t : r.truth) {
      if (t.visible_fraction < 0.999) continue;
      const Eigen::Vector2d c = K.project(t.center_m);
      const int x = static_cast<int>(std::lround(c.x())), y = static_cast<int>(std::lround(c.y()));
      const std::uint16_t raw = r.frame.depth.at(x, y);
      if (raw == 0) continue;  // a dropout hole
      // The centre ray meets the sphere at |c| - r along the ray; in z that is z - r*cos(angle),
      // which is z - r up to r * (1 - cos(angle)) off the optical axis.
      const double cos_angle = t.center_m.z() / t.center_m.norm();
      const double expected = t.center_m.z() - t.radius_m * cos_angle;
      const double sigma = sim::depthSigma(cam, expected);
      EXPECT_NEAR(raw * r.frame.depth.scale_m, expected, 5 * sigma + 0.0015 + (cam.disparity_step_px > 0 ? 0.004 : 0))
          << camera << " " << t.id;
      EXPECT_NEAR(raw * r.frame.depth.scale_m, t.center_m.z() - t.radius_m,
                  5 * sigma + 0.0015 + t.radius_m * (1 - cos_angle) + 0.004);
      ++checked;
    }
    EXPECT_GE(checked, 3) << camera;
  }
}

TEST(Sim, DepthNoiseMatchesTheDocumentedModel) {
  for (const char* camera : {"realsense-d415", "azure-kinect", "zed2"}) {
    const sim::CameraModel cam = sim::cameraModel(camera);
    const sim::Rendered r = renderWith(camera, 8, 0.3);
    double sum_sq_norm = 0;
    size_t n = 0, valid = 0, apple_px = 0;
    for (size_t i = 0; i < r.true_depth_m.size(); ++i) {
      if (r.surface[i] != sim::Surface::apple) continue;
      ++apple_px;
      if (r.frame.depth.raw[i] == 0) continue;
      ++valid;
      const double zt = r.true_depth_m[i], zn = r.frame.depth.raw[i] * cam.depth_scale_m;
      const double e = zn - zt;
      if (std::abs(e) > 0.03) continue;  // flying pixels at apple edges (ToF)
      sum_sq_norm += e * e / (std::pow(sim::depthSigma(cam, zt), 2) + cam.depth_scale_m * cam.depth_scale_m / 12);
      ++n;
    }
    ASSERT_GT(n, 1000u);
    const double ratio = std::sqrt(sum_sq_norm / n);  // ~1 when the noise follows depthSigma
    EXPECT_GT(ratio, 0.6) << camera;
    EXPECT_LT(ratio, 1.6) << camera;
    EXPECT_GT(double(valid) / apple_px, 0.8) << camera;
  }
}

TEST(Sim, CalibFilesMatchCameraModels) {
  for (const auto& name : sim::cameraModelNames()) {
    const io::CameraFile f = io::readIntrinsicsYaml(test::sourcePath("calib/" + name + ".yaml"));
    const Intrinsics& K = sim::cameraModel(name).intrinsics;
    EXPECT_EQ(f.intrinsics.width, K.width) << name;
    EXPECT_EQ(f.intrinsics.height, K.height) << name;
    EXPECT_DOUBLE_EQ(f.intrinsics.fx, K.fx) << name;
    EXPECT_DOUBLE_EQ(f.intrinsics.fy, K.fy) << name;
    EXPECT_DOUBLE_EQ(f.intrinsics.cx, K.cx) << name;
    EXPECT_DOUBLE_EQ(f.intrinsics.cy, K.cy) << name;
  }
}

TEST(Sim, BadOptionsAreRejected) {
  EXPECT_THROW(sim::cameraModel("kinect-v1"), Error);
  EXPECT_THROW(sim::parseBackground("forest"), Error);
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions o;
  o.min_distance_m = 1.5, o.max_distance_m = 1.0;
  EXPECT_THROW(sim::generateScene(o, cam), Error);
  o = {};
  o.max_occlusion = 1.5;
  EXPECT_THROW(sim::generateScene(o, cam), Error);
  o = {};
  o.n_apples = -1;
  EXPECT_THROW(sim::generateScene(o, cam), Error);
}

TEST(Sim, BackgroundsBehave) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions o;
  o.n_apples = 4;
  for (auto bg : {sim::Background::sky_ground, sim::Background::hedge, sim::Background::none}) {
    o.background = bg;
    const sim::Rendered r = sim::render(sim::generateScene(o, cam), cam, 1);
    size_t ground = 0, hedge = 0;
    for (auto s : r.surface) ground += s == sim::Surface::ground, hedge += s == sim::Surface::hedge;
    EXPECT_EQ(ground > 0, bg != sim::Background::none);
    EXPECT_EQ(hedge > 0, bg == sim::Background::hedge);
  }
}

// ---- real-sensor artefacts (issue 12) ------------------------------------------------------

namespace {
sim::Rendered renderArtefacts(const std::string& camera, const std::string& artefacts, std::uint64_t seed) {
  const sim::CameraModel cam = sim::cameraModel(camera);
  sim::SceneOptions o;
  o.seed = seed;
  o.n_apples = 10;
  o.max_occlusion = 0.3;
  o.artefacts = sim::artefactsByName(artefacts);
  return sim::render(sim::generateScene(o, cam), cam, seed);
}
}  // namespace

TEST(SimArtefacts, NamesAreKnownAndUnknownNamesFail) {
  for (const auto& n : sim::artefactNames()) {
    const sim::Artefacts a = sim::artefactsByName(n);
    std::string why;
    EXPECT_TRUE(a.IsValid(&why)) << n << ": " << why;
    EXPECT_TRUE(a.any()) << n;
  }
  EXPECT_FALSE(sim::artefactsByName("none").any());
  EXPECT_THROW(sim::artefactsByName("fog"), Error);
  const sim::Artefacts two = sim::artefactsByNames({"oblate", "sparse_depth"});
  EXPECT_GT(two.max_flattening, 0);
  EXPECT_GE(two.dropout_prob, 0);
  EXPECT_EQ(two.canopy_leaves_per_apple, 0);
}

TEST(SimArtefacts, TheSceneWithoutArtefactsIsUnchanged) {
  // Artefacts draw from their own random stream: the same apples, with or without them.
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions o;
  o.seed = 5;
  const sim::Scene plain = sim::generateScene(o, cam);
  o.artefacts = sim::realWorldArtefacts();
  const sim::Scene real = sim::generateScene(o, cam);
  ASSERT_EQ(plain.apples.size(), real.apples.size());
  for (size_t i = 0; i < plain.apples.size(); ++i) {
    EXPECT_EQ(plain.apples[i].center_m, real.apples[i].center_m);
    EXPECT_EQ(plain.apples[i].radius_m, real.apples[i].radius_m);
    EXPECT_LT(real.apples[i].polar_ratio, 1.0);
    EXPECT_GE(real.apples[i].polar_ratio, 1.0 - o.artefacts.max_flattening);
  }
  EXPECT_EQ(real.leaves.size(), plain.leaves.size() + plain.apples.size() * o.artefacts.canopy_leaves_per_apple);
}

TEST(SimArtefacts, MisregistrationMovesTheBoxesDrawnOnColour) {
  const sim::Rendered plain = renderArtefacts("realsense-d415", "none", 3);
  const sim::Rendered shifted = renderArtefacts("realsense-d415", "misregistration", 3);
  const sim::Artefacts a = sim::artefactsByName("misregistration");
  const Eigen::Vector2d mid(plain.frame.intrinsics.width / 2.0, plain.frame.intrinsics.height / 2.0);
  int n = 0;
  for (size_t i = 0; i < plain.truth.size(); ++i) {
    if (plain.truth[i].visible_px == 0) continue;
    const Eigen::Vector2d expect = (plain.truth[i].box_px.center() - mid) * a.colour_scale + mid + a.colour_shift_px;
    EXPECT_NEAR((shifted.truth[i].box_px.center() - expect).norm(), 0.0, 1e-9);
    ++n;
  }
  EXPECT_GT(n, 3);
  // Depth is not moved: the same pixels have depth.
  EXPECT_EQ(plain.frame.depth.raw, shifted.frame.depth.raw);
}

TEST(SimArtefacts, SilhouetteBandsRemoveDepthAtEdgesOnly) {
  const sim::Rendered plain = renderArtefacts("azure-kinect", "none", 4);
  const sim::Rendered banded = renderArtefacts("azure-kinect", "silhouette_bands", 4);
  const int W = plain.frame.depth.width, H = plain.frame.depth.height;
  long edge_lost = 0, edge_total = 0, flat_lost = 0, flat_total = 0;
  for (int y = 14; y < H - 14; y += 2)
    for (int x = 14; x < W - 14; x += 2) {
      const size_t i = static_cast<size_t>(y) * W + x;
      const double z = plain.true_depth_m[i];
      if (z <= 0 || plain.frame.depth.raw[i] == 0) continue;
      bool edge = false;  // a depth jump within 2 px
      for (int d = -2; d <= 2 && !edge; ++d)
        for (const size_t j : {i + d, i + static_cast<size_t>(d * W)})
          edge |= plain.true_depth_m[j] <= 0 || std::abs(plain.true_depth_m[j] - z) > 0.04;
      bool far = true;  // no jump within 12 px
      for (int d = -12; d <= 12 && far; d += 3)
        for (const size_t j : {i + d, i + static_cast<size_t>(d * W)})
          far &= plain.true_depth_m[j] > 0 && std::abs(plain.true_depth_m[j] - z) <= 0.04;
      const bool lost = banded.frame.depth.raw[i] == 0;
      if (edge) edge_total++, edge_lost += lost;
      if (far) flat_total++, flat_lost += lost;
    }
  ASSERT_GT(edge_total, 200);
  ASSERT_GT(flat_total, 2000);
  EXPECT_GT(double(edge_lost) / edge_total, 0.95);
  EXPECT_LT(double(flat_lost) / flat_total, 0.01);
}

TEST(SimArtefacts, OblateApplesAreFlatterAlongTheirAxis) {
  // An oblate apple seen from the side shows fewer pixels than a sphere of its equatorial radius.
  const sim::Rendered plain = renderArtefacts("realsense-d415", "none", 6);
  const sim::Rendered flat = renderArtefacts("realsense-d415", "oblate", 6);
  long a = 0, b = 0;
  for (size_t i = 0; i < plain.truth.size(); ++i) a += plain.truth[i].silhouette_px, b += flat.truth[i].silhouette_px;
  EXPECT_LT(b, 0.98 * a);
  EXPECT_GT(b, 0.80 * a);
}
