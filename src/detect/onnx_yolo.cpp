#include "pomona/detect/onnx_yolo.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <utility>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "detect/onnx_model_check.hpp"
#include "util/input_file.hpp"
#include "pomona/error.hpp"

namespace pomona::detect {

struct OnnxYoloDetector::Net {
  cv::dnn::Net net;
  // Buffers reused across detect() calls: a fresh letterbox canvas and blob per image cost page
  // faults, and cv::dnn::blobFromImage's generic conversion took ~10 ms of a ~35 ms call here.
  cv::Mat canvas;  // CV_8UC3, input_height x input_width
  cv::Mat blob;    // CV_32F, 1 x 3 x input_height x input_width
  // Whether the network takes other input sizes (tiling.hpp's grown and trimmed inputs): -1 not
  // yet probed (probed on the first image whose passes would use another size), 0 no, 1 yes.
  int takes_any_size = -1;
  std::vector<int> base_dims;  // the output shape at the configured input size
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
  // A 4096 x 4096 input already needs ~200 MB per activation layer of a YOLO; larger is a typo.
  if (input_width > kMaxInputSide || input_height > kMaxInputSide)
    return fail("input size " + std::to_string(input_width) + "x" + std::to_string(input_height) + " exceeds " +
                std::to_string(kMaxInputSide) + " px per side");
  if (!(input_scale > 0)) return fail("input_scale must be positive");
  if (pad_value < 0 || pad_value > 255) return fail("pad_value must be in 0..255");
  std::string w;
  if (!nms.IsValid(&w)) return fail("nms: " + w);
  if (!tiling.IsValid(&w)) return fail("tiling: " + w);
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

constexpr std::uintmax_t kMaxModelBytes = 1u << 30;

// Letterboxes bgr into canvas of nw x nh (allocated once per size, re-padded each call).
void letterboxInto(const cv::Mat& bgr, int nw, int nh, const OnnxYoloOptions& o, cv::Mat& canvas, Letterbox* lb) {
  *lb = letterboxFor(bgr.cols, bgr.rows, nw, nh);
  // At least one pixel each way: a 10000 x 1 strip must not round to an empty resize.
  const int w = std::clamp(static_cast<int>(std::round(bgr.cols * lb->scale)), 1, nw);
  const int h = std::clamp(static_cast<int>(std::round(bgr.rows * lb->scale)), 1, nh);
  canvas.create(nh, nw, CV_8UC3);
  canvas.setTo(cv::Scalar::all(o.pad_value));
  cv::Mat roi = canvas(cv::Rect(static_cast<int>(lb->pad_x), static_cast<int>(lb->pad_y), w, h));
  cv::resize(bgr, roi, roi.size(), 0, 0, lb->scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
}

// NCHW float blob of canvas * scale, channels reversed when swap_rb (BGR -> RGB); the same values
// as cv::dnn::blobFromImage(canvas, scale, size, 0, swap_rb, false).
void blobInto(const cv::Mat& canvas, double scale, bool swap_rb, cv::Mat& blob) {
  const int H = canvas.rows, W = canvas.cols;
  const int shape[4] = {1, 3, H, W};
  blob.create(4, shape, CV_32F);
  float* plane[3];
  for (int c = 0; c < 3; ++c) plane[c] = blob.ptr<float>() + static_cast<size_t>(c) * H * W;
  if (swap_rb) std::swap(plane[0], plane[2]);
  const float k = static_cast<float>(scale);
  for (int y = 0; y < H; ++y) {
    const std::uint8_t* p = canvas.ptr<std::uint8_t>(y);
    const size_t row = static_cast<size_t>(y) * W;
    for (int x = 0; x < W; ++x, p += 3) {
      plane[0][row + x] = p[0] * k;
      plane[1][row + x] = p[1] * k;
      plane[2][row + x] = p[2] * k;
    }
  }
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
  const std::uintmax_t size = util::requireInputFile(path, "model file");
  if (size > kMaxModelBytes) throw Error(path + ": model file is " + std::to_string(size) + " bytes, more than 1 GB");
  std::string bytes(static_cast<size_t>(size), '\0');
  std::ifstream in(path, std::ios::binary);
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size())))
    throw Error(path + ": cannot read the model file");
  detail::checkOnnxModel(bytes, path);
  try {
    net_->net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  } catch (const cv::Exception& e) {
    throw Error(path + ": not a model OpenCV DNN can load as ONNX (" + std::string(e.err) + ")");
  } catch (const std::exception& e) {  // its importer also lets std::length_error through (fuzz_onnx_model)
    throw Error(path + ": not a model OpenCV DNN can load as ONNX (" + std::string(e.what()) + ")");
  }
  if (net_->net.empty()) throw Error(path + ": not a model OpenCV DNN can load as ONNX");
  net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // One forward on a blank input: the output shape fixes the layout and the class count.
  cv::Mat blank(o.input_height, o.input_width, CV_8UC3, cv::Scalar::all(o.pad_value));
  cv::Mat out;
  try {
    blobInto(blank, o.input_scale, o.swap_rb, net_->blob);
    net_->net.setInput(net_->blob);
    out = net_->net.forward();
  } catch (const cv::Exception& e) {
    throw Error(path + ": forward pass at " + std::to_string(o.input_width) + "x" + std::to_string(o.input_height) +
                " failed (" + std::string(e.err) + "); is the input size right?");
  } catch (const std::exception& e) {
    throw Error(path + ": forward pass at " + std::to_string(o.input_width) + "x" + std::to_string(o.input_height) +
                " failed (" + std::string(e.what()) + ")");
  }
  if (out.type() != CV_32F) throw Error(path + ": output is not float32");
  try {
    const TensorView t = view(out);
    net_->base_dims = t.dims;
    layout_ = o.layout == YoloLayout::automatic ? detectLayout(t, o.input_width, o.input_height) : o.layout;
    num_classes_ = detect::numClasses(t, layout_);
    if (num_classes_ < 1) throw Error("no class scores for layout " + toString(layout_));
    decodeYolo(t, layout_, o.input_width, o.input_height, 2.0);  // validates the layout against the shape
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  for (int c : o.detect.classes)
    if (c >= num_classes_)
      throw Error(path + ": class " + std::to_string(c) + " asked for, but the model has " +
                  std::to_string(num_classes_) + " classes (0.." + std::to_string(num_classes_ - 1) + ")");
}

OnnxYoloDetector::~OnnxYoloDetector() = default;

std::vector<DetectionPass> OnnxYoloDetector::passesFor(int image_w, int image_h) const {
  const OnnxYoloOptions& o = options_;
  const int nw = o.input_width, nh = o.input_height;
  // The passes a model of any input size would get; where they differ from the configured input
  // (a grown or trimmed one), the network must be probed (one forward pass, once).
  std::vector<DetectionPass> passes = planDetectionPasses(image_w, image_h, nw, nh, o.tiling, true);
  const bool other_sizes =
      std::any_of(passes.begin(), passes.end(), [](const DetectionPass& p) { return p.input_w > 0; });
  if (other_sizes && !takesAnySize()) passes = planDetectionPasses(image_w, image_h, nw, nh, o.tiling, false);
  return passes;
}

namespace {

// The output size along the axis that counts grid cells: fcos 1 x (4+C) x GH x GW has two,
// checked by decodeYolo against the input; yolov8 1 x (4+C) x N; yolov5 / yolox 1 x N x (5+C).
size_t gridAxis(YoloLayout l) { return l == YoloLayout::yolov8 ? 2 : 1; }

}  // namespace

bool OnnxYoloDetector::takesAnySize() const {
  if (net_->takes_any_size >= 0) return net_->takes_any_size == 1;
  // One forward at a size of another aspect (the sides changed by different amounts, smaller
  // where they allow it, so the probe costs less than a pass): a model whose graph fixes its
  // grid (a Reshape to constant sizes, an exported YOLO head's anchors) either fails or gives
  // the same output, which then does not follow the input.
  const OnnxYoloOptions& o = options_;
  const int pw = o.input_width > 96 ? o.input_width - 64 : o.input_width + 64;
  const int ph = o.input_height > 64 ? o.input_height - 32 : o.input_height + 32;
  bool yes = false;
  try {
    cv::Mat blank(ph, pw, CV_8UC3, cv::Scalar::all(o.pad_value));
    cv::Mat probe_blob;
    blobInto(blank, o.input_scale, o.swap_rb, probe_blob);
    net_->net.setInput(probe_blob);
    const cv::Mat out = net_->net.forward();
    if (out.type() != CV_32F) throw Error("output is not float32");
    const TensorView t = view(out);
    if (layout_ == YoloLayout::fcos) {
      decodeYolo(t, layout_, pw, ph, 2.0);  // throws unless the grid is a stride of the probe
      yes = true;
    } else if (t.dims.size() == 3 && net_->base_dims.size() == 3) {
      // Rows (one or more anchors per cell) scale with the grid cells at strides 8, 16 and 32;
      // the other axis (box + class columns) stays.
      const size_t a = gridAxis(layout_), other = 3 - a;
      const double rows =
          double(net_->base_dims[a]) * gridCellCount(pw, ph) / gridCellCount(o.input_width, o.input_height);
      yes = t.dims[other] == net_->base_dims[other] && std::abs(t.dims[a] - rows) < 0.5;
    }
  } catch (const cv::Exception&) {
  } catch (const std::exception&) {  // pomona::Error from decodeYolo among them
  }
  net_->takes_any_size = yes ? 1 : 0;
  return yes;
}

std::vector<Detection2D> OnnxYoloDetector::candidates(const ColorImage& image, const DetectionPass& pass) const {
  const cv::Mat whole(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data()));
  const cv::Mat bgr = whole(cv::Rect(pass.x, pass.y, pass.width, pass.height));
  const int nw = pass.input_w > 0 ? pass.input_w : options_.input_width;
  const int nh = pass.input_h > 0 ? pass.input_h : options_.input_height;
  Letterbox lb;
  cv::Mat out;
  try {
    letterboxInto(bgr, nw, nh, options_, net_->canvas, &lb);
    blobInto(net_->canvas, options_.input_scale, options_.swap_rb, net_->blob);
    net_->net.setInput(net_->blob);
    out = net_->net.forward();
  } catch (const cv::Exception& e) {
    throw Error(options_.model_path + ": inference on a " + std::to_string(image.width) + "x" +
                std::to_string(image.height) + " image failed (" + std::string(e.err) + ")");
  } catch (const std::exception& e) {
    throw Error(options_.model_path + ": inference on a " + std::to_string(image.width) + "x" +
                std::to_string(image.height) + " image failed (" + std::string(e.what()) + ")");
  }
  std::vector<Detection2D> cand = decodeYolo(view(out), layout_, nw, nh, options_.detect.score_threshold);
  // A box's edge within one network pixel of the tile's inner edge counts as cut there.
  const double margin = 1.0 / lb.scale;
  std::vector<Detection2D> kept;
  kept.reserve(cand.size());
  for (Detection2D& d : cand) {
    Box& b = d.box_px;  // network pixels -> pass pixels -> image pixels, clamped to the pass
    b = {std::clamp((b.x0 - lb.pad_x) / lb.scale, 0.0, double(pass.width)) + pass.x,
         std::clamp((b.y0 - lb.pad_y) / lb.scale, 0.0, double(pass.height)) + pass.y,
         std::clamp((b.x1 - lb.pad_x) / lb.scale, 0.0, double(pass.width)) + pass.x,
         std::clamp((b.y1 - lb.pad_y) / lb.scale, 0.0, double(pass.height)) + pass.y};
    if (b.area() <= 0 || cutByTileEdge(b, pass, image.width, image.height, margin)) continue;
    kept.push_back(std::move(d));
  }
  return kept;
}

