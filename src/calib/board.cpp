#include "pomona/calib/board.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <Eigen/Core>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/charuco_board.hpp"
#include "pomona/error.hpp"

namespace pomona::calib {

bool BoardDefinition::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (type != "chessboard" && type != "charuco")
    return fail("type '" + type + "' is not supported (chessboard, charuco)");
  if (type == "charuco" && !(marker_m > 0 && marker_m < square_m))
    return fail("charuco: marker_m must be in (0, square_m)");
  if (cols < 3 || rows < 3) return fail("cols and rows (inner corners) must be >= 3");
  if (cols > kMaxBoardSide || rows > kMaxBoardSide)
    return fail("cols and rows (inner corners) must be <= " + std::to_string(kMaxBoardSide) + " (got " +
                std::to_string(cols) + "x" + std::to_string(rows) + ")");
  if (cols == rows) return fail("cols == rows makes the board's orientation ambiguous");
  if (!(square_m > 0 && square_m < 1)) return fail("square_m must be in (0, 1) metres");
  if (type == "charuco") {
    try {
      detail::charucoBoard(*this);  // the dictionary exists and holds enough markers
    } catch (const Error& e) {
      return fail(e.what());
    }
  }
  return true;
}

std::vector<Eigen::Vector3d> BoardDefinition::objectPoints() const {
  std::vector<Eigen::Vector3d> p;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) p.emplace_back(c * square_m, r * square_m, 0.0);
  return p;
}

}  // namespace pomona::calib

namespace pomona::calib::detail {

cv::Ptr<cv::aruco::CharucoBoard> charucoBoard(const BoardDefinition& b) {
  static const std::pair<const char*, cv::aruco::PREDEFINED_DICTIONARY_NAME> names[] = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  for (const auto& [name, id] : names)
    if (b.dictionary == name) {
      try {
        return cv::aruco::CharucoBoard::create(b.cols + 1, b.rows + 1, float(b.square_m), float(b.marker_m),
                                               cv::aruco::getPredefinedDictionary(id));
      } catch (const cv::Exception& e) {
        throw Error("ChArUco board " + std::to_string(b.cols) + "x" + std::to_string(b.rows) + ": " + e.err);
      }
    }
  throw Error("unknown ArUco dictionary '" + b.dictionary + "' (DICT_4X4_50, DICT_5X5_100, DICT_6X6_250, ...)");
}

cv::Mat drawBoardTexture(const BoardDefinition& b, double px_per_m) {
  cv::Mat img;
  const auto board = charucoBoard(b);
  board->draw(cv::Size(static_cast<int>(std::lround((b.cols + 1) * b.square_m * px_per_m)),
                       static_cast<int>(std::lround((b.rows + 1) * b.square_m * px_per_m))),
              img, 0, 1);
  return img;
}

}  // namespace pomona::calib::detail

namespace pomona::calib {
using detail::charucoBoard;

Eigen::Vector2d projectPoint(const Intrinsics& K, const Eigen::Vector3d& p) { return K.project(p); }

BoardObservation detectBoard(const ColorImage& image, const BoardDefinition& b, const Intrinsics& K) {
  BoardObservation o;
  std::string why;
  if (!b.IsValid(&why)) throw Error("board: " + why);
  if (image.empty()) throw Error("detectBoard: empty image");
  const cv::Mat bgr(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data()));
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> corners;
  const std::vector<Eigen::Vector3d> all = b.objectPoints();
  if (b.type == "charuco") {
    const auto board = charucoBoard(b);
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids, ids;
    cv::aruco::detectMarkers(grey, board->dictionary, marker_corners, marker_ids);
    if (marker_ids.size() < 2) {
      o.reason = std::to_string(marker_ids.size()) + " ArUco markers of " + b.dictionary + " found (need 2 or more)";
      return o;
    }
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, board, corners, ids);
    if (corners.size() < 6) {
      o.reason = std::to_string(corners.size()) + " ChArUco corners found (need 6 or more)";
      return o;
    }
    o.corner_ids = ids;
  } else {
    const bool ok = cv::findChessboardCorners(grey, cv::Size(b.cols, b.rows), corners,
                                              cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (!ok || corners.size() != static_cast<size_t>(b.cols * b.rows)) {
      o.reason = "no " + std::to_string(b.cols) + "x" + std::to_string(b.rows) + " chessboard found";
      return o;
    }
    // Refinement window scaled to the squares as imaged: the more edge pixels it holds the less
    // noise, but it must not reach the next corner. Half-window 0.4x the smallest spacing of
    // neighbouring corners, within 2..20 px (a fixed 5 px wastes a near board's edges and
    // reaches past a far board's squares).
    double spacing = std::numeric_limits<double>::infinity();
    for (int r = 0; r < b.rows; ++r)
      for (int c = 0; c < b.cols; ++c) {
        const cv::Point2f& p = corners[static_cast<size_t>(r * b.cols + c)];
        if (c + 1 < b.cols)
          spacing =
              std::min(spacing, static_cast<double>(cv::norm(corners[static_cast<size_t>(r * b.cols + c + 1)] - p)));
        if (r + 1 < b.rows)
          spacing =
              std::min(spacing, static_cast<double>(cv::norm(corners[static_cast<size_t>((r + 1) * b.cols + c)] - p)));
      }
    const int half = std::clamp(static_cast<int>(0.4 * spacing), 2, 20);
    cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    for (int k = 0; k < b.cols * b.rows; ++k) o.corner_ids.push_back(k);
  }
  for (int k : o.corner_ids) o.object_points.push_back(all[static_cast<size_t>(k)]);
  for (const auto& c : corners) o.corners_px.emplace_back(c.x, c.y);
  if (!estimateBoardPose(o.object_points, o.corners_px, K, &o.T_camera_board, &o.pnp_rms_px)) {
    o.reason = "PnP failed";
    return o;
  }
  o.found = true;
  return o;
}

bool estimateBoardPose(const std::vector<Eigen::Vector3d>& object_points,
                       const std::vector<Eigen::Vector2d>& corners_px, const Intrinsics& K, Pose* T, double* rms_px) {
  if (object_points.size() != corners_px.size() || object_points.size() < 4) return false;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (const auto& p : object_points) obj.emplace_back(p.x(), p.y(), p.z());
  for (const auto& q : corners_px) img.emplace_back(q.x(), q.y());
  const cv::Matx33d Km(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  const cv::Mat dist(1, 5, CV_64F, const_cast<double*>(K.distortion.data()));
  cv::Vec3d rvec, tvec;
  if (!cv::solvePnP(obj, img, Km, dist, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE)) return false;
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  cv::cv2eigen(cv::Mat(R), Re);
  *T = Pose::Identity();
  T->linear() = Re;
  T->translation() = Eigen::Vector3d(tvec[0], tvec[1], tvec[2]);
  if (!T->matrix().allFinite()) return false;
  if (rms_px) {
    double sq = 0;
    for (size_t i = 0; i < obj.size(); ++i) sq += (K.project(*T * object_points[i]) - corners_px[i]).squaredNorm();
    *rms_px = std::sqrt(sq / static_cast<double>(obj.size()));
  }
  return true;
}

}  // namespace pomona::calib
