// detect/: YOLO decoders against exact boxes from tiny generated ONNX models
// (scripts/make_test_models.py), NMS and Soft-NMS, the colour detector, detection metrics.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "pomona/detect/colour_detector.hpp"
#include "pomona/detect/metrics.hpp"
#include "pomona/detect/nms.hpp"
#include "pomona/detect/onnx_yolo.hpp"
#include "pomona/detect/tiling.hpp"
#include "pomona/error.hpp"
#include "pomona/sim/render.hpp"
#include "test_util.hpp"

using namespace pomona;
using namespace pomona::detect;

namespace {

std::string model(const std::string& name) { return test::sourcePath("tests/data/models/" + name); }

ColorImage grey(int w, int h) {
  ColorImage im;
  im.width = w, im.height = h;
  im.bgr.assign(static_cast<size_t>(w) * h * 3, 90);
  return im;
}

Detection2D box(double x0, double y0, double x1, double y1, double score, int cls = 0) {
  Detection2D d;
  d.box_px = {x0, y0, x1, y1};
  d.score = score;
  d.class_id = cls;
  return d;
}

// The boxes every tiny model encodes (cx, cy, w, h in the 64 x 64 input): see the script.
void expectTinyModelBoxes(const std::vector<Detection2D>& d, double scale = 1, double pad_x = 0, double pad_y = 0) {
  ASSERT_EQ(d.size(), 2u);
  auto img = [&](double v, double pad) { return (v - pad) / scale; };
  EXPECT_NEAR(d[0].score, 0.9, 1e-6);
  EXPECT_EQ(d[0].class_id, 0);
  EXPECT_NEAR(d[0].box_px.x0, img(12, pad_x), 1e-4);
  EXPECT_NEAR(d[0].box_px.y0, img(18, pad_y), 1e-4);
  EXPECT_NEAR(d[0].box_px.x1, img(28, pad_x), 1e-4);
  EXPECT_NEAR(d[0].box_px.y1, img(30, pad_y), 1e-4);
  EXPECT_NEAR(d[1].score, 0.8, 1e-6);
  EXPECT_EQ(d[1].class_id, 2);
  EXPECT_NEAR(d[1].box_px.x0, img(30, pad_x), 1e-4);
  EXPECT_NEAR(d[1].box_px.x1, img(50, pad_x), 1e-4);
}

OnnxYoloOptions tinyOptions(const std::string& file) {
  OnnxYoloOptions o;
  o.model_path = model(file);
  o.input_width = o.input_height = 64;
  return o;
}

}  // namespace

TEST(YoloDecode, EveryLayoutGivesTheExactBoxes) {
  for (const char* file : {"yolov8_tiny.onnx", "yolov5_tiny.onnx", "yolox_tiny.onnx"}) {
    SCOPED_TRACE(file);
    const OnnxYoloDetector det(tinyOptions(file));
    EXPECT_EQ(det.numClasses(), 3);
    expectTinyModelBoxes(det.detect(grey(64, 64)));
  }
  EXPECT_EQ(OnnxYoloDetector(tinyOptions("yolov8_tiny.onnx")).layout(), YoloLayout::yolov8);
  EXPECT_EQ(OnnxYoloDetector(tinyOptions("yolov5_tiny.onnx")).layout(), YoloLayout::yolov5);
  EXPECT_EQ(OnnxYoloDetector(tinyOptions("yolox_tiny.onnx")).layout(), YoloLayout::yolox);
}

TEST(YoloDecode, LetterboxMapsBackToTheImage) {
  // 128 x 64 image into 64 x 64: scale 0.5, 16 px bands above and below.
  const Letterbox lb = letterboxFor(128, 64, 64, 64);
  EXPECT_DOUBLE_EQ(lb.scale, 0.5);
  EXPECT_DOUBLE_EQ(lb.pad_x, 0);
  EXPECT_DOUBLE_EQ(lb.pad_y, 16);
  OnnxYoloOptions o = tinyOptions("yolov8_tiny.onnx");
  o.tiling.mode = TilingMode::off;  // one pass: the letterbox alone
  expectTinyModelBoxes(OnnxYoloDetector(o).detect(grey(128, 64)), 0.5, 0, 16);
}

