#pragma once
// Detection quality against labelled boxes: precision, recall, F1 at the operating score
// threshold and AP50 (all-point interpolated average precision at IoU 0.5, as in the VOC
// 2010+ / COCO definition: area under the monotone precision envelope).
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::detect {

struct DetectionMetrics {
  int n_images = 0, n_truth = 0, n_detections = 0;
  int true_positives = 0;  // at the operating threshold
  double precision = 0, recall = 0, f1 = 0;
  double ap50 = 0;
};

// predictions[i] and truth[i] belong to image i. Greedy matching per image, highest score
// first, each truth box matched once. AP uses every prediction; P/R/F1 those with score >=
// score_threshold.
DetectionMetrics evaluateDetections(const std::vector<std::vector<Detection2D>>& predictions,
                                    const std::vector<std::vector<Box>>& truth, double score_threshold,
                                    double iou_threshold = 0.5);

}  // namespace pomona::detect
