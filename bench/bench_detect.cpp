// Detection benchmark: AP50, precision, recall and F1 on the validation photos of the
// built-in model's training split (data/models/applenet.train.json), for the built-in model
// and the colour fallback; latency per 640x640 image on one core. Prints markdown.
//
//   bench_detect --data ../shared/data/applebbch81 [--split data/models/applenet.train.json]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "pomona/detect/colour_detector.hpp"
#include "pomona/detect/metrics.hpp"
#include "pomona/detect/onnx_yolo.hpp"
#include "pomona/io/rgbd_frame.hpp"

using namespace pomona;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  std::string data = "../shared/data/applebbch81", split = std::string(POMONA_SOURCE_DIR) + "/data/models/applenet.train.json";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--data")) data = argv[i + 1];
    else if (!std::strcmp(argv[i], "--split")) split = argv[i + 1];
  }
  cv::setNumThreads(1);  // latency on one core
  std::ifstream in(split);
  if (!in) {
    std::fprintf(stderr, "bench_detect: cannot open %s\n", split.c_str());
    return 2;
  }
  const nlohmann::json meta = nlohmann::json::parse(in);
  std::set<std::string> val;
  for (const auto& p : meta["val_photos"]) val.insert(p.get<std::string>());
  std::vector<ColorImage> images;
  std::vector<std::vector<Box>> truth;
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(data) / "images")) names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  for (const auto& n : names) {
    if (!val.count(n.substr(0, n.rfind('_')))) continue;
    images.push_back(io::readColorImage((fs::path(data) / "images" / (n + ".jpg")).string()));
    truth.push_back(detect::readYoloLabels((fs::path(data) / "labels" / (n + ".txt")).string(), images.back().width,
                                           images.back().height));
  }
  size_t n_truth = 0;
  for (const auto& t : truth) n_truth += t.size();
  std::printf("# Detection benchmark\n\n%zu validation crops (640x640) from %zu held-out photos, %zu labelled apples; "
              "one core (cv::setNumThreads(1)); latency at the operating score threshold, decoded image in memory to boxes out.\n\n| detector | AP50 | precision | recall | F1 | score threshold | ms per image |\n|---|---|---|---|---|---|---|\n",
              images.size(), val.size(), n_truth);
  // Two detectors per entry: one at the operating score threshold (timed: what a user runs), one at
  // 0.001 for AP (which needs the whole ranking; its many low-score candidates make NMS slower).
  struct Entry {
    std::string name;
    std::unique_ptr<detect::Detector> det;      // score threshold 0.001
    std::unique_ptr<detect::Detector> timed;    // operating threshold
    double threshold;
  };
  std::vector<Entry> entries;
  detect::OnnxYoloOptions b = detect::builtinModelOptions();
  const double b_thr = b.detect.score_threshold;
  auto b_timed = std::make_unique<detect::OnnxYoloDetector>(b);
  b.detect.score_threshold = 0.001;
  entries.push_back({"built-in applenet.onnx", std::make_unique<detect::OnnxYoloDetector>(b), std::move(b_timed), b_thr});
  detect::ColourDetectorOptions c;
  const double c_thr = c.detect.score_threshold;
  auto c_timed = std::make_unique<detect::ColourDetector>(c);
  c.detect.score_threshold = 0.001;
  entries.push_back({"colour fallback (no weights)", std::make_unique<detect::ColourDetector>(c), std::move(c_timed), c_thr});
  for (auto& e : entries) {
    std::vector<std::vector<Detection2D>> pred;
    for (const auto& im : images) pred.push_back(e.det->detect(im));
    e.timed->detect(images.front());  // warm-up
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& im : images) e.timed->detect(im);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / images.size();
    const auto m = detect::evaluateDetections(pred, truth, e.threshold);
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.2f | %.1f |\n", e.name.c_str(), m.ap50, m.precision, m.recall, m.f1,
                e.threshold, ms);
  }
  return 0;
}