TEST(YoloDecode, ClassFilterAndSoftNms) {
  OnnxYoloOptions o = tinyOptions("yolov8_tiny.onnx");
  o.detect.classes = {2};
  auto d = OnnxYoloDetector(o).detect(grey(64, 64));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].class_id, 2);
  // Soft-NMS keeps the overlapping box with a decayed score: 0.7 * exp(-IoU^2 / 0.5).
  o = tinyOptions("yolov8_tiny.onnx");
  o.nms.method = NmsMethod::soft_gaussian;
  o.detect.score_threshold = 0.15;
  d = OnnxYoloDetector(o).detect(grey(64, 64));
  ASSERT_EQ(d.size(), 3u);
  const double ov = iou({30, 30, 50, 50}, {31, 31, 51, 51});
  EXPECT_NEAR(d[2].score, 0.7 * std::exp(-ov * ov / 0.5), 1e-5);
  // Explicit layout that the shape contradicts.
  o = tinyOptions("yolov8_tiny.onnx");
  o.layout = YoloLayout::yolox;
  EXPECT_THROW(OnnxYoloDetector{o}, Error);
}

TEST(YoloDecode, BadModelsGiveClearErrors) {
  auto message = [](const OnnxYoloOptions& o) {
    try {
      OnnxYoloDetector d(o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string m = message(tinyOptions("not_a_model.onnx"));
  EXPECT_NE(m.find("not_a_model.onnx"), std::string::npos) << m;
  EXPECT_NE(m.find("ONNX"), std::string::npos) << m;
  m = message(tinyOptions("bad_shape.onnx"));
  EXPECT_NE(m.find("1x1x7"), std::string::npos) << m;
  m = message(tinyOptions("missing.onnx"));
  EXPECT_NE(m.find("not found"), std::string::npos) << m;
  OnnxYoloOptions o = tinyOptions("yolov5_tiny.onnx");
  o.detect.classes = {47};  // COCO 'apple' on a 3-class model
  m = message(o);
  EXPECT_NE(m.find("class 47"), std::string::npos) << m;
  EXPECT_NE(m.find("3 classes"), std::string::npos) << m;
  o = tinyOptions("yolov5_tiny.onnx");
  o.input_width = 50;
  EXPECT_NE(message(o).find("multiple of 32"), std::string::npos);
  // Raw tensors: shapes no layout fits.
  const float data[12] = {};
  EXPECT_THROW(detectLayout({{1, 12}, data}, 64, 64), Error);
  EXPECT_THROW(detectLayout({{2, 6, 2}, data}, 64, 64), Error);
  EXPECT_THROW(detectLayout({{1, 3, 4}, data}, 64, 64), Error);
  EXPECT_THROW(parseYoloLayout("yolov9000"), Error);
}

TEST(Nms, HardLinearGaussian) {
  const std::vector<Detection2D> d = {box(0, 0, 10, 10, 0.9), box(1, 0, 11, 10, 0.8), box(30, 30, 40, 40, 0.7),
                                      box(0, 0, 10, 10, 0.6, 1)};
  auto hard = nonMaximumSuppression(d);
  ASSERT_EQ(hard.size(), 3u);  // the other class is never suppressed
  EXPECT_DOUBLE_EQ(hard[0].score, 0.9);
  EXPECT_DOUBLE_EQ(hard[1].score, 0.7);
  NmsOptions agnostic;
  agnostic.class_agnostic = true;
  EXPECT_EQ(nonMaximumSuppression(d, agnostic).size(), 2u);
  const double ov = iou(d[0].box_px, d[1].box_px);  // 9/11
  NmsOptions lin;
  lin.method = NmsMethod::soft_linear;
  auto l = nonMaximumSuppression(d, lin);
  ASSERT_EQ(l.size(), 4u);
  EXPECT_NEAR(l.back().score, 0.8 * (1 - ov), 1e-12);  // paper s002 eq. 2, linear
  NmsOptions gau;
  gau.method = NmsMethod::soft_gaussian;
  gau.sigma = 0.3;
  auto g = nonMaximumSuppression(d, gau);
  ASSERT_EQ(g.size(), 4u);
  EXPECT_NEAR(g.back().score, 0.8 * std::exp(-ov * ov / 0.3), 1e-12);
  EXPECT_TRUE(nonMaximumSuppression({}).empty());
  NmsOptions bad;
  bad.iou_threshold = 0;
  EXPECT_THROW(nonMaximumSuppression(d, bad), Error);
  EXPECT_EQ(parseNmsMethod("soft-gaussian"), NmsMethod::soft_gaussian);
  EXPECT_THROW(parseNmsMethod("softest"), Error);
}

TEST(ColourDetector, FindsRedApplesInAGeneratedScene) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = 77;
  so.n_apples = 10;
  so.max_occlusion = 0.3;
  const sim::Scene scene = sim::generateScene(so, cam);
  const sim::Rendered r = sim::render(scene, cam, 77);
  const ColourDetector det;
  const auto dets = det.detect(r.frame.color, &r.frame.depth, &r.frame.intrinsics);
  int red_truth = 0, found = 0;
  for (size_t k = 0; k < r.truth.size(); ++k) {
    const auto& t = r.truth[k];
    if (t.variety == sim::Variety::green || t.visible_px < 300 || t.visible_fraction < 0.7) continue;
    ++red_truth;
    for (const auto& d : dets) found += iou(d.box_px, t.box_px) > 0.5 ? 1 : 0;
  }
  ASSERT_GT(red_truth, 2);
  EXPECT_GE(found, red_truth * 6 / 10) << found << " of " << red_truth;
  // Nothing red, nothing found.
  EXPECT_TRUE(det.detect(grey(320, 240)).empty());
  // Size mismatch with depth is an error.
  DepthImage small;
  small.width = 10, small.height = 10;
  small.raw.assign(100, 0);
  EXPECT_THROW(det.detect(r.frame.color, &small, &r.frame.intrinsics), Error);
}

TEST(Metrics, Ap50PrecisionRecallF1) {
  // Two images, three truth boxes; predictions: 2 hits, 1 miss (false positive), 1 truth unfound.
  const std::vector<std::vector<Box>> truth = {{{0, 0, 10, 10}, {20, 20, 30, 30}}, {{0, 0, 10, 10}}};
  const std::vector<std::vector<Detection2D>> pred = {
      {box(0, 0, 10, 10, 0.9), box(50, 50, 60, 60, 0.8), box(0, 0, 10, 10, 0.7)},  // duplicate = FP
      {box(1, 0, 11, 10, 0.6)}};
  const DetectionMetrics m = evaluateDetections(pred, truth, 0.5);
  EXPECT_EQ(m.n_truth, 3);
  EXPECT_EQ(m.n_detections, 4);
  EXPECT_EQ(m.true_positives, 2);
  EXPECT_NEAR(m.precision, 0.5, 1e-12);
  EXPECT_NEAR(m.recall, 2.0 / 3, 1e-12);
  EXPECT_NEAR(m.f1, 2 * 0.5 * (2.0 / 3) / (0.5 + 2.0 / 3), 1e-12);
  // Ranked: TP(0.9) FP(0.8) FP(0.7) TP(0.6): precision envelope 1 at r=1/3, 0.5 at r=2/3.
  EXPECT_NEAR(m.ap50, 1.0 / 3 * 1.0 + 1.0 / 3 * 0.5, 1e-12);
  EXPECT_THROW(evaluateDetections(pred, {{}}, 0.5), Error);
}

TEST(BuiltinModel, LoadsAndFindsNothingInABlankImage) {
  const OnnxYoloOptions o = builtinModelOptions();
  const OnnxYoloDetector det(o);
  EXPECT_EQ(det.layout(), YoloLayout::fcos);
  EXPECT_EQ(det.numClasses(), 1);
  EXPECT_TRUE(det.detect(grey(640, 640)).empty());
  // The exported graph has dynamic height and width: other input sizes load and run.
  for (int size : {320, 448, 640}) {
    OnnxYoloOptions other = o;
    other.input_width = other.input_height = size;
    EXPECT_NO_THROW(OnnxYoloDetector(other).detect(grey(640, 480))) << size;
  }
  EXPECT_NO_THROW(det.detect(grey(3000, 1)));  // a strip letterboxes to one row, not to an empty resize
  EXPECT_NO_THROW(det.detect(grey(1, 3000)));
  // Soft-NMS Gaussian is the built-in's operating point (MODEL_CARD.md).
  EXPECT_EQ(o.nms.method, NmsMethod::soft_gaussian);
  // On the bundled sample it runs and returns boxes inside the image.
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  sim::SceneOptions so;
  so.seed = 3;
  const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, 3);
  for (const auto& d : det.detect(r.frame.color)) {
    EXPECT_GE(d.box_px.x0, 0);
    EXPECT_LE(d.box_px.x1, 640);
    EXPECT_EQ(d.class_name, "apple");
    EXPECT_GE(d.score, o.detect.score_threshold);
  }
}

// Found by fuzz_onnx_model (fuzz/regressions/onnx_model/): a tensor whose data is shorter than
// its dims, or (raw_and_typed_data.onnx, 2026-12-20) raw data of the right length beside a
// shorter int32_data, made OpenCV's importer read past its buffer; a weight defined nowhere
// made it dereference null. The structure check refuses them first.
TEST(OnnxYolo, MalformedModelFilesAreRefusedBeforeOpenCV) {
  namespace fs = std::filesystem;
  const std::string dir = pomona::test::sourcePath("fuzz/regressions/onnx_model");
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    detect::OnnxYoloOptions o;
    o.model_path = e.path().string();
    o.input_width = o.input_height = 64;
    try {
      detect::OnnxYoloDetector d(o);
      ADD_FAILURE() << e.path() << " loaded";
    } catch (const Error& err) {
      EXPECT_NE(std::string(err.what()).find(e.path().string()), std::string::npos) << err.what();
    }
    ++n;
  }
  EXPECT_GE(n, 1);
  // A truncated copy of a real model.
  const std::string good = pomona::test::readBytes(pomona::test::sourcePath("tests/data/models/yolov8_tiny.onnx"));
  const std::string cut = pomona::test::scratch("onnx_cut") + "/cut.onnx";
  pomona::test::writeBytes(cut, good.substr(0, good.size() - 40));
  detect::OnnxYoloOptions o;
  o.model_path = cut;
  o.input_width = o.input_height = 64;
  EXPECT_THROW(detect::OnnxYoloDetector{o}, Error);
}

