#include "pomona/io/board_images.hpp"

#include <filesystem>

#include "pomona/error.hpp"
#include "pomona/io/board_yaml.hpp"
#include "pomona/io/frame_input.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::io {

std::vector<NamedPath> inputFiles(const HandEyeImageFiles& f) {
  std::vector<NamedPath> in = imageInputs(listImageFiles(f.images_dir));
  in.insert(in.end(), {{f.poses, "--poses file"}, {f.board, "--board file"}, {f.intrinsics, "--intrinsics file"}});
  return in;
}

HandEyeImageSet readHandEyeImageSet(const HandEyeImageFiles& f, const InputLimits& limits) {
  namespace fs = std::filesystem;
  const std::vector<std::string> files = listImageFiles(f.images_dir);
  HandEyeImageSet in;
  in.board = readBoardYaml(f.board, limits);
  in.K = readIntrinsicsYaml(f.intrinsics).intrinsics;
  const auto poses = readPosesCsv(f.poses, limits, f.reading);
  if (files.size() != poses.size())
    throw Error(f.images_dir + " has " + std::to_string(files.size()) + " images but " + f.poses + " has " +
                std::to_string(poses.size()) + " pose rows: they must pair one to one");
  for (const auto& p : poses) in.robot_poses.push_back(p.T_base_gripper);
  calib::BoardFinder finder(in.board, f.board);
  for (size_t row = 0; row < poses.size(); ++row) {
    const auto& p = poses[row];
    const fs::path img = fs::path(f.images_dir) / p.image;
    std::error_code ec;
    if (!fs::exists(img, ec))
      throw Error(f.poses + ":" + std::to_string(p.line) + ": image '" + p.image + "' not found in " + f.images_dir);
    const ColorImage im = readColorImage(img.string(), limits);
    if (im.width != in.K.width || im.height != in.K.height)
      throw Error(img.string() + ": image is " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                  " but the intrinsics are " + std::to_string(in.K.width) + "x" + std::to_string(in.K.height));
    const calib::BoardObservation ob = finder.find(im, in.K);
    if (!ob.found) {
      in.skipped.push_back({p.image, ob.reason});
      continue;
    }
    calib::HandEyeView v;
    v.name = p.image;
    v.T_base_gripper = p.T_base_gripper;
    v.board_points = ob.object_points;
    v.corners_px = ob.corners_px;
    v.T_camera_board = ob.T_camera_board;
    in.views.push_back(v);
    in.view_rows.push_back(static_cast<int>(row));
  }
  if (in.views.empty())
    throw Error("the " + std::to_string(in.board.cols) + "x" + std::to_string(in.board.rows) +
                " board was found in none of the " + std::to_string(poses.size()) + " images (wrong board size in " +
                f.board + "?)");
  return in;
}

CameraImagesCalibration calibrateCameraFromImages(const std::vector<std::string>& files,
                                                  const calib::BoardDefinition& board, const std::string& board_name,
                                                  const InputLimits& limits) {
  CameraImagesCalibration out;
  std::vector<calib::BoardObservation> observations;
  int w = 0, h = 0;
  calib::BoardFinder finder(board, board_name);
  for (const auto& f : files) {
    const ColorImage im = readColorImage(f, limits);
    if (w && (im.width != w || im.height != h)) throw Error(f + ": image size differs from the first image");
    w = im.width, h = im.height;
    Intrinsics guess;
    guess.width = w, guess.height = h, guess.fx = guess.fy = w, guess.cx = w / 2.0, guess.cy = h / 2.0;
    observations.push_back(finder.find(im, guess));
    if (!observations.back().found) out.skipped.push_back({f, observations.back().reason});
  }
  const std::string where =
      files.empty() ? std::string("no images") : std::filesystem::path(files[0]).parent_path().string();
  out.calibration = calib::calibrateCamera(observations, w, h, where);
  return out;
}

}  // namespace pomona::io
