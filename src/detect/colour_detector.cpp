#include "pomona/detect/colour_detector.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "pomona/error.hpp"

namespace pomona::detect {

bool ColourDetectorOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (red_hue_low < 0 || red_hue_low > 180 || red_hue_high < 0 || red_hue_high > 180 || red_hue_low >= red_hue_high)
    return fail("hue limits must satisfy 0 <= red_hue_low < red_hue_high <= 180");
  if (min_saturation < 0 || min_saturation > 255 || min_value < 0 || min_value > 255)
    return fail("min_saturation and min_value must be in 0..255");
  if (min_area_px < 1) return fail("min_area_px must be >= 1");
  if (!(max_area_fraction > 0 && max_area_fraction <= 1)) return fail("max_area_fraction must be in (0, 1]");
  if (!(min_fill > 0 && min_fill < 1) || !(max_aspect >= 1)) return fail("min_fill in (0, 1), max_aspect >= 1");
  if (!(min_radius_m > 0 && max_radius_m > min_radius_m)) return fail("radius bounds must satisfy 0 < min < max");
  std::string w;
  if (!detect.IsValid(&w)) return fail("detect: " + w);
  return true;
}

ColourDetector::ColourDetector(const ColourDetectorOptions& o) : o_(o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("colour detector options: " + why);
}

std::vector<Detection2D> ColourDetector::detect(const ColorImage& image, const DepthImage* depth,
                                                const Intrinsics* K) const {
  if (image.empty() || image.bgr.size() != static_cast<size_t>(image.width) * image.height * 3)
    throw Error("detect: the colour image is empty or its buffer does not match its size");
  if (depth && !depth->empty() && (depth->width != image.width || depth->height != image.height))
    throw Error("detect: depth is " + std::to_string(depth->width) + "x" + std::to_string(depth->height) +
                " but the colour image is " + std::to_string(image.width) + "x" + std::to_string(image.height));
  const bool use_depth = depth && !depth->empty() && K && K->fx > 0;
  const cv::Mat bgr(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data()));
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  // Red wraps around hue 0: two ranges. Bicolour apples show red-orange blush on yellow,
  // which the low range's upper end (red_hue_low) takes in.
  cv::Mat lo, hi, mask;
  cv::inRange(hsv, cv::Scalar(0, o_.min_saturation, o_.min_value), cv::Scalar(o_.red_hue_low, 255, 255), lo);
  cv::inRange(hsv, cv::Scalar(o_.red_hue_high, o_.min_saturation, o_.min_value), cv::Scalar(180, 255, 255), hi);
  mask = lo | hi;
  const int k = std::max(3, (std::min(image.width, image.height) / 160) | 1);
  const cv::Mat se = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k));
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, se);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, se);

  // Each blob is one apple, or several touching ones: the blob's core (pixels at least half
  // its largest inscribed radius from the edge) splits at the necks between apples; each
  // core piece grown back by that distance is one apple's box.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<Detection2D> out;
  const double max_area = o_.max_area_fraction * image.width * image.height;
  for (int label = 1; label < n; ++label) {
    const int area = stats.at<int>(label, cv::CC_STAT_AREA);
    if (area < o_.min_area_px || area > max_area) continue;
    const cv::Rect r(stats.at<int>(label, cv::CC_STAT_LEFT), stats.at<int>(label, cv::CC_STAT_TOP),
                     stats.at<int>(label, cv::CC_STAT_WIDTH), stats.at<int>(label, cv::CC_STAT_HEIGHT));
    cv::Mat blob = labels(r) == label;
    cv::Mat padded;
    cv::copyMakeBorder(blob, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
    cv::Mat dist;
    cv::distanceTransform(padded, dist, cv::DIST_L2, 3);
    double max_d = 0;
    cv::minMaxLoc(dist, nullptr, &max_d);
    const double t = 0.5 * max_d;
    cv::Mat core = dist >= t, core_labels, core_stats, core_c;
    const int n_core = cv::connectedComponentsWithStats(core, core_labels, core_stats, core_c, 8, CV_32S);
    for (int c = 1; c < n_core; ++c) {
      // Core piece box (padded coordinates) grown by t, back in image coordinates.
      const double x0 = r.x - 1 + core_stats.at<int>(c, cv::CC_STAT_LEFT) - t;
      const double y0 = r.y - 1 + core_stats.at<int>(c, cv::CC_STAT_TOP) - t;
      const double x1 = x0 + core_stats.at<int>(c, cv::CC_STAT_WIDTH) + 2 * t;
      const double y1 = y0 + core_stats.at<int>(c, cv::CC_STAT_HEIGHT) + 2 * t;
      Box b{std::max(0.0, x0), std::max(0.0, y0), std::min(double(image.width), x1),
            std::min(double(image.height), y1)};
      if (b.area() < o_.min_area_px) continue;
      // Fill: blob pixels inside the box, over its area (a disc fills 0.785).
      const cv::Rect br(static_cast<int>(b.x0), static_cast<int>(b.y0),
                        std::max(1, static_cast<int>(b.x1) - static_cast<int>(b.x0)),
                        std::max(1, static_cast<int>(b.y1) - static_cast<int>(b.y0)));
      const double fill = cv::countNonZero(mask(br & cv::Rect(0, 0, image.width, image.height))) / double(br.area());
      const double aspect = std::max(b.width(), b.height()) / std::max(1.0, std::min(b.width(), b.height()));
      if (fill < o_.min_fill || aspect > o_.max_aspect) continue;
      if (use_depth) {  // the box must fit an apple at the blob's median depth
        std::vector<double> zs;
        for (int y = br.y; y < std::min(image.height, br.y + br.height); ++y)
          for (int x = br.x; x < std::min(image.width, br.x + br.width); ++x)
            if (mask.at<std::uint8_t>(y, x) && depth->at(x, y) > 0) zs.push_back(depth->metres(x, y));
        if (zs.size() >= 5) {
          std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
          const double z = zs[zs.size() / 2], r_px = 0.5 * std::max(b.width(), b.height());
          // A visible part may be smaller than the whole apple (leaves), never much larger.
          if (r_px > 1.3 * K->fx * o_.max_radius_m / z || r_px < 0.25 * K->fx * o_.min_radius_m / z) continue;
        }
      }
      const cv::Scalar mean_hsv = cv::mean(hsv(br & cv::Rect(0, 0, image.width, image.height)),
                                           mask(br & cv::Rect(0, 0, image.width, image.height)));
      Detection2D d;
      d.box_px = b;
      // Confidence from roundness and saturation: a full saturated disc scores ~0.9.
      d.score = std::clamp(0.5 * std::min(1.0, fill / 0.785) + 0.5 * mean_hsv[1] / 255.0, 0.0, 1.0);
      d.class_id = 0;
      d.class_name = "apple";
      out.push_back(d);
    }
  }
  return applyDetectOptions(std::move(out), o_.detect);
}

}  // namespace pomona::detect