// The fcos layout (the built-in model's raw head): softplus distances in strides from the cell
// centre and a logit; checked against a hand-made tensor.
TEST(YoloDecode, FcosGridDecodesExactBoxes) {
  const int GW = 4, GH = 3, S = 16;           // a 64 x 48 input
  std::vector<float> t(5 * GW * GH, -10.0f);  // all logits very low
  auto set = [&](int ch, int gx, int gy, float v) { t[static_cast<size_t>(ch) * GW * GH + gy * GW + gx] = v; };
  const auto inv_softplus = [](double y) { return static_cast<float>(std::log(std::expm1(y))); };
  // Cell (2, 1), centre (40, 24): l t r b = 1, 0.5, 2, 1.5 strides -> box [24, 16, 72, 48].
  set(0, 2, 1, inv_softplus(1.0));
  set(1, 2, 1, inv_softplus(0.5));
  set(2, 2, 1, inv_softplus(2.0));
  set(3, 2, 1, inv_softplus(1.5));
  set(4, 2, 1, 2.0f);  // score sigmoid(2) = 0.881
  TensorView v;
  v.dims = {1, 5, GH, GW};
  v.data = t.data();
  ASSERT_EQ(detectLayout(v, GW * S, GH * S), YoloLayout::fcos);
  const auto d = decodeYolo(v, YoloLayout::fcos, GW * S, GH * S, 0.5);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d[0].box_px.x0, 24, 1e-4);
  EXPECT_NEAR(d[0].box_px.y0, 16, 1e-4);
  EXPECT_NEAR(d[0].box_px.x1, 72, 1e-4);
  EXPECT_NEAR(d[0].box_px.y1, 48, 1e-4);
  EXPECT_NEAR(d[0].score, 1 / (1 + std::exp(-2.0)), 1e-6);
  EXPECT_THROW(decodeYolo(v, YoloLayout::fcos, 60, 48, 0.5), Error);  // 60 is no stride multiple of 4 cells
}

