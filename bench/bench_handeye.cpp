// Hand-eye benchmark: Pomona's joint reprojection refinement against cv::calibrateHandEye's
// five methods on identical synthetic sets (both setups), at OpenCV's own test noise (camera
// 0.002 rad / 5 mm, robot 0.001 rad / 1 mm, 10 poses) and at 0.5x and 2x that, plus sets
// rendered as images (corners detected, PnP). Median and 95th percentile errors of X, and the
// share of trials with the truth inside 3 sigma (every axis). Prints markdown.
//
//   bench_handeye [--trials N] [--image-trials N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>


#include "pomona/calib/board.hpp"
#include "pomona/calib/hand_eye.hpp"
#include "pomona/sim/calib_set.hpp"

using namespace pomona;

namespace {

const calib::ClosedFormMethod kCv[] = {calib::ClosedFormMethod::tsai, calib::ClosedFormMethod::park,
                                       calib::ClosedFormMethod::horaud, calib::ClosedFormMethod::andreff,
                                       calib::ClosedFormMethod::daniilidis};
const char* kNames[] = {"pomona", "cv tsai", "cv park", "cv horaud", "cv andreff", "cv daniilidis"};

double pct(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

struct Row {
  std::vector<double> rot_deg[6], trans_mm[6];
  int covered = 0, n_cov = 0, failed = 0;
};

void addTrial(const sim::CalibSet& set, Row* row) {
  calib::HandEyeOptions o;
  o.mode = set.mode;
  const calib::HandEyeResult r = calib::solveHandEye(set.views, set.K, o);
  if (!r.ok) {
    ++row->failed;
  } else {
    row->rot_deg[0].push_back(calib::rotationError(r.X, set.X_true) * 180 / M_PI);
    row->trans_mm[0].push_back(calib::translationError(r.X, set.X_true) * 1000);
    const Eigen::Vector3d dr = calib::rotationVector(r.X.linear()) - calib::rotationVector(set.X_true.linear());
    const Eigen::Vector3d dt = r.X.translation() - set.X_true.translation();
    row->covered += (dr.cwiseAbs().array() <= 3 * r.sigma_rotation_rad.array()).all() &&
                    (dt.cwiseAbs().array() <= 3 * r.sigma_translation_m.array()).all();
    ++row->n_cov;
  }
  for (int m = 0; m < 5; ++m) {
    const Pose X = calib::closedFormHandEye(set.views, set.mode, kCv[m]);
    row->rot_deg[m + 1].push_back(calib::rotationError(X, set.X_true) * 180 / M_PI);
    row->trans_mm[m + 1].push_back(calib::translationError(X, set.X_true) * 1000);
  }
}

void print(const char* label, const char* mode, const Row& row) {
  for (int m = 0; m < 6; ++m)
    std::printf("| %s | %s | %s | %.4f | %.4f | %.2f | %.2f | %s |\n", label, mode, kNames[m], pct(row.rot_deg[m], 0.5),
                pct(row.rot_deg[m], 0.95), pct(row.trans_mm[m], 0.5), pct(row.trans_mm[m], 0.95),
                m == 0 ? (std::to_string(row.n_cov ? 100 * row.covered / row.n_cov : 0) + " % (" + std::to_string(row.failed) + " failed)").c_str() : "-");
}

}  // namespace

int main(int argc, char** argv) {
  int trials = 100, image_trials = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--trials")) trials = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--image-trials")) image_trials = std::atoi(argv[i + 1]);
  }
  std::printf("# Hand-eye benchmark\n\n%d trials per row, 10 poses, 9x6 board of 30 mm squares, realsense-d415 "
              "intrinsics. Errors of X (T_gripper_camera or T_base_camera).\n\n"
              "| noise | mode | method | rot median deg | rot p95 deg | trans median mm | trans p95 mm | 3σ coverage |\n"
              "|---|---|---|---|---|---|---|---|\n", trials);
  for (double scale : {0.5, 1.0, 2.0})
    for (auto mode : {calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand}) {
      Row row;
      for (int t = 0; t < trials; ++t) {
        sim::CalibSetOptions o;
        o.mode = mode;
        o.robot_rotation_noise_rad = 0.001 * scale, o.robot_translation_noise_m = 0.001 * scale;
        o.camera_rotation_noise_rad = 0.002 * scale, o.camera_translation_noise_m = 0.005 * scale;
        o.seed = 5000 + static_cast<std::uint64_t>(t);
        addTrial(sim::generateCalibSet(o), &row);
      }
      const std::string label = std::to_string(scale).substr(0, 3) + "x pose";
      print(label.c_str(), calib::toString(mode).c_str(), row);
    }
  // Image-level: board images rendered, corners detected, PnP; robot noise 1x.
  for (auto mode : {calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand}) {
    Row row;
    int lost = 0;
    for (int t = 0; t < image_trials; ++t) {
      sim::CalibSetOptions o;
      o.mode = mode;
      o.camera_rotation_noise_rad = 0, o.camera_translation_noise_m = 0;
      o.seed = 9000 + static_cast<std::uint64_t>(t);
      sim::CalibSet set = sim::generateCalibSet(o);
      std::vector<calib::HandEyeView> views;
      for (size_t v = 0; v < set.views.size(); ++v) {
        const ColorImage im = sim::renderBoardImage(set.K, set.board, set.T_camera_board_true[v], 3.0, 100 * t + v);
        const calib::BoardObservation ob = calib::detectBoard(im, set.board, set.K);
        if (!ob.found) {
          ++lost;
          continue;
        }
        calib::HandEyeView view = set.views[v];
        view.corners_px = ob.corners_px;
        view.T_camera_board = ob.T_camera_board;
        views.push_back(view);
      }
      set.views = views;
      addTrial(set, &row);
    }
    print("images, grey noise 3", calib::toString(mode).c_str(), row);
    if (lost) std::printf("| | | (%d board views not found) | | | | | |\n", lost);
  }
  return 0;
}
