#include "pomona/detect/onnx_yolo.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "pomona/error.hpp"

namespace pomona::detect {

struct OnnxYoloDetector::Net {
  mutable cv::dnn::Net net;  // forward() is not const in OpenCV
};

bool OnnxYoloOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (model_path.empty()) return fail("model_path is empty");
  if (input_width < 32 || input_height < 32 || input_width % 32 || input_height % 32)
    return fail("input size must be a positive multiple of 32 (got " + std::to_string(input_width) + "x" +
                std::to_string(input_height) + ")");
  if (!(input_scale > 0)) return fail("input_scale must be positive");
  if (pad_value < 0 || pad_value > 255) return fail("pad_value must be in 0..255");
  std::string w;
  if (!nms.IsValid(&w)) return fail("nms: " + w);
  if (!detect.IsValid(&w)) return fail("detect: " + w);
  return true;
}

Letterbox letterboxFor(int iw, int ih, int nw, int nh) {
  Letterbox l;
  l.scale = std::min(double(nw) / iw, double(nh) / ih);
  l.pad_x = (nw - std::round(iw * l.scale)) / 2.0;
  l.pad_y = (nh - std::round(ih * l.scale)) / 2.0;
  l.pad_x = std::floor(l.pad_x), l.pad_y = std::floor(l.pad_y);
  return l;
}

