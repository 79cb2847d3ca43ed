#pragma once
// ChArUco boards as OpenCV objects, private to the library (OpenCV types stay out of the public
// headers): calib detects them, the simulator draws them.
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>

#include "pomona/calib/board.hpp"

namespace pomona::calib::detail {

// The OpenCV board of a ChArUco definition. Throws pomona::Error for an unknown dictionary or a
// board with more markers than it holds.
cv::Ptr<cv::aruco::CharucoBoard> charucoBoard(const BoardDefinition& b);

// A ChArUco board's planar image (grey, 8-bit), (cols + 1) x (rows + 1) squares at px_per_m;
// its top-left pixel is one square up-left of the first inner corner.
cv::Mat drawBoardTexture(const BoardDefinition& b, double px_per_m);

}  // namespace pomona::calib::detail
