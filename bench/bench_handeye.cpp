// Hand-eye benchmark: Pomona's joint refinement against cv::calibrateHandEye's five methods,
// each a fixed method on every set, on identical synthetic sets (both setups), in several noise
// regimes: OpenCV's own test noise (camera 0.002 rad / 5 mm, robot 0.001 rad / 1 mm) at 0.5x,
// 1x and 2x; robots of three accuracies with the board pose by PnP from noisy corners (the
// error a real camera makes); sets rendered as images (corners detected, PnP). Median and 95th
// percentile errors of X, their ratio to Park's, the share of trials with the truth inside
// 3 sigma (every axis), and the Cramér–Rao bound of each set (handeye_bound.hpp): what no
// unbiased method can beat. Prints markdown.
//
//   bench_handeye [--trials N] [--image-trials N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "pomona/calib/board.hpp"
#include "pomona/calib/hand_eye.hpp"
#include "pomona/calib/hand_eye_planning.hpp"
#include "pomona/sim/calib_set.hpp"
#include "handeye_bound.hpp"

#include <CLI/CLI.hpp>

using namespace pomona;

namespace {

const calib::ClosedFormMethod kCv[] = {calib::ClosedFormMethod::tsai, calib::ClosedFormMethod::park,
                                       calib::ClosedFormMethod::horaud, calib::ClosedFormMethod::andreff,
                                       calib::ClosedFormMethod::daniilidis};
const char* kNames[] = {"pomona", "cv tsai", "cv park", "cv horaud", "cv andreff", "cv daniilidis", "Cramér–Rao bound"};
constexpr int kRows = 7;  // the bound last

double pct(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

std::string pctString(int k, int n) {
  char b[16];
  std::snprintf(b, sizeof b, "%.1f", n ? 100.0 * k / n : 0.0);
  return b;
}

struct Row {
  std::vector<double> rot_deg[kRows], trans_mm[kRows];
  int covered = 0, n_cov = 0, failed = 0;
};

// Errors an efficient unbiased estimator would make on this set: draws from N(0, bound).
void addBound(const sim::CalibSet& set, const bench::PoseNoise& noise, std::uint64_t seed, Row* row,
              const std::vector<Eigen::Matrix<double, 6, 6>>& camera_cov = {}) {
  const Eigen::Matrix<double, 6, 6> C = bench::handEyeCramerRao(set, noise, camera_cov);
  const Eigen::Matrix<double, 6, 6> L = C.llt().matrixL();
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> z;
  for (int k = 0; k < 50; ++k) {
    Eigen::Matrix<double, 6, 1> u;
    for (int i = 0; i < 6; ++i) u[i] = z(gen);
    const Eigen::Matrix<double, 6, 1> e = L * u;
    row->rot_deg[kRows - 1].push_back(e.head<3>().norm() * 180 / M_PI);
    row->trans_mm[kRows - 1].push_back(e.tail<3>().norm() * 1000);
  }
}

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

struct Summary {
  std::string label, mode;
  double rot_vs_park, trans_vs_park, rot_vs_bound, trans_vs_bound, coverage;
};
std::vector<Summary> g_summary;

void print(const std::string& label, const char* mode, const Row& row) {
  const double park_r = pct(row.rot_deg[2], 0.5), park_t = pct(row.trans_mm[2], 0.5);
  for (int m = 0; m < kRows; ++m) {
    if (row.rot_deg[m].empty()) continue;
    std::printf(
        "| %s | %s | %s | %.4f | %.4f | %.3f | %.3f | %.2f / %.2f | %s |\n", label.c_str(), mode, kNames[m],
        pct(row.rot_deg[m], 0.5), pct(row.rot_deg[m], 0.95), pct(row.trans_mm[m], 0.5), pct(row.trans_mm[m], 0.95),
        pct(row.rot_deg[m], 0.5) / park_r, pct(row.trans_mm[m], 0.5) / park_t,
        m == 0 ? (pctString(row.covered, row.n_cov) + " % (" + std::to_string(row.failed) + " failed)").c_str() : "-");
  }
  g_summary.push_back({label, mode, pct(row.rot_deg[0], 0.5) / park_r, pct(row.trans_mm[0], 0.5) / park_t,
                       pct(row.rot_deg[0], 0.5) / pct(row.rot_deg[kRows - 1], 0.5),
                       pct(row.trans_mm[0], 0.5) / pct(row.trans_mm[kRows - 1], 0.5),
                       row.n_cov ? 100.0 * row.covered / row.n_cov : 0.0});
}

// A pose-level regime: robot noise per axis; the camera's board pose either perturbed (OpenCV's
// test) or by PnP from corners with pixel noise.
struct Regime {
  std::string label;
  double robot_rad, robot_m, camera_rad, camera_m, pixel_px;
  bool pnp;
};

void runRegime(const Regime& g, int trials) {
  for (auto mode : {calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand}) {
    Row row;
    for (int t = 0; t < trials; ++t) {
      sim::CalibSetOptions o;
      o.mode = mode;
      o.robot_rotation_noise_rad = g.robot_rad, o.robot_translation_noise_m = g.robot_m;
      o.camera_rotation_noise_rad = g.camera_rad, o.camera_translation_noise_m = g.camera_m;
      o.camera_pose_by_pnp = g.pnp, o.pixel_noise_px = g.pixel_px;
      o.seed = 5000 + static_cast<std::uint64_t>(t);
      const sim::CalibSet set = sim::generateCalibSet(o);
      addTrial(set, &row);
      std::vector<Eigen::Matrix<double, 6, 6>> cam_cov;
      if (g.pnp)
        for (const auto& C : set.T_camera_board_true)
          cam_cov.push_back(bench::pnpCovariance(set.K, C, set.board.objectPoints(), g.pixel_px));
      addBound(set, {g.robot_rad, g.robot_m, g.pnp ? 0 : g.camera_rad, g.pnp ? 0 : g.camera_m}, o.seed, &row, cam_cov);
    }
    print(g.label, calib::toString(mode).c_str(), row);
  }
}

// After 6 views, 4 more: suggested (greedy on the information) against 4 drawn at random from
// the same feasible candidates. Each added pose is then observed with the set's noise and the
// 10 views solved; reported: the solver's translation sigma of X (norm of the per-axis sigmas),
// its translation error, and the sigma predicted from the truth.
void runSuggestion(int trials) {
  std::printf(
      "\n## Next-pose suggestion (issue 14)\n\n%d sets per mode: 6 views (robot 1 mrad / 1 mm, PnP from 0.3 px "
      "corners), then 4 views suggested by `suggestNextPoses` or 4 drawn at random from the same feasible "
      "candidates (board in view, gripper in the workspace), observed with the same noise and solved with all "
      "10 views. Medians over sets.\n\n"
      "| mode | 4 added poses | sigma t_X mm (solver) | error t_X mm | sigma t_X mm (from truth) | sigma r_X mrad "
      "(solver) |\n"
      "|---|---|---|---|---|---|\n",
      trials);
  for (auto mode : {calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand}) {
    std::vector<double> sig[2], err[2], pred[2], rot[2], ratio;
    for (int t = 0; t < trials; ++t) {
      sim::CalibSetOptions o;
      o.mode = mode;
      o.n_views = 6;
      o.camera_pose_by_pnp = true, o.pixel_noise_px = 0.3;
      o.seed = 7000 + static_cast<std::uint64_t>(t);
      const sim::CalibSet set = sim::generateCalibSet(o);
      calib::HandEyeOptions ho;
      ho.mode = mode;
      const calib::HandEyeResult r6 = calib::solveHandEye(set.views, set.K, ho);
      if (!r6.ok) continue;
      calib::PosePlanOptions po;
      po.seed = o.seed;
      po = calib::workspaceAround(set.views, po);
      const auto candidates = calib::candidatePoses(mode, r6.X, r6.Y, set.K, set.board, po);
      if (candidates.size() < 8) continue;
      const auto suggested = calib::suggestNextPoses(set.views, r6, set.K, set.board, 4, po, candidates);
      std::mt19937_64 gen(o.seed);
      std::vector<calib::PlannedPose> random;
      std::vector<size_t> idx(candidates.size());
      for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
      std::shuffle(idx.begin(), idx.end(), gen);
      for (int k = 0; k < 4; ++k) random.push_back(candidates[idx[static_cast<size_t>(k)]]);
      double sigma_pair[2] = {0, 0};
      bool ok = true;
      for (int which = 0; which < 2; ++which) {
        const auto& added = which == 0 ? suggested : random;
        std::vector<calib::HandEyeView> views = set.views;
        std::vector<Pose> poses = set.T_base_gripper_true;
        for (size_t k = 0; k < added.size(); ++k) {
          views.push_back(sim::observeCalibView(set, added[k].T_base_gripper, o, o.seed * 31 + k + 100 * which,
                                                "added_" + std::to_string(k)));
          poses.push_back(added[k].T_base_gripper);
        }
        const calib::HandEyeResult r = calib::solveHandEye(views, set.K, ho);
        if (!r.ok) {
          ok = false;
          break;
        }
        Eigen::Vector3d st, sr;
        calib::predictedSigmas(mode, set.X_true, set.Y_true, set.K, set.board, poses, {0.001, 0, 0.001, 0.3}, &st, &sr);
        sigma_pair[which] = r.sigma_translation_m.norm();
        sig[which].push_back(r.sigma_translation_m.norm() * 1000);
        err[which].push_back(calib::translationError(r.X, set.X_true) * 1000);
        pred[which].push_back(st.norm() * 1000);
        rot[which].push_back(r.sigma_rotation_rad.norm() * 1000);
      }
      if (ok) ratio.push_back(sigma_pair[0] / sigma_pair[1]);
    }
    const char* names[2] = {"suggested", "random feasible"};
    for (int which = 0; which < 2; ++which)
      std::printf("| %s | %s | %.3f | %.3f | %.3f | %.3f |\n", calib::toString(mode).c_str(), names[which],
                  pct(sig[which], 0.5), pct(err[which], 0.5), pct(pred[which], 0.5), pct(rot[which], 0.5));
    std::printf("| %s | suggested / random, paired median of the solver's sigma t_X | %.3f | | | |\n",
                calib::toString(mode).c_str(), pct(ratio, 0.5));
  }
}

}  // namespace

int main(int argc, char** argv) {
  int trials = 100, image_trials = 10;
  CLI::App app{
      "Hand-eye benchmark: Pomona against OpenCV's five closed-form methods and the Cramér–Rao bound (markdown on "
      "stdout)"};
  app.add_option("--trials", trials, "Sets per pose-level row")->check(CLI::Range(1, 100000))->capture_default_str();
  app.add_option("--image-trials", image_trials, "Sets per image row (0: none)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  int suggest_trials = 50;
  std::string only;
  app.add_option("--only", only,
                 "Run only the rows whose noise label contains this text (\"images\" for the image rows)");
  app.add_option("--suggest-trials", suggest_trials, "Sets per mode for the next-pose suggestion (0: none)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::printf(
      "# Hand-eye benchmark\n\n%d trials per pose row, %d per image row, 10 poses, 9x6 board of 30 mm squares, "
      "realsense-d415 intrinsics. Errors of X (T_gripper_camera or T_base_camera); \"/ park\": median rotation / "
      "translation error over Park's (each method fixed on every set). Cramér–Rao bound: 50 draws per trial from "
      "N(0, bound of that trial's set).\n\n"
      "| noise | mode | method | rot median deg | rot p95 deg | trans median mm | trans p95 mm | / park (rot / trans) "
      "| 3σ coverage |\n"
      "|---|---|---|---|---|---|---|---|---|\n",
      trials, image_trials);
  const std::vector<Regime> regimes = {
      {"OpenCV test 0.5x", 0.0005, 0.0005, 0.001, 0.0025, 0, false},
      {"OpenCV test 1x", 0.001, 0.001, 0.002, 0.005, 0, false},
      {"OpenCV test 2x", 0.002, 0.002, 0.004, 0.01, 0, false},
      {"typical robot 1 mrad / 1 mm, PnP 0.3 px", 0.001, 0.001, 0, 0, 0.3, true},
      {"cobot 0.5 mrad / 2 mm, PnP 0.3 px", 0.0005, 0.002, 0, 0, 0.3, true},
      {"accurate robot 0.1 mrad / 0.1 mm, PnP 0.3 px", 0.0001, 0.0001, 0, 0, 0.3, true},
      {"accurate robot 0.1 mrad / 0.1 mm, PnP 0.1 px", 0.0001, 0.0001, 0, 0, 0.1, true},
  };
  for (const Regime& g : regimes)
    if (g.label.find(only) != std::string::npos) runRegime(g, trials);
  if (std::string("images, grey noise 3, robot 1 mrad / 1 mm").find(only) == std::string::npos) image_trials = 0;
  // Image-level: board images rendered, corners detected, PnP; robot noise 1x.
  for (auto mode : {calib::HandEyeMode::eye_in_hand, calib::HandEyeMode::eye_to_hand}) {
    if (image_trials == 0) break;
    Row row;
    int lost = 0;
    for (int t = 0; t < image_trials; ++t) {
      sim::CalibSetOptions o;
      o.mode = mode;
      o.camera_rotation_noise_rad = 0, o.camera_translation_noise_m = 0;
      o.seed = 9000 + static_cast<std::uint64_t>(t);
      sim::CalibSet set = sim::generateCalibSet(o);
      std::vector<calib::HandEyeView> views;
      sim::CalibSet seen = set;  // the views whose board was found, for the bound
      seen.T_base_gripper_true.clear(), seen.T_camera_board_true.clear();
      double sq = 0;
      size_t n_corners = 0;
      for (size_t v = 0; v < set.views.size(); ++v) {
        const ColorImage im = sim::renderBoardImage(set.K, set.board, set.T_camera_board_true[v], 3.0, 100 * t + v);
        const calib::BoardObservation ob = calib::detectBoard(im, set.board, set.K);
        if (!ob.found) {
          ++lost;
          continue;
        }
        calib::HandEyeView view = set.views[v];
        seen.T_base_gripper_true.push_back(set.T_base_gripper_true[v]);
        seen.T_camera_board_true.push_back(set.T_camera_board_true[v]);
        for (size_t i = 0; i < ob.corners_px.size(); ++i)  // detection error against the true projection
          sq += (ob.corners_px[i] - set.K.project(set.T_camera_board_true[v] * set.board.objectPoints()[i]))
                    .squaredNorm(),
              ++n_corners;
        view.corners_px = ob.corners_px;
        view.T_camera_board = ob.T_camera_board;
        views.push_back(view);
      }
      set.views = views;
      addTrial(set, &row);
      // Bound: PnP covariance from the measured corner noise (per coordinate) of this trial.
      const double sigma_px = std::sqrt(sq / std::max<size_t>(1, 2 * n_corners));
      std::vector<Eigen::Matrix<double, 6, 6>> cam_cov;
      for (const auto& C : seen.T_camera_board_true)
        cam_cov.push_back(bench::pnpCovariance(set.K, C, set.board.objectPoints(), sigma_px));
      addBound(seen, {o.robot_rotation_noise_rad, o.robot_translation_noise_m, 0, 0}, o.seed, &row, cam_cov);
    }
    if (image_trials > 0) print("images, grey noise 3, robot 1 mrad / 1 mm", calib::toString(mode).c_str(), row);
    if (lost) std::printf("| | | (%d board views not found) | | | | | | |\n", lost);
  }
  std::printf(
      "\n## Summary: Pomona's median error over Park's and over the bound\n\n"
      "| noise | mode | rot / park | trans / park | rot / bound | trans / bound | 3σ coverage "
      "|\n|---|---|---|---|---|---|---|\n");
  for (const Summary& m : g_summary)
    std::printf("| %s | %s | %.3f | %.3f | %.3f | %.3f | %.1f %% |\n", m.label.c_str(), m.mode.c_str(), m.rot_vs_park,
                m.trans_vs_park, m.rot_vs_bound, m.trans_vs_bound, m.coverage);
  if (suggest_trials > 0) runSuggestion(suggest_trials);
  return 0;
}