// Tiling: the passes cover the image, neighbours overlap by the configured share, automatic
// mode tiles only when the whole image would shrink apples well below the tile scale.
TEST(Tiling, PassesCoverTheImageWithOverlap) {
  TilingOptions o;
  o.tile_px = 640;  // the built-in model's
  auto passes = planDetectionPasses(1280, 720, 384, 384, o);
  ASSERT_EQ(passes.size(), 7u);  // 3 x 2 tiles (1280: step 480) + the whole image
  EXPECT_FALSE(passes.back().is_tile);
  EXPECT_EQ(passes.back().width, 1280);
  std::vector<int> cover(1280 * 720, 0);
  for (size_t i = 0; i + 1 < passes.size(); ++i) {
    const DetectionPass& p = passes[i];
    EXPECT_TRUE(p.is_tile);
    EXPECT_EQ(p.width, 640);
    EXPECT_EQ(p.height, 640);
    EXPECT_GE(p.x, 0);
    EXPECT_GE(p.y, 0);
    EXPECT_LE(p.x + p.width, 1280);
    EXPECT_LE(p.y + p.height, 720);
    for (int y = p.y; y < p.y + p.height; ++y)
      for (int x = p.x; x < p.x + p.width; ++x) ++cover[static_cast<size_t>(y) * 1280 + x];
  }
  EXPECT_EQ(*std::min_element(cover.begin(), cover.end()), 1);
  // Horizontal neighbours share at least overlap x tile.
  EXPECT_GE(passes[0].x + 640 - passes[1].x, 0.25 * 640);
  // A 640 x 480 frame is at the trained scale: one pass, in every mode but "on" too (it fits a tile).
  EXPECT_EQ(planDetectionPasses(640, 480, 384, 384, o).size(), 1u);
  o.mode = TilingMode::always;
  EXPECT_EQ(planDetectionPasses(640, 480, 384, 384, o).size(), 1u);
  EXPECT_EQ(planDetectionPasses(848, 480, 384, 384, o).size(), 3u);  // 2 tiles + whole
  o.mode = TilingMode::automatic;
  EXPECT_EQ(planDetectionPasses(848, 480, 384, 384, o).size(), 1u);  // scale 0.45 of 0.6: close enough
  o.mode = TilingMode::off;
  EXPECT_EQ(planDetectionPasses(4000, 3000, 384, 384, o).size(), 1u);
  // A huge frame stays within max_tiles (the tiles grow instead).
  o.mode = TilingMode::automatic;
  passes = planDetectionPasses(20000, 20000, 384, 384, o);
  EXPECT_LE(passes.size(), 65u);
  EXPECT_GT(passes.size(), 4u);
  o.whole_image = false;
  EXPECT_TRUE(planDetectionPasses(1280, 720, 384, 384, o).back().is_tile);
  o.overlap = 0.9;
  EXPECT_THROW(planDetectionPasses(1280, 720, 384, 384, o), Error);
  EXPECT_THROW(parseTilingMode("sometimes"), Error);
  EXPECT_EQ(parseTilingMode(toString(TilingMode::always)), TilingMode::always);
}

