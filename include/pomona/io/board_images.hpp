#pragma once
// Board views from image files: what the install-time calibrations read (hand-eye sets:
// board images paired one to one with robot pose rows; camera intrinsics from board images).
// Board detection fails fast (calib::BoardFinder).
#include <string>
#include <vector>

#include "pomona/calib/board.hpp"
#include "pomona/calib/camera_calibration.hpp"
#include "pomona/calib/hand_eye.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

struct SkippedImage {
  std::string image;
  std::string reason;
};

struct HandEyeImageFiles {
  std::string images_dir;  // the images named in the poses CSV
  std::string poses;       // poses CSV (io/calib_io.hpp)
  std::string board;       // board YAML
  std::string intrinsics;  // camera intrinsics YAML
  PoseFileReading reading;
};

struct HandEyeImageSet {
  calib::BoardDefinition board;
  Intrinsics K;
  std::vector<calib::HandEyeView> views;  // images with the board, pose row order
  std::vector<int> view_rows;             // pose row of each view (for the pairing-shift diagnosis)
  std::vector<Pose> robot_poses;          // every row, file order
  std::vector<SkippedImage> skipped;      // images without the board
};

// Every file readHandEyeImageSet reads, named (so that no output replaces one).
std::vector<NamedPath> inputFiles(const HandEyeImageFiles& files);

// Throws pomona::Error naming the file: unreadable inputs, image and row counts that differ,
// an image named by a row that is missing, image sizes that differ from the intrinsics, and
// a board found in no image.
HandEyeImageSet readHandEyeImageSet(const HandEyeImageFiles& files, const InputLimits& limits = {});

struct CameraImagesCalibration {
  calib::CameraCalibration calibration;
  std::vector<SkippedImage> skipped;  // images without the board
};

// calib::calibrateCamera on every image with the board (at least 3 needed). board_name names
// the board in messages. Throws pomona::Error when the images differ in size or the result is
// unusable.
CameraImagesCalibration calibrateCameraFromImages(const std::vector<std::string>& image_files,
                                                  const calib::BoardDefinition& board, const std::string& board_name,
                                                  const InputLimits& limits = {});

}  // namespace pomona::io
