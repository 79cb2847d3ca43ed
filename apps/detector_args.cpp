#include "detector_args.hpp"

namespace pomona::app {

void addDetectorOptions(CLI::App* cmd, DetectorArgs& a) {
  cmd->add_option("--detector", a.kind, "builtin (the shipped model), colour (no weights) or onnx (--model)")
      ->check(CLI::IsMember({"builtin", "colour", "onnx"}))
      ->capture_default_str();
  cmd->add_option("--model", a.model, "YOLO ONNX model for --detector onnx (YOLOv5/v8/11/YOLOX exports)");
  cmd->add_option("--layout", a.layout, "Output layout: auto, yolov5, yolov8, yolo11, yolox")->capture_default_str();
  cmd->add_option("--input-size", a.input_size,
                  "Network input side, pixels, a multiple of 32 (default: the built-in model's own 384, onnx 640)");
  cmd->add_option("--tiling", a.tiling,
                  "Images larger than the network's field: off, auto (when the whole image would shrink the apples "
                  "well below the trained scale: one pass with the input grown to that scale if the model takes any "
                  "size, as the built-in one does, else tiles) or on (always tiles)")
      ->check(CLI::IsMember({"off", "auto", "on"}))
      ->capture_default_str();
  cmd->add_option("--tile-size", a.tile_size,
                  "Tile side in image pixels (default: the built-in model's 640 training crops, onnx its input side)");
  cmd->add_option("--nms", a.nms, "hard, soft-linear or soft-gaussian (default: builtin soft-gaussian, onnx hard)");
  cmd->add_option("--iou", a.iou, "NMS IoU threshold")->capture_default_str();
  cmd->add_option("--score", a.score, "Score threshold (default: the detector's own)");
  cmd->add_option("--classes", a.classes, "Class ids to keep (e.g. 47 = COCO apple); default all");
  cmd->add_option("--max-detections", a.max_detections, "Most detections per image")->capture_default_str();
}

}  // namespace pomona::app
