// Detection benchmark: AP50, precision, recall and F1 on the validation photos of the built-in
// model's training split (data/models/applenet.train.json), per data set, for the built-in
// model (at its own input size and at others), any other applenet ONNX given with --compare
// (e.g. the previous model), and the colour fallback; recall by apple size and by overlap with a
// neighbouring label; fragment and merged boxes; latency per 640x640 image on one core; and the
// built-in model on 1280x720 frames (two crops side by side), one pass against tiles. Prints markdown.
//
//   bench_detect --data ../shared/data/applebbch81 ../shared/data/applebbch76
//                [--split data/models/applenet.train.json] [--compare OLD.onnx] [--sizes 384 448]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include "pomona/detect/colour_detector.hpp"
#include "pomona/detect/metrics.hpp"
#include "pomona/io/yolo_labels.hpp"
#include "pomona/detect/onnx_yolo.hpp"
#include "pomona/error.hpp"
#include "pomona/io/rgbd_frame.hpp"

using namespace pomona;
namespace fs = std::filesystem;

namespace {

struct DataSet {
  std::string name;
  std::vector<ColorImage> images;
  std::vector<std::vector<Box>> truth;
  size_t n_photos = 0, n_truth = 0;
};

DataSet loadValidation(const std::string& dir, const std::set<std::string>& val) {
  DataSet d;
  d.name = fs::path(dir).filename().string();
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(dir) / "images")) names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  std::set<std::string> photos;
  for (const auto& n : names) {
    const std::string photo = n.substr(0, n.rfind('_'));
    if (!val.count(photo)) continue;
    photos.insert(photo);
    d.images.push_back(io::readColorImage((fs::path(dir) / "images" / (n + ".jpg")).string()));
    d.truth.push_back(io::readYoloLabels((fs::path(dir) / "labels" / (n + ".txt")).string(), d.images.back().width,
                                         d.images.back().height));
    d.n_truth += d.truth.back().size();
  }
  d.n_photos = photos.size();
  return d;
}

// Recall at the operating threshold for labelled apples whose longer side is in [lo, hi) px.
double recallBySize(const std::vector<std::vector<Detection2D>>& pred, const std::vector<std::vector<Box>>& truth,
                    double threshold, double lo, double hi, size_t* n) {
  size_t found = 0;
  *n = 0;
  for (size_t i = 0; i < truth.size(); ++i)
    for (const Box& t : truth[i]) {
      const double side = std::max(t.width(), t.height());
      if (side < lo || side >= hi) continue;
      ++*n;
      for (const auto& d : pred[i])
        if (d.score >= threshold && iou(d.box_px, t) >= 0.5) {
          ++found;
          break;
        }
    }
  return *n ? double(found) / *n : 0.0;
}

// Recall at the operating threshold for labelled apples whose largest IoU with another label of
// the same crop is in [lo, hi): 0 = alone, above = touching or overlapping a neighbour.
double recallByOverlap(const std::vector<std::vector<Detection2D>>& pred, const std::vector<std::vector<Box>>& truth,
                       double threshold, double lo, double hi, size_t* n) {
  size_t found = 0;
  *n = 0;
  for (size_t i = 0; i < truth.size(); ++i)
    for (size_t j = 0; j < truth[i].size(); ++j) {
      double worst = 0;
      for (size_t k = 0; k < truth[i].size(); ++k)
        if (k != j) worst = std::max(worst, iou(truth[i][j], truth[i][k]));
      if (hi == 0 ? worst > 0 : (worst < lo || worst >= hi)) continue;  // hi == 0: alone (no overlap at all)
      ++*n;
      for (const auto& d : pred[i])
        if (d.score >= threshold && iou(d.box_px, truth[i][j]) >= 0.5) {
          ++found;
          break;
        }
    }
  return *n ? double(found) / *n : 0.0;
}

