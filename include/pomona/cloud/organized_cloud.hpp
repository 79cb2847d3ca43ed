#pragma once
// Organized clouds from depth + intrinsics and back.
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::cloud {

// One point per pixel: unproject(depth) with the intrinsics (distortion removed); NaN where
// depth is 0. Colour is taken from `color`, which must have the depth's size.
// Throws pomona::Error on size mismatch or invalid intrinsics.
OrganizedCloud cloudFromDepth(const DepthImage& depth, const ColorImage& color, const Intrinsics& K);

// Colour image of an organized cloud (pixel (x, y) = point (x, y)).
ColorImage colorFromCloud(const OrganizedCloud& cloud);

// Depth image of an organized cloud: raw = round(z / scale_m), 0 where invalid or out of range.
DepthImage depthFromCloud(const OrganizedCloud& cloud, double scale_m = 0.001);

struct IntrinsicsRecovery {
  bool ok = false;
  std::string reason;     // why not, when !ok
  Intrinsics intrinsics;  // pinhole, no distortion
  double rms_px = 0;      // reprojection RMS of valid points under the recovered model
  double max_px = 0;
  size_t n_points = 0;
};

struct IntrinsicsRecoveryOptions {
  size_t min_points = 100;  // valid points needed
  double max_rms_px = 0.5;  // above this the grid is not a pinhole projection
  bool IsValid(std::string* why) const;
};

// Least squares over valid pixels: u = fx * x/z + cx, v = fy * y/z + cy (two independent
// 2-parameter linear fits). Fails with a reason when too few points, degenerate spread,
// or the fit's RMS shows the grid is not a pinhole projection.
IntrinsicsRecovery recoverIntrinsics(const OrganizedCloud& cloud, const IntrinsicsRecoveryOptions& options = {});

// The frame's cloud: the stored one or one built from depth (and cached in the frame).
const OrganizedCloud& ensureCloud(Frame& frame);

// Why a cloud cannot yield apples, as sentences for a user (empty when it looks like depth a
// camera measures): almost no valid depth, or a median range no RGB-D camera has (a wrong
// depth_scale, depth stored in other units). `source` names the file in the message.
std::vector<std::string> depthWarnings(const OrganizedCloud& cloud, const std::string& source);

}  // namespace pomona::cloud
