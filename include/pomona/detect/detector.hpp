#pragma once
// Apple detection in a colour image: the interface every detector implements, and the
// options they share. Boxes are in the input image's pixels (x0, y0, x1, y1, pixel edges).
#include <memory>
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::detect {

struct DetectOptions {
  double score_threshold = 0.25;  // detections below are dropped (after NMS / Soft-NMS decay)
  int max_detections = 300;       // best-scoring kept
  std::vector<int> classes;       // class ids kept; empty = every class of the model
  bool IsValid(std::string* why) const;
};

class Detector {
 public:
  virtual ~Detector() = default;
  // depth (optional, aligned to image) lets detectors that can use it reject implausible sizes.
  virtual std::vector<Detection2D> detect(const ColorImage& image, const DepthImage* depth = nullptr,
                                          const Intrinsics* K = nullptr) const = 0;
  virtual std::string name() const = 0;
};

// Keeps the classes asked for, drops scores under the threshold, sorts by score (ties by
// position, so the output is deterministic) and keeps the best max_detections.
std::vector<Detection2D> applyDetectOptions(std::vector<Detection2D> dets, const DetectOptions& options);

}  // namespace pomona::detect
