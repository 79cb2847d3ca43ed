#include "pomona/detect/metrics.hpp"

#include <algorithm>

#include "pomona/error.hpp"

namespace pomona::detect {

DetectionMetrics evaluateDetections(const std::vector<std::vector<Detection2D>>& pred,
                                    const std::vector<std::vector<Box>>& truth, double thr, double iou_thr) {
  if (pred.size() != truth.size())
    throw Error("evaluateDetections: " + std::to_string(pred.size()) + " prediction lists for " +
                std::to_string(truth.size()) + " images");
  DetectionMetrics m;
  m.n_images = static_cast<int>(pred.size());
  struct Scored {
    double score;
    bool tp;
  };
  std::vector<Scored> all;
  for (size_t i = 0; i < pred.size(); ++i) {
    m.n_truth += static_cast<int>(truth[i].size());
    std::vector<size_t> order(pred[i].size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return pred[i][a].score > pred[i][b].score; });
    std::vector<bool> used(truth[i].size(), false);
    for (size_t k : order) {
      const Detection2D& d = pred[i][k];
      double best = iou_thr;
      int match = -1;
      for (size_t g = 0; g < truth[i].size(); ++g) {
        if (used[g]) continue;
        const double ov = iou(d.box_px, truth[i][g]);
        if (ov >= best) best = ov, match = static_cast<int>(g);
      }
      if (match >= 0) used[static_cast<size_t>(match)] = true;
      all.push_back({d.score, match >= 0});
      if (d.score >= thr) {
        ++m.n_detections;
        m.true_positives += match >= 0;
      }
    }
  }
  m.precision = m.n_detections ? double(m.true_positives) / m.n_detections : 0.0;
  m.recall = m.n_truth ? double(m.true_positives) / m.n_truth : 0.0;
  m.f1 = m.precision + m.recall > 0 ? 2 * m.precision * m.recall / (m.precision + m.recall) : 0.0;
  // AP: precision/recall over the score-ranked list, precision made monotone from the right,
  // area summed at every recall step (all-point interpolation).
  std::stable_sort(all.begin(), all.end(), [](const Scored& a, const Scored& b) { return a.score > b.score; });
  if (m.n_truth == 0) return m;
  std::vector<double> prec, rec;
  int tp = 0;
  for (size_t k = 0; k < all.size(); ++k) {
    tp += all[k].tp;
    prec.push_back(double(tp) / double(k + 1));
    rec.push_back(double(tp) / m.n_truth);
  }
  for (size_t k = prec.size(); k-- > 1;) prec[k - 1] = std::max(prec[k - 1], prec[k]);
  double prev_r = 0;
  for (size_t k = 0; k < prec.size(); ++k) {
    m.ap50 += (rec[k] - prev_r) * prec[k];
    prev_r = rec[k];
  }
  return m;
}

}  // namespace pomona::detect