// A model that takes any input size gets one whole-image pass at the tile scale instead of
// tiles (automatic mode): 1280 x 720 at 384 / 640 = 0.6 is 768 x 432, padded to 768 x 448; and
// every pass's input trimmed to its aspect.
TEST(Tiling, AModelOfAnyInputSizeGetsOneGrownPass) {
  TilingOptions o;
  o.tile_px = 640;
  auto passes = planDetectionPasses(1280, 720, 384, 384, o, true);
  ASSERT_EQ(passes.size(), 1u);
  EXPECT_FALSE(passes[0].is_tile);
  EXPECT_EQ(passes[0].width, 1280);
  EXPECT_EQ(passes[0].height, 720);
  EXPECT_EQ(passes[0].input_w, 768);
  EXPECT_EQ(passes[0].input_h, 448);
  const Letterbox lb = letterboxFor(1280, 720, passes[0].input_w, passes[0].input_h);
  EXPECT_DOUBLE_EQ(lb.scale, 0.6);  // the tiles' scale exactly
  // 1920 x 1080: 1152 x 648 -> 1152 x 672; a 1024 x 1024 tile: 614.4 -> 640 x 640.
  passes = planDetectionPasses(1920, 1080, 384, 384, o, true);
  ASSERT_EQ(passes.size(), 1u);
  EXPECT_EQ(passes[0].input_w, 1152);
  EXPECT_EQ(passes[0].input_h, 672);
  EXPECT_EQ(planDetectionPasses(1024, 1024, 384, 384, o, true)[0].input_w, 640);
  // Where tiling would not apply, the input is only trimmed to the image's aspect at the
  // letterbox's scale: 640 x 480 into 384 x 384 is 384 x 288 (scale 0.6 either way); a square
  // image keeps the configured input (0 x 0), and so does every pass of a fixed-size model.
  passes = planDetectionPasses(640, 480, 384, 384, o, true);
  ASSERT_EQ(passes.size(), 1u);
  EXPECT_EQ(passes[0].input_w, 384);
  EXPECT_EQ(passes[0].input_h, 288);
  EXPECT_DOUBLE_EQ(letterboxFor(640, 480, 384, 288).scale, letterboxFor(640, 480, 384, 384).scale);
  EXPECT_EQ(planDetectionPasses(640, 640, 384, 384, o, true)[0].input_w, 0);
  EXPECT_EQ(planDetectionPasses(640, 480, 384, 384, o, false)[0].input_w, 0);
  EXPECT_EQ(planDetectionPasses(100, 3, 384, 384, o, true)[0].input_h, 32);  // at least one stride
  EXPECT_EQ(planDetectionPasses(100, 3, 16, 16, o, true)[0].input_w, 0);  // a network under one stride: as configured
  o.trim_padding = false;
  EXPECT_EQ(planDetectionPasses(640, 480, 384, 384, o, true)[0].input_w, 0);
  o.trim_padding = true;
  // A grown input past max_grown_side (4000 x 3000 needs 2400 x 1824), "on", or grow_input off: tiles.
  EXPECT_GT(planDetectionPasses(4000, 3000, 384, 384, o, true).size(), 1u);
  o.max_grown_side = 2400;
  EXPECT_EQ(planDetectionPasses(4000, 3000, 384, 384, o, true).size(), 1u);
  o.mode = TilingMode::always;
  passes = planDetectionPasses(1280, 720, 384, 384, o, true);
  ASSERT_EQ(passes.size(), 7u);
  EXPECT_EQ(passes[0].input_w, 0);        // a 640 x 640 tile fills the 384 x 384 input
  EXPECT_EQ(passes.back().input_w, 384);  // the whole frame at scale 0.3: 384 x 216 -> 384 x 224
  EXPECT_EQ(passes.back().input_h, 224);
  o.mode = TilingMode::automatic;
  o.grow_input = false;
  EXPECT_EQ(planDetectionPasses(1280, 720, 384, 384, o, true).size(), 7u);
  o.max_grown_side = 100;
  EXPECT_THROW(planDetectionPasses(1280, 720, 384, 384, o, true), Error);  // not a multiple of 32
  // The tiny constant models give the same output at every input size: they are tiled.
  for (const char* file : {"yolov8_tiny.onnx", "yolov5_tiny.onnx", "yolox_tiny.onnx"}) {
    const OnnxYoloDetector det(tinyOptions(file));
    EXPECT_FALSE(det.takesAnySize()) << file;
    EXPECT_EQ(det.passesFor(128, 64).size(), 4u) << file;  // 64-px tiles at x = 0, 32, 64 + the whole
  }
  // A tiny model of dynamic height and width (every stride-16 cell gives the same box, score
  // 0.881): probed yes; a 64 x 32 image runs at 64 x 32 (8 cells, 8 boxes, none from padding
  // rows), a 160 x 32 one as one grown pass (20 cells) instead of tiles.
  OnnxYoloOptions any = tinyOptions("fcos_any_size.onnx");
  any.layout = YoloLayout::automatic;
  any.nms.iou_threshold = 0.9;  // neighbouring cells' boxes (clamped to the image) overlap by up to 0.48
  const OnnxYoloDetector any_size(any);
  EXPECT_EQ(any_size.layout(), YoloLayout::fcos);
  EXPECT_TRUE(any_size.takesAnySize());
  passes = any_size.passesFor(64, 32);
  ASSERT_EQ(passes.size(), 1u);
  EXPECT_EQ(passes[0].input_w, 64);
  EXPECT_EQ(passes[0].input_h, 32);
  std::vector<Detection2D> dets = any_size.detect(grey(64, 32));
  EXPECT_EQ(dets.size(), 8u);
  for (const auto& d : dets) EXPECT_NEAR(d.score, 1 / (1 + std::exp(-2.0)), 1e-5);
  ASSERT_EQ(any_size.passesFor(160, 32).size(), 1u);
  EXPECT_EQ(any_size.detect(grey(160, 32)).size(), 20u);
  // The built-in model's graph has dynamic height and width.
  const OnnxYoloDetector builtin(builtinModelOptions());
  EXPECT_TRUE(builtin.takesAnySize());
  passes = builtin.passesFor(1280, 720);
  ASSERT_EQ(passes.size(), 1u);
  EXPECT_EQ(passes[0].input_w, 768);
  EXPECT_EQ(builtin.passesFor(640, 480)[0].input_h, 288);
}

