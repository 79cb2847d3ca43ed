#include "pomona/detect/metrics.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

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
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return pred[i][a].score > pred[i][b].score; });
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

std::vector<Box> readYoloLabels(const std::string& path, int w, int h) {
  if (!std::filesystem::exists(path)) throw Error(path + ": label file not found");
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open label file");
  std::vector<Box> boxes;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    double cls, cx, cy, bw, bh;
    std::string extra;
    if (!(ss >> cls >> cx >> cy >> bw >> bh) || (ss >> extra))
      throw Error(path + ":" + std::to_string(n) + ": expected 'class cx cy w h' (5 numbers)");
    if (!(cx >= 0 && cx <= 1 && cy >= 0 && cy <= 1 && bw > 0 && bw <= 1 && bh > 0 && bh <= 1))
      throw Error(path + ":" + std::to_string(n) + ": cx cy w h must be normalised to 0..1 (w, h > 0)");
    boxes.push_back({(cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h});
  }
  return boxes;
}

}  // namespace pomona::detect
