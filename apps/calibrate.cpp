// pomona calibrate handeye | camera: install-time calibration from board images.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.hpp"
#include "pomona/io/frame_input.hpp"
#include "pomona/calib/board.hpp"
#include "pomona/io/board_images.hpp"
#include "pomona/io/board_yaml.hpp"
#include "pomona/calib/hand_eye.hpp"
#include "pomona/calib/hand_eye_check.hpp"
#include "pomona/calib/hand_eye_diagnosis.hpp"
#include "pomona/calib/hand_eye_planning.hpp"
#include "pomona/error.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/image_file.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::app {

namespace {

// Per-view reprojection RMS as a bar chart (rejected views in red), with the overall RMS line.
void writeResidualPlot(const std::string& path, const calib::HandEyeResult& r) {
  const int bar = 36, h = 300, margin = 40, w = margin * 2 + bar * static_cast<int>(r.views.size());
  ColorImage plot;  // drawn in place by OpenCV, written by io/image_file
  plot.width = std::max(w, 320), plot.height = h;
  plot.bgr.assign(static_cast<size_t>(plot.width) * plot.height * 3, 255);
  cv::Mat img(plot.height, plot.width, CV_8UC3, plot.bgr.data());
  double top = r.rms_reprojection_px;
  for (const auto& v : r.views) top = std::max(top, v.rms_px);
  top = std::max(top * 1.15, 1e-6);
  auto ypx = [&](double v) { return h - margin - static_cast<int>((h - 2 * margin) * v / top); };
  for (size_t i = 0; i < r.views.size(); ++i) {
    const int x = margin + bar * static_cast<int>(i);
    cv::rectangle(img, {x + 4, ypx(r.views[i].rms_px)}, {x + bar - 4, h - margin},
                  r.views[i].used ? cv::Scalar(180, 120, 40) : cv::Scalar(40, 40, 220), cv::FILLED);
    cv::putText(img, std::to_string(i), {x + 8, h - margin + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  }
  cv::line(img, {margin, ypx(r.rms_reprojection_px)}, {img.cols - margin, ypx(r.rms_reprojection_px)},
           cv::Scalar(0, 150, 0), 1);
  char title[160];
  std::snprintf(title, sizeof title, "RMS per view, px (line: all, %.2f)", r.rms_reprojection_px);
  cv::putText(img, title, {margin, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  io::writeColorImage(path, plot);
}

struct PoseFileArgs {
  std::string images, poses, board, intrinsics;
  bool poses_inverted = false;
  std::string quaternion_order = "xyzw", poses_unit = "m";
};

void addPoseFileOptions(CLI::App* cmd, PoseFileArgs& a) {
  cmd->add_option("--images", a.images, "Directory of board images named in the poses CSV")->required();
  cmd->add_option("--poses", a.poses, "Robot poses CSV: image,tx,ty,tz,qx,qy,qz,qw (T_base_gripper, metres)")
      ->required();
  cmd->add_option("--board", a.board, "Board YAML: type, cols, rows (inner corners), square_m")->required();
  cmd->add_option("--intrinsics", a.intrinsics, "Camera intrinsics YAML")->required();
  cmd->add_flag("--poses-inverted", a.poses_inverted,
                "The CSV rows are T_gripper_base (the inverse of what is expected)");
  cmd->add_option("--quaternion-order", a.quaternion_order, "Order of the four quaternion columns: xyzw or wxyz")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))
      ->capture_default_str();
  cmd->add_option("--poses-unit", a.poses_unit, "Unit of the pose translations: m or mm")
      ->check(CLI::IsMember({"m", "mm"}))
      ->capture_default_str();
}

// The board views of a hand-eye set, after checking that no output replaces an input; the
// images without the board are listed as they are skipped.
io::HandEyeImageSet loadHandEyeInputs(const PoseFileArgs& a, const std::vector<io::NamedPath>& outputs) {
  io::HandEyeImageFiles f{a.images, a.poses, a.board, a.intrinsics, {}};
  f.reading.inverted = a.poses_inverted;
  f.reading.quaternion_wxyz = a.quaternion_order == "wxyz";
  f.reading.unit_m = a.poses_unit == "mm" ? 1e-3 : 1.0;
  io::checkOutputPaths(io::inputFiles(f), outputs);
  io::HandEyeImageSet in = io::readHandEyeImageSet(f, inputLimits());
  for (const auto& s : in.skipped) std::cout << "  " << s.image << ": skipped (" << s.reason << ")\n";
  return in;
}

// "x,y,z[,rx,ry,rz]": translation in metres, rotation vector in radians.
// Comma-separated finite numbers; `form` says what was expected, for the error.
std::vector<double> parseNumberList(const std::string& text, const std::string& flag, const std::string& form) {
  std::vector<double> v;
  std::stringstream ss(text);
  for (std::string cell; std::getline(ss, cell, ',');) {
    try {
      size_t used = 0;
      v.push_back(std::stod(cell, &used));
      if (cell.find_first_not_of(" \t", used) != std::string::npos) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw Error(flag + ": '" + cell + "' is not a number (expected " + form + ")");
    }
    if (!std::isfinite(v.back())) throw Error(flag + ": values must be finite");
  }
  return v;
}

Pose parsePoseGuess(const std::string& text, const std::string& flag) {
  const std::vector<double> v = parseNumberList(text, flag, "x,y,z[,rx,ry,rz] in metres and radians");
  if (v.size() != 3 && v.size() != 6)
    throw Error(flag + ": expected 3 or 6 numbers (x,y,z[,rx,ry,rz]), got " + std::to_string(v.size()));
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  if (v.size() == 6) T.linear() = calib::rotationFromVector({v[3], v[4], v[5]});
  return T;
}

struct HandEyeArgs {
  PoseFileArgs files;
  std::string mode = "eye-in-hand", out;
  std::string objective = "pose";
  std::string plot;
  bool force = false;
  int suggest = 0;
};

// Prints the n poses suggestNextPoses finds, as poses-CSV rows with their predicted sigmas.
void printSuggestedPoses(const std::vector<calib::HandEyeView>& views, const calib::HandEyeResult& r,
                         const Intrinsics& K, const calib::BoardDefinition& board, int n) {
  const auto next = calib::suggestNextPoses(views, r, K, board, n);
  if (next.empty()) {
    std::cout << "no feasible next pose found near the given ones (board in view, gripper within 0.1 m of the "
                 "poses' box)\n";
  } else {
    std::cout << "next poses to add, best first (T_base_gripper: image,tx,ty,tz,qx,qy,qz,qw; metres), with the "
                 "sigma of X predicted once each and the ones above are added:\n";
    for (size_t k = 0; k < next.size(); ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "next_%02zu.png", k + 1);
      std::cout << io::posesCsvRow({name, next[k].T_base_gripper}) << "   # sigma t " << std::setprecision(2)
                << next[k].sigma_translation_m.norm() * 1000 << " mm, r " << std::setprecision(3)
                << next[k].sigma_rotation_rad.norm() * 180 / M_PI << " deg\n";
    }
  }
}

int runHandEye(const HandEyeArgs& a) {
  const io::HandEyeImageSet in = loadHandEyeInputs(a.files, {{a.out, "--out"}, {a.plot, "--plot"}});
  const auto& views = in.views;
  const Intrinsics& K = in.K;
  calib::HandEyeOptions o;
  o.mode = calib::parseHandEyeMode(a.mode);
  if (a.objective == "reprojection")
    o.objective = calib::HandEyeObjective::reprojection;
  else if (a.objective != "pose")
    throw Error("--objective must be pose or reprojection");
  const calib::HandEyeResult r = calib::solveHandEye(views, K, o);
  std::cout << std::fixed << std::setprecision(3) << "views: " << views.size() << " with the board, "
            << in.skipped.size() << " without\n";
  if (r.solved)
    for (const auto& v : r.views)
      std::cout << "  " << v.name << ": RMS " << v.rms_px << " px" << (v.used ? "" : "  REJECTED") << "\n";
  for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
  // A fit the sensors cannot explain is a mistake in the inputs: say which, write nothing.
  if (r.solved) {
    const calib::HandEyeDiagnosis d = calib::diagnoseHandEye(views, K, o, r, in.robot_poses, in.view_rows);
    if (!d.plausible) {
      std::cout << "implausible fit: " << d.why << "\nreadings tried:\n" << std::setprecision(2);
      for (const auto& alt : d.alternatives) {
        std::cout << "  " << alt.description << ": ";
        if (alt.ok)
          std::cout << "RMS " << alt.rms_px << " px" << (alt.plausible ? "" : " (still implausible)") << "\n";
        else
          std::cout << "no solution\n";
      }
      if (!a.force) throw Error(d.message + " (nothing written; --force writes the result anyway)");
      std::cout << "warning: " << d.message << " (written anyway: --force)\n";
    }
  }
  if (!r.ok) throw Error("hand-eye calibration failed: " + r.reason);
  io::writeHandEyeYaml(a.out, r);
  if (!a.plot.empty()) writeResidualPlot(a.plot, r);
  const Eigen::Vector3d t = r.X.translation() * 1000;
  std::cout << (o.mode == calib::HandEyeMode::eye_in_hand ? "T_gripper_camera" : "T_base_camera") << ": t = ["
            << std::setprecision(1) << t.x() << ", " << t.y() << ", " << t.z() << "] mm (sigma "
            << r.sigma_translation_m.norm() * 1000 << " mm), rotation sigma " << std::setprecision(3)
            << r.sigma_rotation_rad.norm() * 180 / M_PI << " deg, RMS " << r.rms_reprojection_px << " px, "
            << r.views_used << " views used\n";
  std::cout << std::setprecision(2) << "noise the residuals show (per axis): robot rotation "
            << r.noise.robot_rotation_rad * 180 / M_PI << " deg, board-pose rotation "
            << r.noise.camera_rotation_rad * 180 / M_PI << " deg, translation " << r.noise.translation_m * 1000
            << " mm, corners " << r.noise.corner_px << " px\n";
  std::cout << "result: " << a.out << "\n";
  if (a.suggest > 0) printSuggestedPoses(views, r, K, in.board, a.suggest);
  return 0;
}

void addHandEye(CLI::App* cal, Runner& run) {
  auto a = std::make_shared<HandEyeArgs>();
  CLI::App* he = cal->add_subcommand(
      "handeye", "Hand-eye calibration (eye-in-hand or eye-to-hand) from board images and robot poses");
  addPoseFileOptions(he, a->files);
  he->add_option("--mode", a->mode, "eye-in-hand or eye-to-hand")->required();
  he->add_option("--objective", a->objective, "pose (default) or reprojection")->capture_default_str();
  he->add_option("--out", a->out, "Result YAML")->required();
  he->add_option("--plot", a->plot, "Write a per-view residual bar chart (PNG)");
  he->add_flag("--force", a->force, "Write the result even when the data contradict it (implausible noise)");
  he->add_option("--suggest", a->suggest, "Also print the N robot poses that would shrink the uncertainty most")
      ->check(CLI::Range(0, 100));
  he->callback([a, &run] { run = [a] { return runHandEye(*a); }; });
}

void addPlan(CLI::App* cal, Runner& run) {
  // plan: a full set of poses for a new installation, from rough guesses of X and Y.
  struct PlanArgs {
    std::string board, intrinsics, mode, camera_guess, board_guess, workspace, out;
    int views = 12;
  };
  auto pa = std::make_shared<PlanArgs>();
  CLI::App* plan =
      cal->add_subcommand("plan", "Propose the robot poses of a new hand-eye set (the most informative views)");
  plan->add_option("--board", pa->board, "Board YAML")->required();
  plan->add_option("--intrinsics", pa->intrinsics, "Camera intrinsics YAML")->required();
  plan->add_option("--mode", pa->mode, "eye-in-hand or eye-to-hand")->required();
  plan->add_option("--camera-guess", pa->camera_guess,
                   "Rough camera pose x,y,z[,rx,ry,rz] (metres, rotation vector in radians): T_gripper_camera "
                   "(eye-in-hand) or T_base_camera (eye-to-hand)")
      ->required();
  plan->add_option("--board-guess", pa->board_guess,
                   "Rough board pose x,y,z[,rx,ry,rz]: T_base_board (eye-in-hand) or T_gripper_board (eye-to-hand)")
      ->required();
  plan->add_option("--workspace", pa->workspace,
                   "Gripper position box xmin,ymin,zmin,xmax,ymax,zmax (metres, base frame)")
      ->required();
  plan->add_option("--views", pa->views, "Number of poses")->check(CLI::Range(3, 100))->capture_default_str();
  plan->add_option("--out", pa->out, "Poses CSV to write (image,tx,ty,tz,qx,qy,qz,qw; images view_NN.png)")->required();
  plan->callback([pa, &run] {
    run = [pa] {
      io::checkOutputPaths({{pa->board, "--board file"}, {pa->intrinsics, "--intrinsics file"}}, {{pa->out, "--out"}});
      const calib::BoardDefinition board = io::readBoardYaml(pa->board, inputLimits());
      const Intrinsics K = io::readIntrinsicsYaml(pa->intrinsics).intrinsics;
      const calib::HandEyeMode mode = calib::parseHandEyeMode(pa->mode);
      const Pose X = parsePoseGuess(pa->camera_guess, "--camera-guess"),
                 Y = parsePoseGuess(pa->board_guess, "--board-guess");
      calib::PosePlanOptions po;
      {
        const std::vector<double> w =
            parseNumberList(pa->workspace, "--workspace", "xmin,ymin,zmin,xmax,ymax,zmax in metres");
        if (w.size() != 6) throw Error("--workspace: expected 6 numbers xmin,ymin,zmin,xmax,ymax,zmax");
        po.workspace_min = Eigen::Vector3d(w[0], w[1], w[2]);
        po.workspace_max = Eigen::Vector3d(w[3], w[4], w[5]);
        std::string why;
        if (!po.IsValid(&why)) throw Error("--workspace: " + why);
      }
      const auto poses = calib::planPoses(mode, X, Y, K, board, pa->views, {}, po);
      if (static_cast<int>(poses.size()) < pa->views)
        throw Error("only " + std::to_string(poses.size()) + " feasible poses found for " + std::to_string(pa->views) +
                    " views: is the board within 0.35-0.8 m of the camera inside the workspace? (check --workspace and "
                    "the guesses)");
      std::vector<io::RobotPose> rows;
      for (size_t k = 0; k < poses.size(); ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "view_%02zu.png", k);
        rows.push_back({name, poses[k].T_base_gripper, 0});
      }
      io::writePosesCsv(pa->out, rows);
      std::cout << std::fixed << std::setprecision(2) << poses.size() << " poses written to " << pa->out
                << "; predicted sigma of X with all of them (1 mrad / 1 mm robot, 0.3 px corners): "
                << poses.back().sigma_translation_m.norm() * 1000 << " mm, " << std::setprecision(3)
                << poses.back().sigma_rotation_rad.norm() * 180 / M_PI << " deg\n";
      return 0;
    };
  });
}

void addCheck(CLI::App* cal, Runner& run) {
  // check: is a stored calibration still right? Predict a fresh set of views through it.
  struct CheckArgs {
    PoseFileArgs files;
    std::string calibration;
    bool board_unmoved = false;
    double tolerance_px = 0;
  };
  auto ca = std::make_shared<CheckArgs>();
  CLI::App* check = cal->add_subcommand("check", "Check a stored hand-eye calibration against fresh board views");
  addPoseFileOptions(check, ca->files);
  check->add_option("--calibration", ca->calibration, "Hand-eye result YAML (from calibrate handeye)")->required();
  check->add_flag("--board-unmoved", ca->board_unmoved,
                  "The board is where it was at calibration: use its stored pose");
  check->add_option("--tolerance-px", ca->tolerance_px,
                    "Median prediction error that counts as drift (default: 3x the calibration's RMS, at least 2 px)");
  check->callback([ca, &run] {
    run = [ca] {
      io::checkOutputPaths({{ca->calibration, "--calibration file"}}, {});
      const io::HandEyeFile cal_file = io::readHandEyeYaml(ca->calibration);
      const io::HandEyeImageSet in = loadHandEyeInputs(ca->files, {});
      if (ca->board_unmoved && !cal_file.has_board)
        throw Error(ca->calibration + ": no stored board pose (T_base_board / T_gripper_board) for --board-unmoved");
      const calib::HandEyeCheck c = calib::checkHandEye(in.views, in.K, cal_file.mode, cal_file.T,
                                                        ca->board_unmoved ? &cal_file.T_board : nullptr);
      const double tol = ca->tolerance_px > 0 ? ca->tolerance_px : std::max(2.0, 3 * cal_file.rms_reprojection_px);
      std::cout << std::fixed << std::setprecision(2);
      for (const auto& v : c.views) std::cout << "  " << v.name << ": " << v.rms_px << " px, " << v.mean_mm << " mm\n";
      std::cout << "prediction error of " << ca->calibration << " on " << c.views.size() << " views ("
                << (c.board_refit ? "board pose re-estimated" : "stored board pose") << "): median " << c.median_rms_px
                << " px / " << c.median_mm << " mm, worst " << c.max_rms_px << " px; tolerance " << tol << " px\n";
      if (c.median_rms_px > tol) {
        std::cout
            << "DRIFT: the stored calibration no longer predicts the views (mount moved or knocked?): recalibrate\n";
        return 3;
      }
      std::cout << "OK: the stored calibration holds\n";
      return 0;
    };
  });
}

void addCamera(CLI::App* cal, Runner& run) {
  struct CamArgs {
    std::string images, board, out;
  };
  auto c = std::make_shared<CamArgs>();
  CLI::App* cam = cal->add_subcommand("camera", "Camera intrinsics (pinhole + k1 k2 p1 p2 k3) from board images");
  cam->add_option("--images", c->images, "Directory of board images")->required();
  cam->add_option("--board", c->board, "Board YAML")->required();
  cam->add_option("--out", c->out, "Intrinsics YAML to write")->required();
  cam->callback([c, &run] {
    run = [c] {
      const auto files = io::listImageFiles(c->images);
      std::vector<io::NamedPath> inputs = io::imageInputs(files);
      inputs.push_back({c->board, "--board file"});
      io::checkOutputPaths(inputs, {{c->out, "--out"}});
      const calib::BoardDefinition board = io::readBoardYaml(c->board, inputLimits());
      const io::CameraImagesCalibration cc = io::calibrateCameraFromImages(files, board, c->board, inputLimits());
      for (const auto& s : cc.skipped) std::cout << "  " << s.image << ": skipped (" << s.reason << ")\n";
      const Intrinsics& K = cc.calibration.intrinsics;
      io::writeIntrinsicsYaml(c->out, K, 0.001);
      std::cout << std::fixed << std::setprecision(2) << cc.calibration.n_views << " views, RMS "
                << cc.calibration.rms_px << " px: fx " << K.fx << " fy " << K.fy << " cx " << K.cx << " cy " << K.cy
                << "\nresult: " << c->out << "\n";
      return 0;
    };
  });
}

}  // namespace

void addCalibrate(CLI::App& app, Runner& run) {
  CLI::App* cal = app.add_subcommand("calibrate", "Calibrate the camera or the camera-to-arm transform");
  addCalibrateArm(cal, run);
  cal->require_subcommand(1);
  addHandEye(cal, run);
  addPlan(cal, run);
  addCheck(cal, run);
  addCamera(cal, run);
}

}  // namespace pomona::app
