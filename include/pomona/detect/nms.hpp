#pragma once
// Non-maximum suppression: hard NMS, and Soft-NMS (Bodla et al. 2017; paper s002 eq. 2),
// which decays the scores of overlapping boxes instead of deleting them, so that apples in
// a tight cluster are not lost to their neighbours:
//   linear:   s_i <- s_i * (1 - IoU(M, b_i))          if IoU(M, b_i) >= iou_threshold
//   gaussian: s_i <- s_i * exp(-IoU(M, b_i)^2 / sigma)  for every remaining box
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::detect {

enum class NmsMethod { hard, soft_linear, soft_gaussian };
NmsMethod parseNmsMethod(const std::string& name);  // "hard", "soft-linear", "soft-gaussian"
std::string toString(NmsMethod m);

struct NmsOptions {
  NmsMethod method = NmsMethod::hard;
  double iou_threshold = 0.45;  // hard and linear: overlap that suppresses / decays
  double sigma = 0.5;           // gaussian decay width
  double min_score = 0.001;     // Soft-NMS: boxes decayed below this are dropped
  bool class_agnostic = false;  // false: boxes of different classes never suppress each other
  bool IsValid(std::string* why) const;
};

// Returns the kept boxes, highest (decayed) score first. Deterministic: ties are broken by
// input order.
std::vector<Detection2D> nonMaximumSuppression(std::vector<Detection2D> dets, const NmsOptions& options = {});

}  // namespace pomona::detect
