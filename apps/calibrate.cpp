// pomona calibrate handeye | camera: install-time calibration from board images.
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.hpp"
#include "pomona/calib/board.hpp"
#include "pomona/calib/hand_eye.hpp"
#include "pomona/calib/hand_eye_diagnosis.hpp"
#include "pomona/error.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/rgbd_frame.hpp"

namespace pomona::app {

namespace {

// Per-view reprojection RMS as a bar chart (rejected views in red), with the overall RMS line.
void writeResidualPlot(const std::string& path, const calib::HandEyeResult& r) {
  const int bar = 36, h = 300, margin = 40, w = margin * 2 + bar * static_cast<int>(r.views.size());
  cv::Mat img(h, std::max(w, 320), CV_8UC3, cv::Scalar(255, 255, 255));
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
  cv::line(img, {margin, ypx(r.rms_reprojection_px)}, {img.cols - margin, ypx(r.rms_reprojection_px)}, cv::Scalar(0, 150, 0), 1);
  char title[160];
  std::snprintf(title, sizeof title, "RMS per view, px (line: all, %.2f)", r.rms_reprojection_px);
  cv::putText(img, title, {margin, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  io::writeFileAtomically(path, [&](const std::string& tmp) {
    if (!cv::imwrite(tmp, img)) throw Error(path + ": cannot write the residual plot (a .png name?)");
  });
}

// Board detection that fails fast: when the first `probe` images all miss the board, the board
// definition is almost surely wrong (each miss can take seconds), so stop and say so.
class BoardFinder {
 public:
  BoardFinder(const calib::BoardDefinition& board, const std::string& board_path) : board_(board), path_(board_path) {}
  calib::BoardObservation find(const ColorImage& im, const Intrinsics& K) {
    calib::BoardObservation ob = calib::detectBoard(im, board_, K);
    ++tried_;
    found_ += ob.found;
    if (!found_ && tried_ == kProbe)
      throw Error("board " + std::to_string(board_.cols) + "x" + std::to_string(board_.rows) + " (" + board_.type +
                  ", " + path_ + ") not found in the first " + std::to_string(kProbe) +
                  " images; is the inner-corner count right? (cols x rows count inner corners, not squares)");
    return ob;
  }

 private:
  static constexpr int kProbe = 3;
  const calib::BoardDefinition& board_;
  std::string path_;
  int tried_ = 0, found_ = 0;
};

}  // namespace

void addCalibrate(CLI::App& app, Runner& run) {
  CLI::App* cal = app.add_subcommand("calibrate", "Calibrate the camera or the camera-to-arm transform");
  cal->require_subcommand(1);
  struct Args {
    std::string images, poses, board, intrinsics, mode = "eye-in-hand", out;
    std::string objective = "pose";
    std::string plot;
    bool poses_inverted = false, force = false;
    std::string quaternion_order = "xyzw", poses_unit = "m";
  };
  auto a = std::make_shared<Args>();
  CLI::App* he = cal->add_subcommand("handeye", "Hand-eye calibration (eye-in-hand or eye-to-hand) from board images and robot poses");
  he->add_option("--images", a->images, "Directory of board images named in the poses CSV")->required();
  he->add_option("--poses", a->poses, "Robot poses CSV: image,tx,ty,tz,qx,qy,qz,qw (T_base_gripper, metres)")->required();
  he->add_option("--board", a->board, "Board YAML: type, cols, rows (inner corners), square_m")->required();
  he->add_option("--intrinsics", a->intrinsics, "Camera intrinsics YAML")->required();
  he->add_option("--mode", a->mode, "eye-in-hand or eye-to-hand")->required();
  he->add_option("--objective", a->objective, "pose (default) or reprojection")->capture_default_str();
  he->add_option("--out", a->out, "Result YAML")->required();
  he->add_option("--plot", a->plot, "Write a per-view residual bar chart (PNG)");
  he->add_flag("--poses-inverted", a->poses_inverted, "The CSV rows are T_gripper_base (the inverse of what is expected)");
  he->add_option("--quaternion-order", a->quaternion_order, "Order of the four quaternion columns: xyzw or wxyz")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))
      ->capture_default_str();
  he->add_option("--poses-unit", a->poses_unit, "Unit of the pose translations: m or mm")
      ->check(CLI::IsMember({"m", "mm"}))
      ->capture_default_str();
  he->add_flag("--force", a->force, "Write the result even when the data contradict it (implausible noise)");
  he->callback([a, &run] {
    run = [a] {
      namespace fs = std::filesystem;
      const auto files = listImages(a->images);
      std::vector<io::NamedPath> inputs = imageInputs(files);
      inputs.insert(inputs.end(), {{a->poses, "--poses file"}, {a->board, "--board file"}, {a->intrinsics, "--intrinsics file"}});
      io::checkOutputPaths(inputs, {{a->out, "--out"}, {a->plot, "--plot"}});
      const calib::BoardDefinition board = calib::readBoardYaml(a->board, inputLimits());
      const Intrinsics K = io::readIntrinsicsYaml(a->intrinsics).intrinsics;
      io::PoseFileReading reading;
      reading.inverted = a->poses_inverted;
      reading.quaternion_wxyz = a->quaternion_order == "wxyz";
      reading.unit_m = a->poses_unit == "mm" ? 1e-3 : 1.0;
      const auto poses = io::readPosesCsv(a->poses, inputLimits(), reading);
      if (files.size() != poses.size())
        throw Error(a->images + " has " + std::to_string(files.size()) + " images but " + a->poses + " has " +
                    std::to_string(poses.size()) + " pose rows: they must pair one to one");
      std::vector<calib::HandEyeView> views;
      std::vector<int> view_rows;  // pose row of each view, for the pairing-shift diagnosis
      std::vector<Pose> robot_poses;
      for (const auto& p : poses) robot_poses.push_back(p.T_base_gripper);
      int skipped = 0;
      BoardFinder finder(board, a->board);
      for (const auto& p : poses) {
        const fs::path img = fs::path(a->images) / p.image;
        std::error_code ec;
        if (!fs::exists(img, ec))
          throw Error(a->poses + ":" + std::to_string(p.line) + ": image '" + p.image + "' not found in " + a->images);
        const ColorImage im = io::readColorImage(img.string(), inputLimits());
        if (im.width != K.width || im.height != K.height)
          throw Error(img.string() + ": image is " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                      " but the intrinsics are " + std::to_string(K.width) + "x" + std::to_string(K.height));
        const calib::BoardObservation ob = finder.find(im, K);
        if (!ob.found) {
          std::cout << "  " << p.image << ": skipped (" << ob.reason << ")\n";
          ++skipped;
          continue;
        }
        calib::HandEyeView v;
        v.name = p.image;
        v.T_base_gripper = p.T_base_gripper;
        v.board_points = ob.object_points;
        v.corners_px = ob.corners_px;
        v.T_camera_board = ob.T_camera_board;
        views.push_back(v);
        view_rows.push_back(static_cast<int>(&p - poses.data()));
      }
      if (views.empty())
        throw Error("the " + std::to_string(board.cols) + "x" + std::to_string(board.rows) + " board was found in none of the " +
                    std::to_string(poses.size()) + " images (wrong board size in " + a->board + "?)");
      calib::HandEyeOptions o;
      o.mode = calib::parseHandEyeMode(a->mode);
      if (a->objective == "reprojection") o.objective = calib::HandEyeObjective::reprojection;
      else if (a->objective != "pose") throw Error("--objective must be pose or reprojection");
      const calib::HandEyeResult r = calib::solveHandEye(views, K, o);
      std::cout << std::fixed << std::setprecision(3) << "views: " << views.size() << " with the board, " << skipped
                << " without\n";
      if (r.solved)
        for (const auto& v : r.views) std::cout << "  " << v.name << ": RMS " << v.rms_px << " px" << (v.used ? "" : "  REJECTED") << "\n";
      for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
      // A fit the sensors cannot explain is a mistake in the inputs: say which, write nothing.
      if (r.solved) {
        const calib::HandEyeDiagnosis d = calib::diagnoseHandEye(views, K, o, r, robot_poses, view_rows);
        if (!d.plausible) {
          std::cout << "implausible fit: " << d.why << "\nreadings tried:\n" << std::setprecision(2);
          for (const auto& alt : d.alternatives) {
            std::cout << "  " << alt.description << ": ";
            if (alt.ok) std::cout << "RMS " << alt.rms_px << " px" << (alt.plausible ? "" : " (still implausible)") << "\n";
            else std::cout << "no solution\n";
          }
          if (!a->force) throw Error(d.message + " (nothing written; --force writes the result anyway)");
          std::cout << "warning: " << d.message << " (written anyway: --force)\n";
        }
      }
      if (!r.ok) throw Error("hand-eye calibration failed: " + r.reason);
      io::writeHandEyeYaml(a->out, r);
      if (!a->plot.empty()) writeResidualPlot(a->plot, r);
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
      std::cout << "result: " << a->out << "\n";
      return 0;
    };
  });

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
      const auto files = listImages(c->images);
      std::vector<io::NamedPath> inputs = imageInputs(files);
      inputs.push_back({c->board, "--board file"});
      io::checkOutputPaths(inputs, {{c->out, "--out"}});
      const calib::BoardDefinition board = calib::readBoardYaml(c->board, inputLimits());
      std::vector<std::vector<cv::Point3f>> obj;
      std::vector<std::vector<cv::Point2f>> img;
      int w = 0, h = 0;
      BoardFinder finder(board, c->board);
      for (const auto& f : files) {
        const ColorImage im = io::readColorImage(f, inputLimits());
        if (w && (im.width != w || im.height != h)) throw Error(f + ": image size differs from the first image");
        w = im.width, h = im.height;
        Intrinsics guess;
        guess.width = w, guess.height = h, guess.fx = guess.fy = w, guess.cx = w / 2.0, guess.cy = h / 2.0;
        const calib::BoardObservation ob = finder.find(im, guess);
        if (!ob.found) {
          std::cout << "  " << f << ": skipped (" << ob.reason << ")\n";
          continue;
        }
        obj.emplace_back();
        img.emplace_back();
        for (const auto& p : ob.object_points) obj.back().emplace_back(float(p.x()), float(p.y()), 0.f);
        for (const auto& q : ob.corners_px) img.back().emplace_back(float(q.x()), float(q.y()));
      }
      if (obj.size() < 3) throw Error(c->images + ": the board was found in " + std::to_string(obj.size()) + " images (need 3 or more)");
      cv::Mat Km, dist;
      std::vector<cv::Mat> rv, tv;
      const double rms = cv::calibrateCamera(obj, img, cv::Size(w, h), Km, dist, rv, tv);
      Intrinsics K;
      K.width = w, K.height = h;
      K.fx = Km.at<double>(0, 0), K.fy = Km.at<double>(1, 1), K.cx = Km.at<double>(0, 2), K.cy = Km.at<double>(1, 2);
      for (int k = 0; k < 5 && k < dist.cols * dist.rows; ++k) K.distortion[static_cast<size_t>(k)] = dist.at<double>(k);
      std::string why;
      if (!K.IsValid(&why) || !std::isfinite(rms))
        throw Error("camera calibration from " + c->images + " gave no usable intrinsics (" + why +
                    "): more views, covering the image corners, are needed");
      io::writeIntrinsicsYaml(c->out, K, 0.001);
      std::cout << std::fixed << std::setprecision(2) << obj.size() << " views, RMS " << rms << " px: fx " << K.fx << " fy "
                << K.fy << " cx " << K.cx << " cy " << K.cy << "\nresult: " << c->out << "\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