// Boxes at the operating threshold that match no label (best IoU 0.1-0.5) and are either a
// fragment (at least 80 % of the box inside one label: part of a leaf-covered apple) or a merge
// (covering at least half of each of two or more labels: touching apples in one box).
void fragmentsAndMerges(const std::vector<std::vector<Detection2D>>& pred, const std::vector<std::vector<Box>>& truth,
                        double threshold, size_t* fragments, size_t* merges) {
  *fragments = *merges = 0;
  for (size_t i = 0; i < truth.size(); ++i)
    for (const auto& d : pred[i]) {
      if (d.score < threshold) continue;
      double best = 0, inside = 0;
      int covered = 0;
      for (const Box& t : truth[i]) {
        best = std::max(best, iou(d.box_px, t));
        const double in = intersectionArea(d.box_px, t);
        inside = std::max(inside, in / std::max(d.box_px.area(), 1e-9));
        covered += in >= 0.5 * t.area();
      }
      if (best < 0.1 || best >= 0.5) continue;
      if (covered >= 2)
        ++*merges;
      else if (inside >= 0.8)
        ++*fragments;
    }
}

// Frames of 1280 x 720 made of two validation crops side by side (labels moved with them) and
// 80 grey rows: the built-in model's apples at their photographed size in a frame twice its tile.
void stitchFrames(const DataSet& d, std::vector<ColorImage>* frames, std::vector<std::vector<Box>>* truth) {
  for (size_t i = 0; i + 1 < d.images.size(); i += 2) {
    ColorImage f;
    f.width = 1280, f.height = 720;
    f.bgr.assign(static_cast<size_t>(f.width) * f.height * 3, 114);
    std::vector<Box> t;
    for (size_t k = 0; k < 2; ++k) {
      const ColorImage& c = d.images[i + k];
      const int ox = static_cast<int>(k) * 640;
      for (int y = 0; y < std::min(c.height, 720); ++y)
        for (int x = 0; x < std::min(c.width, 640); ++x)
          for (int ch = 0; ch < 3; ++ch)
            f.bgr[(static_cast<size_t>(y) * 1280 + ox + x) * 3 + ch] =
                c.bgr[(static_cast<size_t>(y) * c.width + x) * 3 + ch];
      for (const Box& b : d.truth[i + k]) t.push_back({b.x0 + ox, b.y0, b.x1 + ox, b.y1});
    }
    frames->push_back(std::move(f));
    truth->push_back(std::move(t));
  }
}

struct Entry {
  std::string name;
  std::unique_ptr<detect::Detector> ranked;  // score threshold 0.001, for AP
  std::unique_ptr<detect::Detector> timed;   // the operating threshold
  double threshold;
};

Entry onnxEntry(const std::string& name, detect::OnnxYoloOptions o) {
  const double thr = o.detect.score_threshold;
  auto timed = std::make_unique<detect::OnnxYoloDetector>(o);
  o.detect.score_threshold = 0.001;
  return {name, std::make_unique<detect::OnnxYoloDetector>(o), std::move(timed), thr};
}

// Every image through the ranked detector (for AP), then the timed one after a warm-up: the
// predictions, and the milliseconds per image at the operating threshold.
std::vector<std::vector<Detection2D>> runEntry(Entry& e, const std::vector<ColorImage>& images, double* ms) {
  std::vector<std::vector<Detection2D>> pred;
  for (const auto& im : images) pred.push_back(e.ranked->detect(im));
  e.timed->detect(images.front());  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& im : images) e.timed->detect(im);
  *ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / images.size();
  return pred;
}

// The top 480 rows of each crop as a 640 x 480 frame (a RealSense-sized colour image); a label
// is kept, clipped, where at least 60 % of its box stays in the frame.
void croppedFrames(const DataSet& d, std::vector<ColorImage>* frames, std::vector<std::vector<Box>>* truth) {
  for (size_t i = 0; i < d.images.size(); ++i) {
    const ColorImage& c = d.images[i];
    if (c.width != 640 || c.height < 480) continue;
    ColorImage f;
    f.width = 640, f.height = 480;
    f.bgr.assign(c.bgr.begin(), c.bgr.begin() + static_cast<std::ptrdiff_t>(640) * 480 * 3);
    std::vector<Box> t;
    for (const Box& b : d.truth[i]) {
      const Box clipped{b.x0, b.y0, b.x1, std::min(b.y1, 480.0)};
      if (clipped.y1 > clipped.y0 && clipped.area() >= 0.6 * b.area()) t.push_back(clipped);
    }
    frames->push_back(std::move(f));
    truth->push_back(std::move(t));
  }
}

struct Variant {
  std::string name;
  detect::OnnxYoloOptions options;
};

