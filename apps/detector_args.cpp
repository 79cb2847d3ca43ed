#include "detector_args.hpp"

#include <cmath>

#include "pomona/detect/colour_detector.hpp"
#include "pomona/detect/onnx_yolo.hpp"
#include "pomona/error.hpp"

namespace pomona::app {

void addDetectorOptions(CLI::App* cmd, DetectorArgs& a) {
  cmd->add_option("--detector", a.detector, "builtin (the shipped model), colour (no weights) or onnx (--model)")
      ->check(CLI::IsMember({"builtin", "colour", "onnx"}))
      ->capture_default_str();
  cmd->add_option("--model", a.model, "YOLO ONNX model for --detector onnx (YOLOv5/v8/11/YOLOX exports)");
  cmd->add_option("--layout", a.layout, "Output layout: auto, yolov5, yolov8, yolo11, yolox")->capture_default_str();
  cmd->add_option("--input-size", a.input_size,
                  "Network input side, pixels, a multiple of 32 (default: the built-in model's own 384, onnx 640)");
  cmd->add_option("--nms", a.nms, "hard, soft-linear or soft-gaussian (default: builtin soft-gaussian, onnx hard)");
  cmd->add_option("--iou", a.iou, "NMS IoU threshold")->capture_default_str();
  cmd->add_option("--score", a.score, "Score threshold (default: the detector's own)");
  cmd->add_option("--classes", a.classes, "Class ids to keep (e.g. 47 = COCO apple); default all");
  cmd->add_option("--max-detections", a.max_detections, "Most detections per image")->capture_default_str();
}

double defaultScoreThreshold(const DetectorArgs& a) {
  if (a.detector == "colour") return detect::ColourDetectorOptions{}.detect.score_threshold;
  if (a.detector == "builtin") return detect::builtinModelOptions().detect.score_threshold;
  return detect::OnnxYoloOptions{}.detect.score_threshold;
}

std::unique_ptr<detect::Detector> makeDetector(const DetectorArgs& a) {
  // --score is -1 when not given; NaN must not fall through to the default silently.
  if (std::isnan(a.score) || (a.score >= 0 && a.score > 1)) throw Error("--score must be in [0, 1]");
  if (std::isnan(a.iou)) throw Error("--iou must be in (0, 1]");
  if (a.input_size < 0) throw Error("--input-size must be a positive multiple of 32");
  if (a.detector == "colour") {
    detect::ColourDetectorOptions o;
    if (a.score >= 0) o.detect.score_threshold = a.score;
    o.detect.max_detections = a.max_detections;
    return std::make_unique<detect::ColourDetector>(o);
  }
  detect::OnnxYoloOptions o;
  if (a.detector == "builtin") {
    if (!a.model.empty()) throw Error("--model needs --detector onnx (the built-in model is fixed)");
    o = detect::builtinModelOptions();
    if (a.input_size > 0) o.input_width = o.input_height = a.input_size;  // the model takes any size
  } else {
    if (a.model.empty()) throw Error("--detector onnx needs --model FILE.onnx");
    o.model_path = a.model;
    if (a.input_size > 0) o.input_width = o.input_height = a.input_size;
    o.layout = detect::parseYoloLayout(a.layout);
    o.nms.iou_threshold = a.iou;
  }
  if (!a.nms.empty()) o.nms.method = detect::parseNmsMethod(a.nms);
  if (a.score >= 0) o.detect.score_threshold = a.score;
  o.detect.classes = a.classes;
  o.detect.max_detections = a.max_detections;
  return std::make_unique<detect::OnnxYoloDetector>(o);
}

}  // namespace pomona::app
