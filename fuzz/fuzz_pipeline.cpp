// libFuzzer target: random frames and detections through lift, fit, cluster, map and plan.
// The bytes choose a small frame (size, intrinsics, depth per pixel, colour) and up to 16
// boxes, absurd ones included (negative, huge, inverted, outside the image). Every fruit must
// come back with a status; a planned one with finite numbers. The frame is localized twice: as
// by default (the real-frame defences on) with the opt-in spheroid refinement appended (every
// default stage runs before it), and with withoutRealFrameDefences (localize.hpp).
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/error.hpp"
#include "pomona/harvest.hpp"
#include "pomona/localize.hpp"

using namespace pomona;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  Intrinsics K;
  K.width = in.ConsumeIntegralInRange(8, 96);
  K.height = in.ConsumeIntegralInRange(8, 72);
  K.fx = K.fy = in.ConsumeFloatingPointInRange(20.0, 400.0);
  K.cx = K.width / 2.0 + in.ConsumeFloatingPointInRange(-4.0, 4.0);
  K.cy = K.height / 2.0 + in.ConsumeFloatingPointInRange(-4.0, 4.0);
  DepthImage depth;
  depth.width = K.width, depth.height = K.height, depth.scale_m = 0.001;
  ColorImage color;
  color.width = K.width, color.height = K.height;
  const int n_boxes = in.ConsumeIntegralInRange(0, 16);
  std::vector<Detection2D> dets;
  for (int i = 0; i < n_boxes; ++i) {
    Detection2D d;
    const int mode = in.ConsumeIntegralInRange(0, 3);
    if (mode == 3) {  // any finite doubles (a detections JSON may hold 1e300)
      d.box_px = {in.ConsumeFloatingPoint<double>(), in.ConsumeFloatingPoint<double>(),
                  in.ConsumeFloatingPoint<double>(), in.ConsumeFloatingPoint<double>()};
    } else {
      const double scale = mode == 0 ? 1e6 : 1.0;  // sometimes far outside the image
      d.box_px = {in.ConsumeFloatingPointInRange(-1.0, 1.0) * scale * K.width,
                  in.ConsumeFloatingPointInRange(-1.0, 1.0) * scale * K.height,
                  in.ConsumeFloatingPointInRange(-1.0, 2.0) * K.width,
                  in.ConsumeFloatingPointInRange(-1.0, 2.0) * K.height};
    }
    d.score = in.ConsumeProbability<double>();
    d.id = "f" + std::to_string(i);
    dets.push_back(d);
  }
  // Depth: a smooth background with spheres pressed in (so fits happen), then raw bytes.
  depth.raw.resize(static_cast<size_t>(K.width) * K.height);
  color.bgr.resize(depth.raw.size() * 3);
  const std::uint16_t base = in.ConsumeIntegralInRange<std::uint16_t>(0, 3000);
  for (size_t i = 0; i < depth.raw.size(); ++i) {
    const std::uint8_t b = in.ConsumeIntegral<std::uint8_t>();
    depth.raw[i] = b == 0 ? 0 : static_cast<std::uint16_t>(base + (b & 0x3f));
    color.bgr[3 * i] = b, color.bgr[3 * i + 1] = static_cast<std::uint8_t>(b * 7), color.bgr[3 * i + 2] = 200;
  }
  try {
    const OrganizedCloud cloud = cloud::cloudFromDepth(depth, color, K);
    LocalizeOptions with_shape;
    with_shape.shape.enabled = true;
    std::vector<Fruit> fruits = localizeFruits(cloud, K, dets, with_shape);
    if (fruits.size() != dets.size()) __builtin_trap();
    planHarvest(cloud, K, fruits);
    // The same frame without the real-frame defences (the plain fit: no outline term, seeds,
    // band search).
    const std::vector<Fruit> plain = localizeFruits(cloud, K, dets, withoutRealFrameDefences(LocalizeOptions{}));
    if (plain.size() != dets.size()) __builtin_trap();
    for (const std::vector<Fruit>* set : {static_cast<const std::vector<Fruit>*>(&fruits), &plain})
      for (const auto& f : *set) {
        if (toString(f.status) == "?") __builtin_trap();  // a status the library can name
        if (f.center_m && (!f.center_m->allFinite() || !std::isfinite(f.radius_m))) __builtin_trap();
        if (!(f.polar_ratio > 0 && std::isfinite(f.polar_ratio_sigma) && f.polar_axis.allFinite())) __builtin_trap();
      }
  } catch (const Error&) {
  }
  return 0;
}
