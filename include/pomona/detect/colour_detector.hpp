#pragma once
// A detector that needs no weights: red and bicolour apples by colour and shape. Pixels whose
// hue is red (or red-orange blush on yellow) with enough saturation form a mask; it is opened
// and closed, split at distance-transform peaks (touching apples), and each blob becomes a
// box when it is round enough and of a plausible size. With depth, "plausible" is the pixel
// size an apple of min..max radius has at the blob's median depth.
#include "pomona/detect/detector.hpp"

namespace pomona::detect {

struct ColourDetectorOptions {
  // HSV in OpenCV units (H 0..180, S and V 0..255).
  int red_hue_low = 12;  // hue <= this or >= red_hue_high is red (defaults: best AP50 on a sweep over AppleBBCH81)
  int red_hue_high = 165;
  int min_saturation = 60;
  int min_value = 50;
  int min_area_px = 200;                              // smallest blob kept
  double max_area_fraction = 0.25;                    // largest blob kept, of the image area
  double min_fill = 0.45;                             // blob area / box area (a disc fills 0.785)
  double max_aspect = 2.2;                            // box side ratio
  double min_radius_m = 0.025, max_radius_m = 0.055;  // with depth: plausible apple radii
  DetectOptions detect;
  bool IsValid(std::string* why) const;
};

class ColourDetector : public Detector {
 public:
  explicit ColourDetector(const ColourDetectorOptions& options = {});
  std::vector<Detection2D> detect(const ColorImage& image, const DepthImage* depth = nullptr,
                                  const Intrinsics* K = nullptr) const override;
  std::string name() const override { return "colour"; }

 private:
  ColourDetectorOptions o_;
};

}  // namespace pomona::detect
