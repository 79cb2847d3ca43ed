#pragma once
// Calibration boards (board YAML of design.md: type chessboard | charuco, cols, rows = inner
// corners, square_m) and their detection in an image with the board pose by PnP.
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::calib {

struct BoardDefinition {
  std::string type = "chessboard";  // only "chessboard" is detected so far
  int cols = 9, rows = 6;           // inner corners
  double square_m = 0.025;
  bool IsValid(std::string* why) const;
  // Corner positions in the board frame (z = 0), row-major, metres.
  std::vector<Eigen::Vector3d> objectPoints() const;
};

BoardDefinition readBoardYaml(const std::string& path);   // throws naming the file and field
void writeBoardYaml(const std::string& path, const BoardDefinition& board);

struct BoardObservation {
  bool found = false;
  std::string reason;                      // when not found
  std::vector<Eigen::Vector2d> corners_px; // same order as objectPoints()
  Pose T_camera_board = Pose::Identity();  // by PnP (iterative, distortion applied)
  double pnp_rms_px = 0;
};

// Chessboard corners with sub-pixel refinement, then the board pose by PnP.
BoardObservation detectBoard(const ColorImage& image, const BoardDefinition& board, const Intrinsics& K);

// Pinhole projection with OpenCV's distortion (k1 k2 p1 p2 k3); no checks.
Eigen::Vector2d projectPoint(const Intrinsics& K, const Eigen::Vector3d& p_camera);

}  // namespace pomona::calib
