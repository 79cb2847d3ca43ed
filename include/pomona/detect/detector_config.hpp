#pragma once
// Which detector to run, as plain settings (the CLI's --detector options, a PipelineConfig's
// `detector:` section), and the factory that builds it.
#include <memory>
#include <string>
#include <vector>

#include "pomona/detect/detector.hpp"

namespace pomona::detect {

struct DetectorConfig {
  std::string kind = "builtin";  // builtin (the shipped model) | colour (no weights) | onnx (model)
  std::string model;             // YOLO ONNX file for kind onnx
  std::string layout = "auto";   // onnx output layout: auto, yolov5, yolov8, yolo11, yolox
  std::string nms;               // hard | soft-linear | soft-gaussian; "" = the detector's own
  int input_size = 0;            // network input side (multiple of 32); 0 = the detector's own
  std::string tiling = "auto";   // larger images: off | auto (grown input or tiles) | on (tiles); tiling.hpp
  int tile_size = 0;             // tile side in image pixels; 0 = the detector's own (builtin 640, onnx its input side)
  double score = -1;             // score threshold; < 0 = the detector's own
  double iou = 0.45;             // NMS IoU threshold (onnx)
  std::vector<int> classes;      // class ids kept; empty = all
  int max_detections = 300;
  // Field names in messages are prefixed with `prefix` ("--" on the CLI, "detector." in YAML).
  bool IsValid(std::string* why, const std::string& prefix = "") const;
};

// Throws pomona::Error when the config is not valid (or the model cannot be loaded).
std::unique_ptr<Detector> makeDetector(const DetectorConfig& config, const std::string& prefix = "");
// The score threshold the configured detector uses when `score` is not set.
double defaultScoreThreshold(const DetectorConfig& config);

}  // namespace pomona::detect