namespace {

cv::Mat letterboxImage(const cv::Mat& bgr, const OnnxYoloOptions& o, Letterbox* lb) {
  *lb = letterboxFor(bgr.cols, bgr.rows, o.input_width, o.input_height);
  const int w = static_cast<int>(std::round(bgr.cols * lb->scale)), h = static_cast<int>(std::round(bgr.rows * lb->scale));
  cv::Mat out(o.input_height, o.input_width, CV_8UC3, cv::Scalar::all(o.pad_value));
  cv::Mat resized;
  cv::resize(bgr, resized, cv::Size(w, h), 0, 0, lb->scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  resized.copyTo(out(cv::Rect(static_cast<int>(lb->pad_x), static_cast<int>(lb->pad_y), w, h)));
  return out;
}

TensorView view(const cv::Mat& m) {
  TensorView t;
  for (int i = 0; i < m.dims; ++i) t.dims.push_back(m.size[i]);
  t.data = m.ptr<float>();
  return t;
}

}  // namespace

OnnxYoloDetector::OnnxYoloDetector(const OnnxYoloOptions& o) : net_(std::make_unique<Net>()), options_(o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("ONNX detector options: " + why);
  const std::string& path = o.model_path;
  if (!std::filesystem::is_regular_file(path)) throw Error(path + ": model file not found");
  try {
    net_->net = cv::dnn::readNetFromONNX(path);
  } catch (const cv::Exception& e) {
    throw Error(path + ": not a model OpenCV DNN can load as ONNX (" + std::string(e.err) + ")");
  }
  if (net_->net.empty()) throw Error(path + ": not a model OpenCV DNN can load as ONNX");
  net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // One forward on a blank input: the output shape fixes the layout and the class count.
  cv::Mat blank(o.input_height, o.input_width, CV_8UC3, cv::Scalar::all(o.pad_value));
  cv::Mat out;
  try {
    net_->net.setInput(cv::dnn::blobFromImage(blank, o.input_scale, blank.size(), cv::Scalar(), o.swap_rb, false));
    out = net_->net.forward();
  } catch (const cv::Exception& e) {
    throw Error(path + ": forward pass at " + std::to_string(o.input_width) + "x" + std::to_string(o.input_height) +
                " failed (" + std::string(e.err) + "); is the input size right?");
  }
  if (out.type() != CV_32F) throw Error(path + ": output is not float32");
  try {
    const TensorView t = view(out);
    layout_ = o.layout == YoloLayout::automatic ? detectLayout(t, o.input_width, o.input_height) : o.layout;
    num_classes_ = detect::numClasses(t, layout_);
    if (num_classes_ < 1) throw Error("no class scores for layout " + toString(layout_));
    decodeYolo(t, layout_, o.input_width, o.input_height, 2.0);  // validates the layout against the shape
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  for (int c : o.detect.classes)
    if (c >= num_classes_)
      throw Error(path + ": class " + std::to_string(c) + " asked for, but the model has " + std::to_string(num_classes_) +
                  " classes (0.." + std::to_string(num_classes_ - 1) + ")");
}

OnnxYoloDetector::~OnnxYoloDetector() = default;

std::vector<Detection2D> OnnxYoloDetector::detect(const ColorImage& image, const DepthImage*, const Intrinsics*) const {
  if (image.empty() || image.bgr.size() != static_cast<size_t>(image.width) * image.height * 3)
    throw Error("detect: the colour image is empty or its buffer does not match " + std::to_string(image.width) + "x" +
                std::to_string(image.height));
  const cv::Mat bgr(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data()));
  Letterbox lb;
  const cv::Mat input = letterboxImage(bgr, options_, &lb);
  net_->net.setInput(cv::dnn::blobFromImage(input, options_.input_scale, input.size(), cv::Scalar(), options_.swap_rb, false));
  const cv::Mat out = net_->net.forward();
  std::vector<Detection2D> cand =
      decodeYolo(view(out), layout_, options_.input_width, options_.input_height, options_.detect.score_threshold);
  // Class filter before NMS, so other classes cannot suppress the ones kept.
  if (!options_.detect.classes.empty())
    cand.erase(std::remove_if(cand.begin(), cand.end(),
                              [&](const Detection2D& d) {
                                return std::find(options_.detect.classes.begin(), options_.detect.classes.end(),
                                                 d.class_id) == options_.detect.classes.end();
                              }),
               cand.end());
  std::vector<Detection2D> kept = nonMaximumSuppression(std::move(cand), options_.nms);
  for (Detection2D& d : kept) {
    Box& b = d.box_px;
    b = {(b.x0 - lb.pad_x) / lb.scale, (b.y0 - lb.pad_y) / lb.scale, (b.x1 - lb.pad_x) / lb.scale,
         (b.y1 - lb.pad_y) / lb.scale};
    b = {std::clamp(b.x0, 0.0, double(image.width)), std::clamp(b.y0, 0.0, double(image.height)),
         std::clamp(b.x1, 0.0, double(image.width)), std::clamp(b.y1, 0.0, double(image.height))};
    d.class_name = d.class_id < static_cast<int>(options_.class_names.size()) ? options_.class_names[static_cast<size_t>(d.class_id)]
                                                                           : "class" + std::to_string(d.class_id);
  }
  kept.erase(std::remove_if(kept.begin(), kept.end(), [](const Detection2D& d) { return d.box_px.area() <= 0; }), kept.end());
  return applyDetectOptions(std::move(kept), options_.detect);
}

std::string builtinModelPath() {
  namespace fs = std::filesystem;
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("POMONA_MODEL_DIR")) dirs.emplace_back(env);
  dirs.emplace_back(POMONA_INSTALL_MODEL_DIR);
  dirs.emplace_back(POMONA_SOURCE_MODEL_DIR);
  std::string tried;
  for (const auto& d : dirs) {
    const fs::path p = d / "applenet.onnx";
    if (fs::is_regular_file(p)) return p.string();
    tried += (tried.empty() ? "" : ", ") + p.string();
  }
  throw Error("built-in model applenet.onnx not found (looked in " + tried + "; set POMONA_MODEL_DIR)");
}

OnnxYoloOptions builtinModelOptions() {
  OnnxYoloOptions o;
  o.model_path = builtinModelPath();
  o.input_width = o.input_height = 384;
  o.layout = YoloLayout::yolov8;
  o.swap_rb = true;
  o.class_names = {"apple"};
  o.nms.iou_threshold = 0.5;
  o.detect.score_threshold = 0.35;  // near the best F1 on the validation photos (MODEL_CARD.md)
  return o;
}

}  // namespace pomona::detect
