#include "pomona/detect/yolo_decode.hpp"

#include <cmath>

#include "pomona/error.hpp"

namespace pomona::detect {

YoloLayout parseYoloLayout(const std::string& n) {
  if (n == "auto") return YoloLayout::automatic;
  if (n == "yolov5") return YoloLayout::yolov5;
  if (n == "yolov8" || n == "yolo11") return YoloLayout::yolov8;
  if (n == "yolox") return YoloLayout::yolox;
  if (n == "fcos") return YoloLayout::fcos;
  throw Error("unknown YOLO layout '" + n + "' (known: auto, yolov5, yolov8, yolo11, yolox, fcos)");
}

std::string toString(YoloLayout l) {
  switch (l) {
    case YoloLayout::automatic: return "auto";
    case YoloLayout::yolov5: return "yolov5";
    case YoloLayout::yolov8: return "yolov8";
    case YoloLayout::yolox: return "yolox";
    case YoloLayout::fcos: return "fcos";
  }
  return "?";
}

namespace {

std::string shapeString(const TensorView& t) {
  std::string s;
  for (int d : t.dims) s += (s.empty() ? "" : "x") + std::to_string(d);
  return s.empty() ? "(scalar)" : s;
}

}  // namespace

int gridCellCount(int w, int h) {
  int n = 0;
  for (int s : {8, 16, 32}) n += (w / s) * (h / s);
  return n;
}

YoloLayout detectLayout(const TensorView& t, int input_w, int input_h) {
  if (t.dims.size() == 4 && t.dims[0] == 1 && t.dims[1] >= 5 && t.dims[2] >= 1 && t.dims[3] >= 1)
    return YoloLayout::fcos;
  if (t.dims.size() != 3 || t.dims[0] != 1 || t.dims[1] < 1 || t.dims[2] < 1)
    throw Error("YOLO output shape " + shapeString(t) +
                " is not 1 x N x (5+C) (YOLOv5/YOLOX) or 1 x (4+C) x N (YOLOv8)");
  if (t.dims[1] < t.dims[2]) {
    if (t.dims[1] < 5) throw Error("YOLO output shape " + shapeString(t) + ": a YOLOv8 layout needs 4 + C >= 5 rows");
    return YoloLayout::yolov8;
  }
  if (t.dims[2] < 6)
    throw Error("YOLO output shape " + shapeString(t) + ": a YOLOv5/YOLOX layout needs 5 + C >= 6 columns");
  return t.dims[1] == gridCellCount(input_w, input_h) ? YoloLayout::yolox : YoloLayout::yolov5;
}

int numClasses(const TensorView& t, YoloLayout l) {
  if (l == YoloLayout::fcos) {
    if (t.dims.size() != 4) throw Error("fcos output shape " + shapeString(t) + " is not 1 x (4+C) x GH x GW");
    return t.dims[1] - 4;
  }
  if (t.dims.size() != 3) throw Error("YOLO output shape " + shapeString(t) + " is not 3-dimensional");
  return l == YoloLayout::yolov8 ? t.dims[1] - 4 : t.dims[2] - 5;
}

std::vector<Detection2D> decodeYolo(const TensorView& t, YoloLayout l, int input_w, int input_h, double min_score) {
  if (l == YoloLayout::automatic) l = detectLayout(t, input_w, input_h);
  const int C = numClasses(t, l);
  if (C < 1) throw Error("YOLO output shape " + shapeString(t) + " has no class columns for layout " + toString(l));
  std::vector<Detection2D> out;
  auto emit = [&](double cx, double cy, double w, double h, double score, int cls) {
    if (!(score >= min_score) || !(w > 0 && h > 0) || !std::isfinite(cx + cy + w + h)) return;
    Detection2D d;
    d.box_px = {cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2};
    d.score = score;
    d.class_id = cls;
    out.push_back(d);
  };
  if (l == YoloLayout::fcos) {
    const int GH = t.dims[2], GW = t.dims[3];
    if (input_w % GW || input_h % GH || input_w / GW != input_h / GH)
      throw Error("fcos output grid " + std::to_string(GW) + "x" + std::to_string(GH) + " is not a stride of the " +
                  std::to_string(input_w) + "x" + std::to_string(input_h) + " input");
    const double s = double(input_w) / GW;
    const size_t plane = static_cast<size_t>(GH) * GW;
    auto softplus = [](double v) { return v > 20 ? v : std::log1p(std::exp(v)); };
    for (int gy = 0; gy < GH; ++gy)
      for (int gx = 0; gx < GW; ++gx) {
        const size_t i = static_cast<size_t>(gy) * GW + gx;
        int best = 0;
        for (int c = 1; c < C; ++c)
          if (t.data[(4 + c) * plane + i] > t.data[(4 + best) * plane + i]) best = c;
        const double score = 1 / (1 + std::exp(-double(t.data[(4 + best) * plane + i])));
        if (!(score >= min_score)) continue;  // before the exponentials of the box
        const double cx = (gx + 0.5) * s, cy = (gy + 0.5) * s;
        const double l_ = softplus(t.data[i]) * s, t_ = softplus(t.data[plane + i]) * s;
        const double r_ = softplus(t.data[2 * plane + i]) * s, b_ = softplus(t.data[3 * plane + i]) * s;
        emit(cx + (r_ - l_) / 2, cy + (b_ - t_) / 2, l_ + r_, t_ + b_, score, best);
      }
    return out;
  }
  if (l == YoloLayout::yolov8) {
    const int N = t.dims[2];
    auto at = [&](int row, int n) { return double(t.data[static_cast<size_t>(row) * N + n]); };
    for (int n = 0; n < N; ++n) {
      int best = 0;
      for (int c = 1; c < C; ++c)
        if (at(4 + c, n) > at(4 + best, n)) best = c;
      emit(at(0, n), at(1, n), at(2, n), at(3, n), at(4 + best, n), best);
    }
    return out;
  }
  const int N = t.dims[1], W = t.dims[2];
  if (l == YoloLayout::yolox && N != gridCellCount(input_w, input_h))
    throw Error("YOLOX output has " + std::to_string(N) + " rows but a " + std::to_string(input_w) + "x" +
                std::to_string(input_h) + " input at strides 8/16/32 gives " +
                std::to_string(gridCellCount(input_w, input_h)));
  int row = 0;
  auto decodeRow = [&](const float* p, double cx, double cy, double w, double h) {
    int best = 0;
    for (int c = 1; c < C; ++c)
      if (p[5 + c] > p[5 + best]) best = c;
    emit(cx, cy, w, h, double(p[4]) * p[5 + best], best);
  };
  if (l == YoloLayout::yolov5) {
    for (; row < N; ++row) {
      const float* p = t.data + static_cast<size_t>(row) * W;
      decodeRow(p, p[0], p[1], p[2], p[3]);
    }
    return out;
  }
  for (int s : {8, 16, 32}) {  // YOLOX: rows run over the stride-8 grid, then 16, then 32, row-major
    const int gw = input_w / s, gh = input_h / s;
    for (int gy = 0; gy < gh; ++gy)
      for (int gx = 0; gx < gw; ++gx, ++row) {
        const float* p = t.data + static_cast<size_t>(row) * W;
        decodeRow(p, (p[0] + gx) * s, (p[1] + gy) * s, std::exp(double(p[2])) * s, std::exp(double(p[3])) * s);
      }
  }
  return out;
}

}  // namespace pomona::detect
