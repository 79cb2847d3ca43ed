#include "pomona/cloud/organized_cloud.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "pomona/error.hpp"

namespace pomona::cloud {

OrganizedCloud cloudFromDepth(const DepthImage& depth, const ColorImage& color, const Intrinsics& K) {
  std::string why;
  if (!K.IsValid(&why)) throw Error("cloudFromDepth: intrinsics: " + why);
  if (depth.width != K.width || depth.height != K.height)
    throw Error("cloudFromDepth: depth is " + std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                " but intrinsics are " + std::to_string(K.width) + "x" + std::to_string(K.height));
  if (color.width != depth.width || color.height != depth.height)
    throw Error("cloudFromDepth: colour is " + std::to_string(color.width) + "x" + std::to_string(color.height) +
                " but depth is " + std::to_string(depth.width) + "x" + std::to_string(depth.height));
  if (!(depth.scale_m > 0)) throw Error("cloudFromDepth: depth scale must be positive");
  const size_t pixels = static_cast<size_t>(depth.width) * static_cast<size_t>(depth.height);
  if (depth.raw.size() != pixels || color.bgr.size() != 3 * pixels)
    throw Error("cloudFromDepth: the images hold " + std::to_string(depth.raw.size()) + " depth values and " +
                std::to_string(color.bgr.size()) + " colour bytes; a " + std::to_string(depth.width) + "x" +
                std::to_string(depth.height) + " frame needs " + std::to_string(pixels) + " and " +
                std::to_string(3 * pixels));
  OrganizedCloud c;
  c.width = depth.width;
  c.height = depth.height;
  c.xyz.resize(pixels);
  c.bgr.resize(pixels);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const bool distorted = K.hasDistortion();
  // Each column's and row's ray factor once, not two divisions per pixel (most of the loop's
  // cost): the same float values the per-pixel expression gave.
  std::vector<float> fx(static_cast<size_t>(c.width)), fy(static_cast<size_t>(c.height));
  for (int x = 0; x < c.width; ++x) fx[static_cast<size_t>(x)] = static_cast<float>((x - K.cx) / K.fx);
  for (int y = 0; y < c.height; ++y) fy[static_cast<size_t>(y)] = static_cast<float>((y - K.cy) / K.fy);
  for (int y = 0; y < c.height; ++y) {
    const size_t row = c.index(0, y);
    const std::uint8_t* p = color.at(0, y);
    const std::uint16_t* d = &depth.raw[row];
    for (int x = 0; x < c.width; ++x, p += 3) {
      const size_t i = row + static_cast<size_t>(x);
      c.bgr[i] = {p[0], p[1], p[2]};
      const std::uint16_t raw = d[x];
      if (raw == 0) {
        c.xyz[i] = Eigen::Vector3f(nan, nan, nan);
        continue;
      }
      // Computed in float exactly this way so depthFromCloud can invert it bit-exactly.
      const float z = static_cast<float>(raw * depth.scale_m);
      if (distorted) {
        c.xyz[i] = K.unproject({x, y}, z).cast<float>();
      } else {
        c.xyz[i] = Eigen::Vector3f(fx[static_cast<size_t>(x)] * z, fy[static_cast<size_t>(y)] * z, z);
      }
    }
  }
  return c;
}

ColorImage colorFromCloud(const OrganizedCloud& cloud) {
  ColorImage img;
  img.width = cloud.width;
  img.height = cloud.height;
  img.bgr.resize(cloud.bgr.size() * 3);
  for (size_t i = 0; i < cloud.bgr.size(); ++i)
    for (int k = 0; k < 3; ++k) img.bgr[3 * i + k] = cloud.bgr[i][k];
  return img;
}

DepthImage depthFromCloud(const OrganizedCloud& cloud, double scale_m) {
  if (!(scale_m > 0)) throw Error("depthFromCloud: scale must be positive");
  DepthImage d;
  d.width = cloud.width;
  d.height = cloud.height;
  d.scale_m = scale_m;
  d.raw.assign(cloud.xyz.size(), 0);
  for (size_t i = 0; i < cloud.xyz.size(); ++i) {
    if (!cloud.valid(i)) continue;
    const double v = std::round(cloud.xyz[i].z() / scale_m);
    d.raw[i] = (v >= 1 && v <= 65535) ? static_cast<std::uint16_t>(v) : 0;
  }
  return d;
}

bool IntrinsicsRecoveryOptions::IsValid(std::string* why) const {
  if (min_points < 3) {
    if (why) *why = "min_points must be at least 3";
    return false;
  }
  if (!(max_rms_px > 0)) {
    if (why) *why = "max_rms_px must be positive";
    return false;
  }
  return true;
}

namespace {
// Fits value = a * t + b by least squares; returns false when t has no spread.
bool fitLine(double n, double st, double sv, double stt, double stv, double* a, double* b) {
  const double det = n * stt - st * st;
  if (!(std::abs(det) > 1e-12 * n * n)) return false;
  *a = (n * stv - st * sv) / det;
  *b = (sv - *a * st) / n;
  return true;
}
}  // namespace

IntrinsicsRecovery recoverIntrinsics(const OrganizedCloud& cloud, const IntrinsicsRecoveryOptions& options) {
  IntrinsicsRecovery r;
  std::string why;
  if (!options.IsValid(&why)) {
    r.reason = "options: " + why;
    return r;
  }
  if (cloud.height <= 1) {
    r.reason = "cloud is not organized (height " + std::to_string(cloud.height) + ")";
    return r;
  }
  // Accumulate sums for u = fx * (x/z) + cx and v = fy * (y/z) + cy.
  double n = 0, su = 0, sa = 0, saa = 0, sau = 0, sv = 0, sb = 0, sbb = 0, sbv = 0;
  for (int y = 0; y < cloud.height; ++y) {
    for (int x = 0; x < cloud.width; ++x) {
      const size_t i = cloud.index(x, y);
      if (!cloud.valid(i)) continue;
      const double a = cloud.xyz[i].x() / cloud.xyz[i].z(), b = cloud.xyz[i].y() / cloud.xyz[i].z();
      n += 1;
      sa += a, saa += a * a, su += x, sau += a * x;
      sb += b, sbb += b * b, sv += y, sbv += b * y;
    }
  }
  r.n_points = static_cast<size_t>(n);
  if (r.n_points < options.min_points) {
    r.reason = "only " + std::to_string(r.n_points) + " valid points (need " + std::to_string(options.min_points) + ")";
    return r;
  }
  Intrinsics K;
  K.width = cloud.width;
  K.height = cloud.height;
  if (!fitLine(n, sa, su, saa, sau, &K.fx, &K.cx) || !fitLine(n, sb, sv, sbb, sbv, &K.fy, &K.cy)) {
    r.reason = "valid points have no spread in x/z or y/z: cannot recover focal lengths";
    return r;
  }
  if (!(K.fx > 0 && K.fy > 0)) {
    r.reason = "recovered focal lengths are not positive (fx " + std::to_string(K.fx) + ", fy " + std::to_string(K.fy) +
               "): the grid is not a pinhole projection";
    return r;
  }
  double sq = 0, mx = 0;
  for (int y = 0; y < cloud.height; ++y) {
    for (int x = 0; x < cloud.width; ++x) {
      const size_t i = cloud.index(x, y);
      if (!cloud.valid(i)) continue;
      const double du = K.fx * cloud.xyz[i].x() / cloud.xyz[i].z() + K.cx - x;
      const double dv = K.fy * cloud.xyz[i].y() / cloud.xyz[i].z() + K.cy - y;
      const double e2 = du * du + dv * dv;
      sq += e2;
      mx = std::max(mx, e2);
    }
  }
  r.rms_px = std::sqrt(sq / n);
  r.max_px = std::sqrt(mx);
  r.intrinsics = K;
  if (r.rms_px > options.max_rms_px) {
    r.reason = "reprojection RMS " + std::to_string(r.rms_px) + " px exceeds " + std::to_string(options.max_rms_px) +
               " px: the organized grid is not a pinhole projection (distorted, rectified differently, or reordered)";
    return r;
  }
  r.ok = true;
  return r;
}

const OrganizedCloud& ensureCloud(Frame& frame) {
  if (!frame.cloud) frame.cloud = cloudFromDepth(frame.depth, frame.color, frame.intrinsics);
  return *frame.cloud;
}

std::vector<std::string> depthWarnings(const OrganizedCloud& cloud, const std::string& source) {
  std::vector<std::string> out;
  if (cloud.empty()) return {source + ": the cloud is empty"};
  std::vector<float> z;
  z.reserve(cloud.xyz.size() / 4);
  for (size_t i = 0; i < cloud.xyz.size(); ++i)
    if (cloud.valid(i)) z.push_back(cloud.xyz[i].z());
  const double fraction = double(z.size()) / double(cloud.xyz.size());
  char buf[256];
  if (fraction < 0.01) {
    std::snprintf(buf, sizeof buf, "%s: only %zu of %zu pixels have depth (%.2f %%): nothing can be located",
                  source.c_str(), z.size(), cloud.xyz.size(), 100 * fraction);
    out.push_back(buf);
  }
  if (!z.empty()) {
    std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
    const double median = z[z.size() / 2];
    // RGB-D cameras measure from ~0.1 m (the closest active stereo) to ~20 m (ZED's far limit).
    if (!(median >= 0.1 && median <= 20.0)) {
      std::snprintf(buf, sizeof buf,
                    "%s: median depth is %.4g m, outside the 0.1-20 m an RGB-D camera measures: is depth_scale "
                    "(metres per depth unit) right, or the depth in other units?",
                    source.c_str(), median);
      out.push_back(buf);
    }
  }
  return out;
}

}  // namespace pomona::cloud
