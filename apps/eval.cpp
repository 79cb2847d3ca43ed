// pomona eval detect: precision, recall, F1 and AP50 of a detector against YOLO labels.
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <set>

#include "commands.hpp"
#include "pomona/io/frame_input.hpp"
#include "detector_args.hpp"
#include "pomona/detect/metrics.hpp"
#include "pomona/io/yolo_labels.hpp"
#include "pomona/error.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::app {

namespace {}  // namespace

void addEval(CLI::App& app, Runner& run) {
  CLI::App* eval = app.add_subcommand("eval", "Evaluate a stage against labelled data");
  eval->require_subcommand(1);
  struct Args {
    std::string images, labels, split;
    double iou = 0.5;
    DetectorArgs det;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = eval->add_subcommand("detect", "Precision, recall, F1 and AP50 against YOLO-format labels");
  cmd->add_option("--images", a->images, "Directory of images")->required();
  cmd->add_option("--labels", a->labels, "Directory of YOLO label files NAME.txt (class cx cy w h, normalised)")
      ->required();
  cmd->add_option("--split", a->split, "Training record (applenet.train.json): evaluate its validation photos only");
  cmd->add_option("--match-iou", a->iou, "IoU that makes a detection a true positive")->capture_default_str();
  addDetectorOptions(cmd, a->det);
  cmd->callback([a, &run] {
    run = [a] {
      if (!(a->iou > 0 && a->iou <= 1))
        throw Error("--match-iou must be in (0, 1] (got " + std::to_string(a->iou) + ")");
      if (!io::isInputDirectory(a->images)) throw Error(a->images + ": not a directory");
      if (!io::isInputDirectory(a->labels)) throw Error(a->labels + ": not a directory");
      // AP needs the whole ranked list: run at a near-zero threshold, and report P/R/F1 at
      // the detector's operating threshold.
      DetectorArgs low = a->det;
      low.score = 0.001;
      const auto detector = makeDetectorFromFlags(low);
      const double operating = a->det.score >= 0 ? a->det.score : defaultScoreThreshold(a->det);
      std::set<std::string> photos;
      if (!a->split.empty()) photos = io::readValidationPhotos(a->split);
      std::vector<std::vector<Detection2D>> pred;
      std::vector<std::vector<Box>> truth;
      double ms = 0;
      namespace fs = std::filesystem;
      for (const auto& f : io::listImageFiles(a->images)) {
        const std::string stem = fs::path(f).stem().string();
        if (!photos.empty() && !photos.count(stem.substr(0, stem.rfind('_')))) continue;
        const ColorImage im = io::readColorImage(f, inputLimits());
        truth.push_back(io::readYoloLabels((fs::path(a->labels) / (stem + ".txt")).string(), im.width, im.height));
        const auto t0 = std::chrono::steady_clock::now();
        pred.push_back(detector->detect(im));
        ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      }
      if (pred.empty())
        throw Error(a->images + ": no images to evaluate" +
                    (photos.empty() ? "" : " in the split's validation photos"));
      const detect::DetectionMetrics m = detect::evaluateDetections(pred, truth, operating, a->iou);
      std::cout << std::fixed << std::setprecision(3) << detector->name() << " on " << m.n_images << " images, "
                << m.n_truth << " labelled apples\n"
                << "  AP50 " << m.ap50 << "\n  at score >= " << operating << ": precision " << m.precision
                << ", recall " << m.recall << ", F1 " << m.f1 << " (" << m.true_positives << " TP, "
                << m.n_detections - m.true_positives << " FP, " << m.n_truth - m.true_positives << " FN)\n"
                << std::setprecision(1) << "  " << ms / m.n_images << " ms per image\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
