#pragma once
// Detector choice shared by `pomona detect`, `pomona analyze` and `pomona eval detect`.
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "pomona/detect/detector.hpp"

namespace pomona::app {

struct DetectorArgs {
  std::string detector = "builtin";  // builtin | colour | onnx
  std::string model;                 // --model for onnx
  std::string layout = "auto";
  std::string nms;                   // empty: the detector's own (built-in: soft-gaussian; onnx: hard)
  int input_size = 0;  // 0: the detector's own (built-in: its export size; onnx: 640)
  double score = -1;                 // < 0: the detector's default
  double iou = 0.45;
  std::vector<int> classes;
  int max_detections = 300;
};

void addDetectorOptions(CLI::App* cmd, DetectorArgs& a);
std::unique_ptr<detect::Detector> makeDetector(const DetectorArgs& a);
// The score threshold the chosen detector uses when --score is not given.
double defaultScoreThreshold(const DetectorArgs& a);

}  // namespace pomona::app
