#pragma once
// Camera intrinsics from board views (OpenCV's calibrateCamera), and the board search that
// fails fast: when the first three images all miss the board, its definition is almost surely
// wrong (each miss can take seconds), and the error says so.
#include <string>
#include <vector>

#include "pomona/calib/board.hpp"

namespace pomona::calib {

// detectBoard over a sequence of images; throws pomona::Error once the first kProbe images
// have all missed the board, naming board_name and asking about the inner-corner count.
class BoardFinder {
 public:
  static constexpr int kProbe = 3;
  // board must outlive the finder.
  BoardFinder(const BoardDefinition& board, std::string board_name) : board_(board), name_(std::move(board_name)) {}
  BoardObservation find(const ColorImage& image, const Intrinsics& K);

 private:
  const BoardDefinition& board_;
  std::string name_;
  int tried_ = 0, found_ = 0;
};

struct CameraCalibration {
  Intrinsics intrinsics;  // pinhole + k1 k2 p1 p2 k3
  double rms_px = 0;
  int n_views = 0;
};

// Every observation with found == true counts (at least 3 needed), all from width x height
// images. Throws pomona::Error (naming `where`) when there are too few views or the result is
// unusable.
CameraCalibration calibrateCamera(const std::vector<BoardObservation>& observations, int width, int height,
                                  const std::string& where);

}  // namespace pomona::calib
