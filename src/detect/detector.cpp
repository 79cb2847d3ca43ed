#include "pomona/detect/detector.hpp"

#include <algorithm>
#include <cmath>

namespace pomona::detect {

bool DetectOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(score_threshold >= 0 && score_threshold <= 1)) return fail("score_threshold must be in 0..1");
  if (max_detections < 1) return fail("max_detections must be >= 1");
  for (int c : classes)
    if (c < 0) return fail("class ids must be >= 0 (got " + std::to_string(c) + ")");
  return true;
}

std::vector<Detection2D> applyDetectOptions(std::vector<Detection2D> dets, const DetectOptions& o) {
  dets.erase(std::remove_if(dets.begin(), dets.end(),
                            [&](const Detection2D& d) {
                              if (!(d.score >= o.score_threshold)) return true;
                              return !o.classes.empty() &&
                                     std::find(o.classes.begin(), o.classes.end(), d.class_id) == o.classes.end();
                            }),
             dets.end());
  std::stable_sort(dets.begin(), dets.end(), [](const Detection2D& a, const Detection2D& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.box_px.y0 != b.box_px.y0) return a.box_px.y0 < b.box_px.y0;
    return a.box_px.x0 < b.box_px.x0;
  });
  if (static_cast<int>(dets.size()) > o.max_detections) dets.resize(static_cast<size_t>(o.max_detections));
  return dets;
}

}  // namespace pomona::detect
