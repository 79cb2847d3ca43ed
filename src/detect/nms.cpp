#include "pomona/detect/nms.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "pomona/error.hpp"

namespace pomona::detect {

NmsMethod parseNmsMethod(const std::string& n) {
  if (n == "hard") return NmsMethod::hard;
  if (n == "soft-linear") return NmsMethod::soft_linear;
  if (n == "soft-gaussian") return NmsMethod::soft_gaussian;
  throw Error("unknown NMS method '" + n + "' (known: hard, soft-linear, soft-gaussian)");
}

std::string toString(NmsMethod m) {
  switch (m) {
    case NmsMethod::hard: return "hard";
    case NmsMethod::soft_linear: return "soft-linear";
    case NmsMethod::soft_gaussian: return "soft-gaussian";
  }
  return "?";
}

bool NmsOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(iou_threshold > 0 && iou_threshold <= 1)) return fail("iou_threshold must be in (0, 1]");
  if (!(sigma > 0)) return fail("sigma must be positive");
  if (!(min_score >= 0 && min_score < 1)) return fail("min_score must be in [0, 1)");
  return true;
}

std::vector<Detection2D> nonMaximumSuppression(std::vector<Detection2D> dets, const NmsOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("NMS options: " + why);
  std::vector<Detection2D> kept;
  std::vector<double> score(dets.size());
  for (size_t i = 0; i < dets.size(); ++i) score[i] = dets[i].score;
  std::vector<bool> alive(dets.size(), true);
  for (;;) {
    // The best remaining box (first in input order on ties).
    size_t m = dets.size();
    for (size_t i = 0; i < dets.size(); ++i)
      if (alive[i] && (m == dets.size() || score[i] > score[m])) m = i;
    if (m == dets.size()) break;
    alive[m] = false;
    Detection2D best = dets[m];
    best.score = score[m];
    kept.push_back(best);
    for (size_t i = 0; i < dets.size(); ++i) {
      if (!alive[i] || (!o.class_agnostic && dets[i].class_id != best.class_id)) continue;
      const double ov = iou(best.box_px, dets[i].box_px);
      switch (o.method) {
        case NmsMethod::hard:
          if (ov > o.iou_threshold) alive[i] = false;
          break;
        case NmsMethod::soft_linear:
          if (ov >= o.iou_threshold) score[i] *= 1 - ov;
          break;
        case NmsMethod::soft_gaussian: score[i] *= std::exp(-ov * ov / o.sigma); break;
      }
      if (o.method != NmsMethod::hard && score[i] < o.min_score) alive[i] = false;
    }
  }
  return kept;
}

}  // namespace pomona::detect
