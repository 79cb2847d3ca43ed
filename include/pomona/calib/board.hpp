#pragma once
// Calibration boards (board YAML of design.md: type chessboard | charuco, cols, rows = inner
// corners, square_m) and their detection in an image with the board pose by PnP.
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::calib {

// Inner corners per side that any board definition may have (readers apply InputLimits first).
constexpr int kMaxBoardSide = 1000;

struct BoardDefinition {
  std::string type = "chessboard";  // "chessboard" or "charuco"
  int cols = 9, rows = 6;           // inner corners (a ChArUco board has cols+1 x rows+1 squares)
  double square_m = 0.025;
  double marker_m = 0;                     // ChArUco: ArUco marker side, < square_m
  std::string dictionary = "DICT_4X4_50";  // ChArUco: OpenCV predefined dictionary name
  bool IsValid(std::string* why) const;    // a ChArUco board's dictionary included
  // Corner positions in the board frame (z = 0), row-major, metres: corner k = (k % cols, k / cols)
  // squares from the first inner corner. A ChArUco corner id is the same index.
  std::vector<Eigen::Vector3d> objectPoints() const;
};

struct BoardObservation {
  bool found = false;
  std::string reason;                          // when not found
  std::vector<Eigen::Vector2d> corners_px;     // detected corners
  std::vector<int> corner_ids;                 // their indices into objectPoints() (all, in order, for a chessboard)
  std::vector<Eigen::Vector3d> object_points;  // objectPoints()[corner_ids[i]]
  Pose T_camera_board = Pose::Identity();      // by PnP (iterative, distortion applied)
  double pnp_rms_px = 0;
};

// Chessboard corners with sub-pixel refinement (ChArUco: markers, then the corners between
// them, so a partly hidden board still counts), then the board pose by PnP.
BoardObservation detectBoard(const ColorImage& image, const BoardDefinition& board, const Intrinsics& K);

// The board pose from corners by PnP (OpenCV iterative, distortion applied); false when PnP
// fails or fewer than 4 corners. rms_px: the corners' reprojection RMS at that pose.
bool estimateBoardPose(const std::vector<Eigen::Vector3d>& object_points,
                       const std::vector<Eigen::Vector2d>& corners_px, const Intrinsics& K, Pose* T_camera_board,
                       double* rms_px = nullptr);

// Pinhole projection with OpenCV's distortion (k1 k2 p1 p2 k3); no checks.
Eigen::Vector2d projectPoint(const Intrinsics& K, const Eigen::Vector3d& p_camera);

}  // namespace pomona::calib
