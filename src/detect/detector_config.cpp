#include "pomona/detect/detector_config.hpp"

#include <cmath>

#include "pomona/detect/colour_detector.hpp"
#include "pomona/detect/onnx_yolo.hpp"
#include "pomona/error.hpp"

namespace pomona::detect {

bool DetectorConfig::IsValid(std::string* why, const std::string& p) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (kind != "builtin" && kind != "colour" && kind != "onnx")
    return fail(p + (p == "--" ? "detector" : "kind") + ": '" + kind + "' is not one of builtin, colour, onnx");
  // score is -1 when not given; NaN must not fall through to the default silently.
  if (std::isnan(score) || score > 1) return fail(p + "score must be in [0, 1]");
  if (!(iou > 0 && iou <= 1)) return fail(p + "iou must be in (0, 1]");
  if (input_size < 0 || input_size % 32 != 0) return fail(p + "input-size must be a positive multiple of 32");
  if (tiling != "off" && tiling != "auto" && tiling != "on")
    return fail(p + "tiling: '" + tiling + "' is not one of off, auto, on");
  if (tile_size < 0 || tile_size > 1 << 16)
    return fail(p + "tile-size must be 0 (the detector's own) or 1..65536 pixels");
  if (max_detections <= 0) return fail(p + "max-detections must be positive");
  if (kind == "builtin" && !model.empty())
    return fail(p + "model needs the onnx detector (the built-in model is fixed)");
  if (kind == "onnx" && model.empty()) return fail("the onnx detector needs " + p + "model FILE.onnx");
  return true;
}

double defaultScoreThreshold(const DetectorConfig& c) {
  if (c.kind == "colour") return ColourDetectorOptions{}.detect.score_threshold;
  if (c.kind == "builtin") return builtinModelOptions().detect.score_threshold;
  return OnnxYoloOptions{}.detect.score_threshold;
}

std::unique_ptr<Detector> makeDetector(const DetectorConfig& c, const std::string& prefix) {
  std::string why;
  if (!c.IsValid(&why, prefix)) throw Error(why);
  if (c.kind == "colour") {
    ColourDetectorOptions o;
    if (c.score >= 0) o.detect.score_threshold = c.score;
    o.detect.max_detections = c.max_detections;
    return std::make_unique<ColourDetector>(o);
  }
  OnnxYoloOptions o;
  if (c.kind == "builtin") {
    o = builtinModelOptions();
    if (c.input_size > 0) o.input_width = o.input_height = c.input_size;  // the model takes any size
  } else {
    o.model_path = c.model;
    if (c.input_size > 0) o.input_width = o.input_height = c.input_size;
    o.layout = parseYoloLayout(c.layout);
    o.nms.iou_threshold = c.iou;
  }
  if (!c.nms.empty()) o.nms.method = parseNmsMethod(c.nms);
  o.tiling.mode = parseTilingMode(c.tiling);
  if (c.tile_size > 0) o.tiling.tile_px = c.tile_size;
  if (c.score >= 0) o.detect.score_threshold = c.score;
  o.detect.classes = c.classes;
  o.detect.max_detections = c.max_detections;
  return std::make_unique<OnnxYoloDetector>(o);
}

}  // namespace pomona::detect