std::vector<Detection2D> OnnxYoloDetector::detect(const ColorImage& image, const DepthImage*, const Intrinsics*) const {
  if (image.empty() || image.bgr.size() != static_cast<size_t>(image.width) * image.height * 3)
    throw Error("detect: the colour image is empty or its buffer does not match " + std::to_string(image.width) + "x" +
                std::to_string(image.height));
  std::vector<Detection2D> cand;
  for (const DetectionPass& pass : passesFor(image.width, image.height)) {
    std::vector<Detection2D> c = candidates(image, pass);
    cand.insert(cand.end(), std::make_move_iterator(c.begin()), std::make_move_iterator(c.end()));
  }
  // Class filter before NMS, so other classes cannot suppress the ones kept.
  if (!options_.detect.classes.empty())
    cand.erase(std::remove_if(cand.begin(), cand.end(),
                              [&](const Detection2D& d) {
                                return std::find(options_.detect.classes.begin(), options_.detect.classes.end(),
                                                 d.class_id) == options_.detect.classes.end();
                              }),
               cand.end());
  // One NMS over every pass: the same apple seen by two tiles and the whole image is one box.
  std::vector<Detection2D> kept = nonMaximumSuppression(std::move(cand), options_.nms);
  for (Detection2D& d : kept)
    d.class_name = d.class_id < static_cast<int>(options_.class_names.size())
                       ? options_.class_names[static_cast<size_t>(d.class_id)]
                       : "class" + std::to_string(d.class_id);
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
  o.input_width = o.input_height = 384;  // the size it was trained at; any multiple of 32 works (fcos layout)
  o.layout = YoloLayout::fcos;
  o.swap_rb = true;
  o.class_names = {"apple"};
  // Soft-NMS, Gaussian (s002 eq. 2): apples in clusters overlap, and decaying a neighbour's
  // score instead of deleting it measured AP50 0.909 / F1 0.880 against 0.906 / 0.878 for hard
  // NMS at IoU 0.5 on the validation photos (MODEL_CARD.md).
  o.nms.method = NmsMethod::soft_gaussian;
  o.nms.iou_threshold = 0.5;        // used if a caller switches back to hard NMS
  o.detect.score_threshold = 0.35;  // near the best F1 on the validation photos (MODEL_CARD.md)
  o.tiling.tile_px = 640;           // its training crops: tiles of 640 image px reach the network at the trained scale
  return o;
}

}  // namespace pomona::detect
