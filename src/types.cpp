#include "pomona/types.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "pomona/error.hpp"
#include "pomona/lens_distortion.hpp"

namespace pomona {

bool Intrinsics::hasDistortion() const {
  return std::any_of(distortion.begin(), distortion.end(), [](double k) { return k != 0.0; });
}

bool Intrinsics::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (width <= 0 || height <= 0)
    return fail("width and height must be positive (got " + std::to_string(width) + "x" + std::to_string(height) + ")");
  if (!(std::isfinite(fx) && fx > 0)) return fail("fx must be positive and finite (got " + std::to_string(fx) + ")");
  if (!(std::isfinite(fy) && fy > 0)) return fail("fy must be positive and finite (got " + std::to_string(fy) + ")");
  if (!std::isfinite(cx) || !std::isfinite(cy)) return fail("cx and cy must be finite");
  for (double k : distortion)
    if (!std::isfinite(k)) return fail("distortion coefficients must be finite");
  if (hasDistortion()) {
    // The radial model r_d = r (1 + k1 r^2 + k2 r^4 + k3 r^6) must keep increasing until it
    // reaches the image corners: where it turns back, two directions map to one pixel and the
    // inversion in ray() finds the wrong one (every point is then misplaced, silently).
    double rd_max = 0;
    for (double u : {0.0, double(width)})
      for (double v : {0.0, double(height)}) rd_max = std::max(rd_max, std::hypot((u - cx) / fx, (v - cy) / fy));
    const double k1 = distortion[0], k2 = distortion[1], k3 = distortion[4];
    for (double r = 0;; r += 1e-3) {
      const double r2 = r * r;
      if (r * (1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2) >= rd_max) break;
      if (1 + 3 * k1 * r2 + 5 * k2 * r2 * r2 + 7 * k3 * r2 * r2 * r2 <= 0 || r > 20)
        return fail("distortion (k1 " + std::to_string(k1) + ", k2 " + std::to_string(k2) + ", k3 " +
                    std::to_string(k3) +
                    ") folds the image: the radial mapping stops increasing at normalised radius " + std::to_string(r) +
                    ", inside the image corners (" + std::to_string(rd_max) +
                    "); check the coefficients and their order (k1 k2 p1 p2 k3)");
    }
  }
  return true;
}

namespace {
Eigen::Vector2d distort(const std::array<double, 5>& d, const Eigen::Vector2d& n) {
  Eigen::Vector2d out;
  distortNormalized(d, n.x(), n.y(), &out.x(), &out.y());
  return out;
}
}  // namespace

Eigen::Vector2d Intrinsics::project(const Eigen::Vector3d& p) const {
  Eigen::Vector2d n(p.x() / p.z(), p.y() / p.z());
  if (hasDistortion()) n = distort(distortion, n);
  return {fx * n.x() + cx, fy * n.y() + cy};
}

Eigen::Vector3d Intrinsics::ray(const Eigen::Vector2d& px) const {
  const Eigen::Vector2d distorted((px.x() - cx) / fx, (px.y() - cy) / fy);
  Eigen::Vector2d n = distorted;
  if (hasDistortion()) {
    // Fixed-point inversion, as cv::undistortPoints does; converges for moderate lens distortion.
    for (int it = 0; it < 20; ++it) n -= distort(distortion, n) - distorted;
  }
  return {n.x(), n.y(), 1.0};
}

Eigen::Vector3d Intrinsics::unproject(const Eigen::Vector2d& px, double z) const { return ray(px) * z; }

namespace {
constexpr std::pair<FruitStatus, const char*> kFruitStatusNames[] = {
    {FruitStatus::ok, "ok"},
    {FruitStatus::not_fitted, "not_fitted"},
    {FruitStatus::invalid_box, "invalid_box"},
    {FruitStatus::out_of_image, "out_of_image"},
    {FruitStatus::no_valid_depth, "no_valid_depth"},
    {FruitStatus::too_few_points, "too_few_points"},
    {FruitStatus::degenerate, "degenerate"},
    {FruitStatus::inconsistent, "inconsistent"},
    {FruitStatus::not_converged, "not_converged"},
    {FruitStatus::radius_out_of_bounds, "radius_out_of_bounds"},
};
}  // namespace

std::string toString(FruitStatus s) {
  for (const auto& [status, name] : kFruitStatusNames)
    if (status == s) return name;
  return "?";
}

FruitStatus parseFruitStatus(const std::string& n) {
  std::string known;
  for (const auto& [status, name] : kFruitStatusNames) {
    if (n == name) return status;
    known += (known.empty() ? "" : ", ") + std::string(name);
  }
  throw Error("unknown fruit status '" + n + "' (known: " + known + ")");
}

double intersectionArea(const Box& a, const Box& b) {
  const double ix = std::min(a.x1, b.x1) - std::max(a.x0, b.x0);
  const double iy = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
  return ix > 0 && iy > 0 ? ix * iy : 0.0;
}

double iou(const Box& a, const Box& b) {
  const double inter = intersectionArea(a, b);
  if (inter <= 0) return 0.0;
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

size_t OrganizedCloud::countValid() const {
  size_t n = 0;
  for (size_t i = 0; i < xyz.size(); ++i) n += valid(i) ? 1 : 0;
  return n;
}

}  // namespace pomona