// The built-in model's variants on the same frames, same run: AP50, P/R/F1, recall by size and
// time per frame, and each variant's passes with their network inputs.
void frameRows(const std::string& title, const std::vector<ColorImage>& frames,
               const std::vector<std::vector<Box>>& truth, const std::vector<Variant>& variants) {
  if (frames.empty()) return;
  size_t n_truth = 0;
  for (const auto& t : truth) n_truth += t.size();
  std::printf(
      "\n### %s: %zu frames, %zu labelled apples\n\n| built-in model | passes: network inputs | AP50 | precision | "
      "recall | F1 | recall < 32 px | 32-64 px | >= 64 px | ms per frame "
      "|\n|---|---|---|---|---|---|---|---|---|---|\n",
      title.c_str(), frames.size(), n_truth);
  const int fw = frames.front().width, fh = frames.front().height;
  for (const Variant& v : variants) {
    Entry e = onnxEntry(v.name, v.options);
    double ms = 0;
    const std::vector<std::vector<Detection2D>> pred = runEntry(e, frames, &ms);
    const auto m = detect::evaluateDetections(pred, truth, e.threshold);
    std::string inputs;  // each pass's network input, "6 x 384x384" for runs of the same
    const auto passes = static_cast<const detect::OnnxYoloDetector&>(*e.timed).passesFor(fw, fh);
    auto dims = [&](const detect::DetectionPass& p) {
      return p.input_w > 0 ? std::to_string(p.input_w) + "x" + std::to_string(p.input_h)
                           : std::to_string(v.options.input_width) + "x" + std::to_string(v.options.input_height);
    };
    for (size_t i = 0; i < passes.size();) {
      size_t j = i;
      while (j < passes.size() && dims(passes[j]) == dims(passes[i])) ++j;
      inputs += (inputs.empty() ? "" : " + ") + (j - i > 1 ? std::to_string(j - i) + " x " : "") + dims(passes[i]);
      i = j;
    }
    std::printf("| %s | %zu: %s | %.3f | %.3f | %.3f | %.3f", e.name.c_str(), passes.size(), inputs.c_str(), m.ap50,
                m.precision, m.recall, m.f1);
    const double edges[] = {0, 32, 64, 1e9};
    for (int k = 0; k < 3; ++k) {
      size_t n = 0;
      const double r = recallBySize(pred, truth, e.threshold, edges[k], edges[k + 1], &n);
      std::printf(" | %.3f (%zu)", r, n);
    }
    std::printf(" | %.1f |\n", ms);
  }
}

