// libFuzzer target: the ONNX model loader (OnnxYoloDetector), then one detection on a small
// image. Seeds are the tiny models scripts/make_test_models.py writes. The image is not square,
// so the detector probes whether the model takes other input sizes (one forward at 128 x 96)
// and runs it at 64 x 32 if it does, tiles it if not.
#include <cstdint>

#include "fuzz_util.hpp"
#include "pomona/detect/onnx_yolo.hpp"
#include "pomona/error.hpp"

using namespace pomona;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  try {
    detect::OnnxYoloOptions o;
    o.model_path = fuzz::writeInput("model.onnx", data, size);
    o.input_width = o.input_height = 64;
    detect::OnnxYoloDetector detector(o);
    ColorImage im;
    im.width = 64, im.height = 32;
    im.bgr.assign(static_cast<size_t>(im.width) * im.height * 3, 120);
    detector.detect(im);
  } catch (const Error&) {
  }
  return 0;
}
