#include "pomona/calib/camera_calibration.hpp"

#include <cmath>

#include <opencv2/calib3d.hpp>

#include "pomona/error.hpp"

namespace pomona::calib {

BoardObservation BoardFinder::find(const ColorImage& im, const Intrinsics& K) {
  BoardObservation ob = detectBoard(im, board_, K);
  ++tried_;
  found_ += ob.found;
  if (!found_ && tried_ == kProbe)
    throw Error("board " + std::to_string(board_.cols) + "x" + std::to_string(board_.rows) + " (" + board_.type + ", " +
                name_ + ") not found in the first " + std::to_string(kProbe) +
                " images; is the inner-corner count right? (cols x rows count inner corners, not squares)");
  return ob;
}

CameraCalibration calibrateCamera(const std::vector<BoardObservation>& obs, int w, int h, const std::string& where) {
  CameraCalibration out;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  for (const BoardObservation& ob : obs) {
    if (!ob.found) continue;
    obj.emplace_back();
    img.emplace_back();
    for (const auto& p : ob.object_points) obj.back().emplace_back(float(p.x()), float(p.y()), 0.f);
    for (const auto& q : ob.corners_px) img.back().emplace_back(float(q.x()), float(q.y()));
  }
  if (obj.size() < 3)
    throw Error(where + ": the board was found in " + std::to_string(obj.size()) + " of " + std::to_string(obs.size()) +
                " images (need 3 or more)");
  cv::Mat Km, dist;
  std::vector<cv::Mat> rv, tv;
  out.rms_px = cv::calibrateCamera(obj, img, cv::Size(w, h), Km, dist, rv, tv);
  Intrinsics& K = out.intrinsics;
  K.width = w, K.height = h;
  K.fx = Km.at<double>(0, 0), K.fy = Km.at<double>(1, 1), K.cx = Km.at<double>(0, 2), K.cy = Km.at<double>(1, 2);
  for (int k = 0; k < 5 && k < dist.cols * dist.rows; ++k) K.distortion[static_cast<size_t>(k)] = dist.at<double>(k);
  std::string why;
  if (!K.IsValid(&why) || !std::isfinite(out.rms_px))
    throw Error("camera calibration gave no usable intrinsics (" + why +
                "): more views, covering the image corners, are needed");
  out.n_views = static_cast<int>(obj.size());
  return out;
}

}  // namespace pomona::calib