TEST(Tiling, BoxesCutByAnInnerTileEdgeAreDropped) {
  const DetectionPass tile{640, 0, 640, 640, true};  // of a 1280 x 720 image: inner edges left and bottom
  EXPECT_TRUE(cutByTileEdge({640.5, 100, 680, 140}, tile, 1280, 720, 1.0));   // at the left (inner) edge
  EXPECT_TRUE(cutByTileEdge({700, 600, 740, 639.5}, tile, 1280, 720, 1.0));   // at the bottom (inner) edge
  EXPECT_FALSE(cutByTileEdge({1200, 100, 1240, 140}, tile, 1280, 720, 1.0));  // inside
  EXPECT_FALSE(cutByTileEdge({1240, 0, 1280, 40}, tile, 1280, 720, 1.0));     // at image edges: not cut
  const DetectionPass whole{0, 0, 1280, 720, false};
  EXPECT_FALSE(cutByTileEdge({0, 0, 10, 10}, whole, 1280, 720, 1.0));
}

// The tiny constant model gives the same boxes in every pass, so a tiled image shows where each
// tile sits: 128 x 64 into 64 x 64 at native scale gives tiles at x = 0, 32, 64, plus the whole
// image at scale 0.5 (16 px bands above and below).
TEST(Tiling, TilesMapBackToTheImageAndMergeByOneNms) {
  OnnxYoloOptions o = tinyOptions("yolov8_tiny.onnx");
  o.tiling.mode = TilingMode::always;
  const OnnxYoloDetector det(o);
  EXPECT_EQ(det.passesFor(128, 64).size(), 4u);
  std::vector<double> x0;
  for (const auto& d : det.detect(grey(128, 64)))
    if (d.class_id == 0) x0.push_back(d.box_px.x0);
  std::sort(x0.begin(), x0.end());
  ASSERT_EQ(x0.size(), 4u);
  EXPECT_NEAR(x0[0], 12, 1e-4);        // tile at 0
  EXPECT_NEAR(x0[1], 12 / 0.5, 1e-4);  // the whole image
  EXPECT_NEAR(x0[2], 32 + 12, 1e-4);   // tile at 32
  EXPECT_NEAR(x0[3], 64 + 12, 1e-4);   // tile at 64
  // Two passes over the same pixels give one box: a 64 x 64 image in "on" mode is one pass.
  EXPECT_EQ(det.passesFor(64, 64).size(), 1u);
}