// 1280 x 720 frames: one letterboxed pass (off), tiles (on) and the default (auto: one pass with
// the input grown to the tile scale); 640 x 480 frames: the letterbox's square input against the
// default input trimmed to the frame's aspect.
void largerFrames(const DataSet& d, const detect::OnnxYoloOptions& builtin) {
  std::vector<ColorImage> frames;
  std::vector<std::vector<Box>> truth;
  stitchFrames(d, &frames, &truth);
  std::vector<Variant> v(3, {"", builtin});
  v[0].name = "one pass, letterboxed (tiling off, trim_padding off)";
  v[0].options.tiling.mode = detect::TilingMode::off;
  v[0].options.tiling.trim_padding = false;
  v[1].name = "tiled (on): 640-px tiles + the whole frame";
  v[1].options.tiling.mode = detect::TilingMode::always;
  v[2].name = "one pass, input grown to the tile scale (auto, the default)";
  frameRows(d.name + ", 1280x720 frames (two crops side by side)", frames, truth, v);
  frames.clear(), truth.clear();
  croppedFrames(d, &frames, &truth);
  v.resize(2);
  v[0] = {"letterboxed into the square input (trim_padding off)", builtin};
  v[0].options.tiling.trim_padding = false;
  v[1] = {"input trimmed to the frame (the default)", builtin};
  frameRows(d.name + ", 640x480 frames (each crop's top 480 rows)", frames, truth, v);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Detection benchmark on the built-in model's validation photos"};
  std::vector<std::string> data{"../shared/data/applebbch81"};
  std::string split = std::string(POMONA_SOURCE_DIR) + "/data/models/applenet.train.json", compare;
  std::vector<int> sizes;
  app.add_option("--data", data, "YOLO data set directories (images/, labels/)")->capture_default_str();
  app.add_option("--split", split, "Training record with val_photos")->capture_default_str();
  app.add_option("--compare", compare,
                 "Another applenet ONNX to score beside the built-in one (e.g. the previous model)");
  app.add_option("--sizes", sizes, "Extra input sizes for the built-in model (multiples of 32)");
  bool frames_only = false;
  app.add_flag("--frames-only", frames_only,
               "Only the 1280x720 and 640x480 frames (tiling and input trimming), not the crops");
  CLI11_PARSE(app, argc, argv);
  cv::setNumThreads(1);  // latency on one core
  std::set<std::string> val;
  try {
    val = io::readValidationPhotos(split);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_detect: %s\n", e.what());
    return 2;
  }

  std::vector<Entry> entries;
  const detect::OnnxYoloOptions builtin = detect::builtinModelOptions();
  entries.push_back(onnxEntry("built-in applenet.onnx, " + std::to_string(builtin.input_width) + " px", builtin));
  for (int s : sizes) {
    detect::OnnxYoloOptions o = builtin;
    o.input_width = o.input_height = s;
    entries.push_back(onnxEntry("built-in applenet.onnx, " + std::to_string(s) + " px", o));
  }
  if (!compare.empty()) {
    detect::OnnxYoloOptions o = builtin;
    o.model_path = compare;
    o.layout = detect::YoloLayout::automatic;
    entries.push_back(
        onnxEntry(fs::path(compare).filename().string() + ", " + std::to_string(o.input_width) + " px", o));
  }
  detect::ColourDetectorOptions c;
  const double c_thr = c.detect.score_threshold;
  auto c_timed = std::make_unique<detect::ColourDetector>(c);
  c.detect.score_threshold = 0.001;
  entries.push_back(
      {"colour fallback (no weights)", std::make_unique<detect::ColourDetector>(c), std::move(c_timed), c_thr});

  std::printf(
      "# Detection benchmark\n\nValidation crops (640x640) of the held-out photos in %s; one core "
      "(cv::setNumThreads(1)); latency at the operating score threshold, decoded image in memory to boxes out; "
      "recall by the labelled apple's longer side at the operating threshold, IoU 0.5.\n",
      fs::path(split).filename().string().c_str());
  for (const auto& dir : data) {
    const DataSet d = loadValidation(dir, val);
    if (d.images.empty()) {
      std::printf("\n## %s: no validation crops (none of its photos is in the split)\n", d.name.c_str());
      continue;
    }
    if (frames_only) {
      largerFrames(d, builtin);
      continue;
    }
    std::printf(
        "\n## %s: %zu crops from %zu photos, %zu labelled apples\n\n| detector | AP50 | precision | recall | F1 | "
        "score threshold | recall < 24 px | 24-32 px | 32-64 px | >= 64 px | alone | touching (IoU < 0.1) | "
        "overlapping | fragments / merges per 100 apples | ms per image |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        d.name.c_str(), d.images.size(), d.n_photos, d.n_truth);
    for (auto& e : entries) {
      double ms = 0;
      const std::vector<std::vector<Detection2D>> pred = runEntry(e, d.images, &ms);
      const auto m = detect::evaluateDetections(pred, d.truth, e.threshold);
      std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.2f", e.name.c_str(), m.ap50, m.precision, m.recall, m.f1,
                  e.threshold);
      const double edges[] = {0, 24, 32, 64, 1e9};
      for (int k = 0; k < 4; ++k) {
        size_t n = 0;
        const double r = recallBySize(pred, d.truth, e.threshold, edges[k], edges[k + 1], &n);
        std::printf(" | %.3f (%zu)", r, n);
      }
      const double overlap_edges[][2] = {{0, 0}, {1e-12, 0.1}, {0.1, 1.01}};
      for (const auto& oe : overlap_edges) {
        size_t n = 0;
        const double r = recallByOverlap(pred, d.truth, e.threshold, oe[0], oe[1], &n);
        std::printf(" | %.3f (%zu)", r, n);
      }
      size_t fragments = 0, merges = 0;
      fragmentsAndMerges(pred, d.truth, e.threshold, &fragments, &merges);
      std::printf(" | %.1f / %.1f | %.1f |\n", 100.0 * fragments / d.n_truth, 100.0 * merges / d.n_truth, ms);
    }
    largerFrames(d, builtin);
  }
  return 0;
}
