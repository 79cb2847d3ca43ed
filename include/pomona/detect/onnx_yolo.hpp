#pragma once
// Any YOLO-family ONNX model through OpenCV DNN: letterbox, forward, decode (yolo_decode.hpp),
// NMS or Soft-NMS (nms.hpp), boxes mapped back to the image.
#include <memory>
#include <string>
#include <vector>

#include "pomona/detect/detector.hpp"
#include "pomona/detect/nms.hpp"
#include "pomona/detect/tiling.hpp"
#include "pomona/detect/yolo_decode.hpp"

namespace pomona::detect {

// Largest network input side OnnxYoloOptions accepts, pixels.
constexpr int kMaxInputSide = 4096;

struct OnnxYoloOptions {
  std::string model_path;
  int input_width = 640, input_height = 640;  // network input (px); the image is letterboxed into it
  YoloLayout layout = YoloLayout::automatic;
  bool swap_rb = true;                   // the network wants RGB (Ultralytics, YOLOX-ONNX wants BGR: false)
  double input_scale = 1.0 / 255;        // pixel value multiplier
  int pad_value = 114;                   // letterbox border grey
  std::vector<std::string> class_names;  // optional; detection class_name, else "class<id>"
  NmsOptions nms;                        // within a pass and across the passes of a tiled image
  TilingOptions tiling;                  // images larger than the network's field (tiling.hpp)
  DetectOptions detect;
  bool IsValid(std::string* why) const;
};

class OnnxYoloDetector : public Detector {
 public:
  // Loads the model and runs it once on a blank image to learn and check the output shape.
  // Throws pomona::Error naming the file: missing, not ONNX, an output no layout fits, or a
  // class in options.detect.classes that the model does not have.
  explicit OnnxYoloDetector(const OnnxYoloOptions& options);
  ~OnnxYoloDetector() override;
  // Not safe to call concurrently on one detector (the OpenCV network and the input buffers are
  // reused between calls): give each thread its own.
  std::vector<Detection2D> detect(const ColorImage& image, const DepthImage* depth = nullptr,
                                  const Intrinsics* K = nullptr) const override;
  std::string name() const override { return "onnx:" + options_.model_path; }
  YoloLayout layout() const { return layout_; }
  // The passes detect() runs on an image of this size (one unless it is tiled; a grown input
  // where tiling.grow_input applies).
  std::vector<DetectionPass> passesFor(int image_w, int image_h) const;
  // Whether the network accepts input sizes other than the configured one and its output
  // follows them (dynamic height and width). Probed by one forward pass on first use (by this or
  // by passesFor / detect on an image that would be tiled), so, like detect(), not concurrently.
  bool takesAnySize() const;
  int numClasses() const { return num_classes_; }

 private:
  // Decoded candidates of one pass, in image pixels, before NMS.
  std::vector<Detection2D> candidates(const ColorImage& image, const DetectionPass& pass) const;
  struct Net;
  std::unique_ptr<Net> net_;
  OnnxYoloOptions options_;
  YoloLayout layout_ = YoloLayout::automatic;
  int num_classes_ = 0;
};

// Letterbox geometry: image pixel = (input pixel - pad) / scale.
struct Letterbox {
  double scale = 1;
  double pad_x = 0, pad_y = 0;
};
Letterbox letterboxFor(int image_w, int image_h, int input_w, int input_h);

// The model Pomona ships (data/models/applenet.onnx, docs/model_card.md): single class
// "apple", 384 x 384 input, YOLOv8 layout. Found in $POMONA_MODEL_DIR, the install's
// share/pomona/models, or the source tree. Throws pomona::Error when not found.
std::string builtinModelPath();
OnnxYoloOptions builtinModelOptions();

}  // namespace pomona::detect
