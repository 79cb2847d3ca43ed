#include "pomona/calib/board_images.hpp"

#include <cmath>
#include <filesystem>

#include <opencv2/calib3d.hpp>

#include "pomona/error.hpp"
#include "pomona/io/frame_input.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::calib {

namespace {

class BoardFinder {
 public:
  BoardFinder(const BoardDefinition& board, const std::string& name) : board_(board), name_(name) {}
  BoardObservation find(const ColorImage& im, const Intrinsics& K) {
    BoardObservation ob = detectBoard(im, board_, K);
    ++tried_;
    found_ += ob.found;
    if (!found_ && tried_ == kProbe)
      throw Error("board " + std::to_string(board_.cols) + "x" + std::to_string(board_.rows) + " (" + board_.type + ", " +
                  name_ + ") not found in the first " + std::to_string(kProbe) +
                  " images; is the inner-corner count right? (cols x rows count inner corners, not squares)");
    return ob;
  }

 private:
  static constexpr int kProbe = 3;
  const BoardDefinition& board_;
  std::string name_;
  int tried_ = 0, found_ = 0;
};

}  // namespace

std::vector<io::NamedPath> inputFiles(const HandEyeImageFiles& f) {
  std::vector<io::NamedPath> in = io::imageInputs(io::listImageFiles(f.images_dir));
  in.insert(in.end(), {{f.poses, "--poses file"}, {f.board, "--board file"}, {f.intrinsics, "--intrinsics file"}});
  return in;
}

HandEyeImageSet readHandEyeImageSet(const HandEyeImageFiles& f, const io::InputLimits& limits) {
  namespace fs = std::filesystem;
  const std::vector<std::string> files = io::listImageFiles(f.images_dir);
  HandEyeImageSet in;
  in.board = readBoardYaml(f.board, limits);
  in.K = io::readIntrinsicsYaml(f.intrinsics).intrinsics;
  const auto poses = io::readPosesCsv(f.poses, limits, f.reading);
  if (files.size() != poses.size())
    throw Error(f.images_dir + " has " + std::to_string(files.size()) + " images but " + f.poses + " has " +
                std::to_string(poses.size()) + " pose rows: they must pair one to one");
  for (const auto& p : poses) in.robot_poses.push_back(p.T_base_gripper);
  BoardFinder finder(in.board, f.board);
  for (size_t row = 0; row < poses.size(); ++row) {
    const auto& p = poses[row];
    const fs::path img = fs::path(f.images_dir) / p.image;
    std::error_code ec;
    if (!fs::exists(img, ec))
      throw Error(f.poses + ":" + std::to_string(p.line) + ": image '" + p.image + "' not found in " + f.images_dir);
    const ColorImage im = io::readColorImage(img.string(), limits);
    if (im.width != in.K.width || im.height != in.K.height)
      throw Error(img.string() + ": image is " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                  " but the intrinsics are " + std::to_string(in.K.width) + "x" + std::to_string(in.K.height));
    const BoardObservation ob = finder.find(im, in.K);
    if (!ob.found) {
      in.skipped.push_back({p.image, ob.reason});
      continue;
    }
    HandEyeView v;
    v.name = p.image;
    v.T_base_gripper = p.T_base_gripper;
    v.board_points = ob.object_points;
    v.corners_px = ob.corners_px;
    v.T_camera_board = ob.T_camera_board;
    in.views.push_back(v);
    in.view_rows.push_back(static_cast<int>(row));
  }
  if (in.views.empty())
    throw Error("the " + std::to_string(in.board.cols) + "x" + std::to_string(in.board.rows) + " board was found in none of the " +
                std::to_string(poses.size()) + " images (wrong board size in " + f.board + "?)");
  return in;
}

CameraCalibration calibrateCameraFromImages(const std::vector<std::string>& files, const BoardDefinition& board,
                                            const std::string& board_name, const io::InputLimits& limits) {
  CameraCalibration out;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  int w = 0, h = 0;
  BoardFinder finder(board, board_name);
  for (const auto& f : files) {
    const ColorImage im = io::readColorImage(f, limits);
    if (w && (im.width != w || im.height != h)) throw Error(f + ": image size differs from the first image");
    w = im.width, h = im.height;
    Intrinsics guess;
    guess.width = w, guess.height = h, guess.fx = guess.fy = w, guess.cx = w / 2.0, guess.cy = h / 2.0;
    const BoardObservation ob = finder.find(im, guess);
    if (!ob.found) {
      out.skipped.push_back({f, ob.reason});
      continue;
    }
    obj.emplace_back();
    img.emplace_back();
    for (const auto& p : ob.object_points) obj.back().emplace_back(float(p.x()), float(p.y()), 0.f);
    for (const auto& q : ob.corners_px) img.back().emplace_back(float(q.x()), float(q.y()));
  }
  if (obj.size() < 3)
    throw Error((files.empty() ? std::string("no images") : std::filesystem::path(files[0]).parent_path().string()) +
                ": the board was found in " + std::to_string(obj.size()) + " of " + std::to_string(files.size()) +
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
    throw Error("camera calibration gave no usable intrinsics (" + why + "): more views, covering the image corners, are needed");
  out.n_views = static_cast<int>(obj.size());
  return out;
}

}  // namespace pomona::calib
