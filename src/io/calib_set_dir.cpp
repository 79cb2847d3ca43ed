#include "pomona/io/calib_set_dir.hpp"

#include <filesystem>

#include <opencv2/core.hpp>

#include "pomona/error.hpp"
#include "pomona/io/board_yaml.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/rgbd_frame.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

void writeCalibSetDir(const std::string& dir, const sim::CalibSet& set, double noise_grey) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "images", ec);
  if (ec) throw Error(dir + "/images: cannot create directory (" + ec.message() + ")");
  std::vector<RobotPose> poses;
  for (size_t v = 0; v < set.views.size(); ++v) {
    const auto& view = set.views[v];
    writeColorImage((fs::path(dir) / "images" / view.name).string(),
                    sim::renderBoardImage(set.K, set.board, set.T_camera_board_true[v], noise_grey, 1000 + v));
    poses.push_back({view.name, view.T_base_gripper, 0});
  }
  writePosesCsv((fs::path(dir) / "poses.csv").string(), poses);
  writeBoardYaml((fs::path(dir) / "board.yaml").string(), set.board);
  writeIntrinsicsYaml((fs::path(dir) / "intrinsics.yaml").string(), set.K, 0.001);
  const std::string truth_path = (fs::path(dir) / "truth.yaml").string();
  writeFileAtomically(truth_path, [&](const std::string& tmp) {
    cv::FileStorage fs_truth(tmp, cv::FileStorage::WRITE);
    if (!fs_truth.isOpened()) throw Error(truth_path + ": cannot write");
    cv::Mat X(4, 4, CV_64F), Y(4, 4, CV_64F);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c)
        X.at<double>(r, c) = set.X_true.matrix()(r, c), Y.at<double>(r, c) = set.Y_true.matrix()(r, c);
    fs_truth << "mode" << calib::toString(set.mode);
    fs_truth << (set.mode == calib::HandEyeMode::eye_in_hand ? "T_gripper_camera" : "T_base_camera") << X;
    fs_truth << (set.mode == calib::HandEyeMode::eye_in_hand ? "T_base_board" : "T_gripper_board") << Y;
    fs_truth.release();
  });
}

}  // namespace pomona::io