// The built-in model on four rendered frames side by side (1280 x 960): one pass shrinks the
// apples to half the trained scale; tiles keep it, and so does the default (one pass with the
// input grown to 768 x 576). Both find about what the model finds in each frame alone, far more
// than one letterboxed pass, and the tiles' merge leaves (almost) no apple with two boxes.
TEST(Tiling, BuiltinModelKeepsSmallApplesOnLargeImages) {
  const sim::CameraModel cam = sim::cameraModel("realsense-d415");
  ColorImage big;
  big.width = 1280, big.height = 960;
  big.bgr.assign(static_cast<size_t>(big.width) * big.height * 3, 0);
  std::vector<Box> truth;
  OnnxYoloOptions o = builtinModelOptions();
  const OnnxYoloDetector native(o);  // on each 640 x 480 frame alone: the trained scale
  int at_native_scale = 0;
  for (int q = 0; q < 4; ++q) {
    sim::SceneOptions so;
    so.seed = 40 + static_cast<std::uint64_t>(q);
    const sim::Rendered r = sim::render(sim::generateScene(so, cam), cam, 7);
    const int ox = (q % 2) * 640, oy = (q / 2) * 480;
    for (int y = 0; y < 480; ++y)
      std::copy_n(r.frame.color.bgr.begin() + static_cast<std::ptrdiff_t>(y) * 640 * 3, 640 * 3,
                  big.bgr.begin() + (static_cast<std::ptrdiff_t>(oy + y) * 1280 + ox) * 3);
    const auto dets = native.detect(r.frame.color);
    for (const auto& a : r.truth)
      if (a.visible_fraction >= 0.5 && a.box_px.area() > 0) {
        truth.push_back({a.box_px.x0 + ox, a.box_px.y0 + oy, a.box_px.x1 + ox, a.box_px.y1 + oy});
        at_native_scale +=
            std::any_of(dets.begin(), dets.end(), [&](const Detection2D& d) { return iou(d.box_px, a.box_px) >= 0.5; });
      }
  }
  ASSERT_GE(truth.size(), 20u);
  auto found = [&](const std::vector<Detection2D>& dets, int* duplicates) {
    int n = 0;
    *duplicates = 0;
    for (const Box& t : truth) {
      int hits = 0;
      for (const auto& d : dets) hits += iou(d.box_px, t) >= 0.5;
      n += hits > 0;
      *duplicates += hits > 1;
    }
    return n;
  };
  o.tiling.mode = TilingMode::off;
  int dup_one = 0, dup_tiled = 0;
  const int one_pass = found(OnnxYoloDetector(o).detect(big), &dup_one);
  o.tiling.mode = TilingMode::always;
  const OnnxYoloDetector tiled(o);
  ASSERT_EQ(tiled.passesFor(1280, 960).size(), 7u);
  const int with_tiles = found(tiled.detect(big), &dup_tiled);
  o.tiling.mode = TilingMode::automatic;
  const OnnxYoloDetector grown(o);
  const auto grown_passes = grown.passesFor(1280, 960);
  ASSERT_EQ(grown_passes.size(), 1u);
  EXPECT_EQ(grown_passes[0].input_w, 768);
  EXPECT_EQ(grown_passes[0].input_h, 576);
  int dup_grown = 0;
  const int with_grown = found(grown.detect(big), &dup_grown);
  EXPECT_GE(with_tiles, one_pass + 0.25 * truth.size()) << one_pass << " in one pass";
  EXPECT_GE(with_grown, one_pass + 0.25 * truth.size()) << one_pass << " in one pass";
  // Both give back what the model finds at its trained scale (each frame alone).
  EXPECT_GE(with_tiles, 0.9 * at_native_scale)
      << with_tiles << " of " << truth.size() << ", " << at_native_scale << " alone";
  EXPECT_GE(with_grown, 0.9 * at_native_scale)
      << with_grown << " of " << truth.size() << ", " << at_native_scale << " alone";
  EXPECT_LE(dup_tiled, 0.05 * truth.size());
  EXPECT_LE(dup_grown, 0.05 * truth.size());
  std::printf(
      "tiling: %d of %zu apples in one pass, %d with tiles (%d duplicated), %d with a grown input (%d), "
      "%d in the frames alone\n",
      one_pass, truth.size(), with_tiles, dup_tiled, with_grown, dup_grown, at_native_scale);
}
