#pragma once
// Decoders for the output tensors of YOLO-family ONNX exports. Pure functions on a float
// tensor; boxes come out in network-input pixels, before NMS.
//   yolov5:  1 x N x (5 + C)   rows cx, cy, w, h, objectness, class scores (score = obj * cls)
//   yolov8:  1 x (4 + C) x N   columns cx, cy, w, h, class scores (also YOLO11)
//   yolox:   1 x N x (5 + C)   raw grid outputs over strides 8, 16, 32 (decode_in_inference off):
//            cx = (tx + gx) * s, cy = (ty + gy) * s, w = exp(tw) * s, h = exp(th) * s,
//            objectness and class scores already sigmoid-ed
//   fcos:    1 x (4 + C) x GH x GW  one anchor-free grid at stride s = input / G (Pomona's built-in
//            model, exported without in-graph decoding so that any input size works): raw
//            distances l t r b to the box sides, in strides after softplus, from the cell centre
//            ((gx + 0.5) s, (gy + 0.5) s); class logits (score = sigmoid)
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::detect {

enum class YoloLayout { automatic, yolov5, yolov8, yolox, fcos };
YoloLayout parseYoloLayout(const std::string& name);  // "auto", "yolov5", "yolov8", "yolox", "fcos"
std::string toString(YoloLayout l);

struct TensorView {
  std::vector<int> dims;
  const float* data = nullptr;
};

// From the shape: 4-D 1 x (4+C) x GH x GW is fcos; 1 x A x B with A < B is yolov8; otherwise
// yolov5, unless N equals the anchor-free grid count of input_w x input_h at strides 8/16/32
// (then yolox). Throws pomona::Error naming the shape when it fits no layout.
YoloLayout detectLayout(const TensorView& t, int input_w, int input_h);
// Grid cells of an input_w x input_h input at strides 8, 16 and 32 (YOLOX's rows; YOLOv5's and
// v8's rows are this times the anchors per cell).
int gridCellCount(int input_w, int input_h);
int numClasses(const TensorView& t, YoloLayout layout);

// Every candidate with score >= min_score (best class per candidate). class_id indexes the
// model's classes.
std::vector<Detection2D> decodeYolo(const TensorView& t, YoloLayout layout, int input_w, int input_h, double min_score);

}  // namespace pomona::detect
