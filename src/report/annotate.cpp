#include "pomona/report/annotate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "pomona/error.hpp"
#include "util/format.hpp"

namespace pomona::report {

namespace {

cv::Mat wrap(const ColorImage& im) {
  return cv::Mat(im.height, im.width, CV_8UC3, const_cast<std::uint8_t*>(im.bgr.data()));
}

ColorImage fromMat(const cv::Mat& m) {
  ColorImage im;
  im.width = m.cols;
  im.height = m.rows;
  im.bgr.resize(static_cast<size_t>(m.cols) * m.rows * 3);
  cv::Mat dst(m.rows, m.cols, CV_8UC3, im.bgr.data());
  m.copyTo(dst);
  return im;
}

const cv::Scalar kLocated(60, 200, 60), kNotPlanned(0, 165, 255), kNotLocated(40, 40, 230);

// The outline of a sphere seen from the camera centre: the circle where the tangent cone
// touches it (centre c (1 - r²/d²), radius r sqrt(d² - r²) / d, in the plane normal to c),
// projected point by point, so that off-axis apples get their true elliptical outline.
std::vector<cv::Point> sphereOutline(const Intrinsics& K, const Eigen::Vector3d& c, double r) {
  const double d = c.norm();
  if (!(d > r * 1.0001) || !K.IsValid()) return {};
  const Eigen::Vector3d n = c / d;
  const Eigen::Vector3d centre = c * (1 - r * r / (d * d));
  const double rho = r * std::sqrt(d * d - r * r) / d;
  Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  std::vector<cv::Point> pts;
  constexpr int kSteps = 72;
  for (int i = 0; i < kSteps; ++i) {
    const double t = 2 * M_PI * i / kSteps;
    const Eigen::Vector3d p = centre + rho * (std::cos(t) * u + std::sin(t) * v);
    if (!(p.z() > 1e-6)) return {};
    const Eigen::Vector2d px = K.project(p);
    if (!px.allFinite() || std::abs(px.x()) > 1e6 || std::abs(px.y()) > 1e6) return {};
    pts.emplace_back(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
  }
  return pts;
}

// Text on a dark plate, so it reads on leaves and sky alike.
void label(cv::Mat& img, const std::string& text, cv::Point org, double scale, const cv::Scalar& colour) {
  int base = 0;
  const int thick = std::max(1, static_cast<int>(std::lround(scale * 2)));
  const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  org.x = std::clamp(org.x, 0, std::max(0, img.cols - sz.width - 2));
  org.y = std::clamp(org.y, sz.height + 2, std::max(sz.height + 2, img.rows - base - 2));
  cv::rectangle(img, cv::Point(org.x - 1, org.y - sz.height - 2), cv::Point(org.x + sz.width + 1, org.y + base),
                cv::Scalar(20, 20, 20), cv::FILLED);
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv::LINE_AA);
}

}  // namespace

std::array<std::uint8_t, 3> clusterColour(int cluster) {
  // Okabe–Ito's colour-blind-safe sky blue, yellow, reddish purple and blue, then white, cyan and
  // magenta (B, G, R): none is a box's green, orange or red, so outline and status never clash.
  static const std::array<std::uint8_t, 3> kPalette[] = {
      {233, 180, 86}, {66, 228, 240}, {167, 121, 204}, {178, 114, 0}, {240, 240, 240}, {255, 255, 0}, {255, 0, 255}};
  if (cluster < 0) return {150, 150, 150};
  return kPalette[static_cast<size_t>(cluster) % (sizeof kPalette / sizeof kPalette[0])];
}

ColorImage annotateFrame(const ColorImage& color, const io::FrameResult& result) {
  if (color.empty()) throw Error(result.source + ": no colour image to annotate");
  if (result.camera.width > 0 && (result.camera.width != color.width || result.camera.height != color.height))
    throw Error(result.source + ": the image is " + std::to_string(color.width) + "x" + std::to_string(color.height) +
                " but the results' camera is " + std::to_string(result.camera.width) + "x" +
                std::to_string(result.camera.height));
  cv::Mat img = wrap(color).clone();
  const double scale = std::clamp(color.height / 900.0, 0.35, 1.2);
  const int thick = std::max(1, color.height / 400);
  for (const Fruit& f : result.fruits) {
    const Box& b = f.detection.box_px;
    const bool located = f.status == FruitStatus::ok && f.center_m.has_value();
    const cv::Scalar box_colour = !located ? kNotLocated : (f.pick_rank >= 0 ? kLocated : kNotPlanned);
    const cv::Point p0(static_cast<int>(std::lround(b.x0)), static_cast<int>(std::lround(b.y0)));
    const cv::Point p1(static_cast<int>(std::lround(b.x1)), static_cast<int>(std::lround(b.y1)));
    cv::rectangle(img, p0, p1, box_colour, thick, cv::LINE_AA);
    std::string text = f.id;
    if (located) {
      const auto cc = clusterColour(f.cluster);
      const std::vector<cv::Point> outline = sphereOutline(result.camera, *f.center_m, f.radius_m);
      if (!outline.empty()) cv::polylines(img, outline, true, cv::Scalar(cc[0], cc[1], cc[2]), thick + 1, cv::LINE_AA);
      text += " " + util::fixedDecimals(2000 * f.radius_m, 0) + "mm";
      if (f.pick_rank >= 0) text += " #" + std::to_string(f.pick_rank + 1);
    } else {
      text += " " + toString(f.status);
    }
    label(img, text, cv::Point(p0.x, p0.y - 3), scale, box_colour);
  }
  // The legend, shrunk to the image's width.
  const std::string legend =
      "box: green located, orange not planned, red not located | outline: cluster | #n: pick order";
  double legend_scale = scale * 0.8;
  while (legend_scale > 0.2 && cv::getTextSize(legend, cv::FONT_HERSHEY_SIMPLEX, legend_scale,
                                               std::max(1, static_cast<int>(std::lround(legend_scale * 2))), nullptr)
                                       .width > img.cols - 8)
    legend_scale *= 0.9;
  label(img, legend, cv::Point(4, img.rows - 4), legend_scale, cv::Scalar(235, 235, 235));
  return fromMat(img);
}

std::string annotatedImageName(const std::string& input) {
  std::string s = input;
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  std::string last = s.substr(s.find_last_of('/') == std::string::npos ? 0 : s.find_last_of('/') + 1);
  for (char& ch : last)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-')) ch = '_';
  if (last.empty() || last == "." || last == "..") last = "frame";
  if (last.size() > 80) last.resize(80);
  // FNV-1a, 64 bits: stable across runs, machines and compilers (std::hash is not), and wide
  // enough that a million frames sharing a last component do not collide.
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char ch : input) h = (h ^ ch) * 1099511628211ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return last + "-" + hex + ".png";
}

}  // namespace pomona::report
