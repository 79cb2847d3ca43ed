#include "pomona/sim/calib_set.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <opencv2/core.hpp>

#include "calib/charuco_board.hpp"
#include "pomona/error.hpp"
#include "pomona/sim/camera_model.hpp"
#include "util/rng.hpp"

namespace pomona::sim {

bool CalibSetOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (n_views < 1 || n_views > 500) return fail("n_views must be in 1..500");
  if (!(robot_rotation_noise_rad >= 0 && robot_translation_noise_m >= 0 && camera_rotation_noise_rad >= 0 &&
        camera_translation_noise_m >= 0 && pixel_noise_px >= 0))
    return fail("noise levels must be >= 0");
  std::string w;
  if (!board.IsValid(&w)) return fail("board: " + w);
  return true;
}

namespace {

using calib::rotationFromVector;

Pose perturb(const Pose& T, double sr, double st, Rng& rng) {
  Pose out = T;
  out.linear() = T.linear() * rotationFromVector({sr * rng.normal(), sr * rng.normal(), sr * rng.normal()});
  out.translation() += Eigen::Vector3d(st * rng.normal(), st * rng.normal(), st * rng.normal());
  return out;
}

// The view a camera and robot with o's noise report when the gripper is truly at B and the
// camera truly sees the board at C.
calib::HandEyeView noisyView(const CalibSet& set, const Pose& B, const Pose& C, const CalibSetOptions& o, Rng& rng,
                             const std::string& name) {
  const std::vector<Eigen::Vector3d> P = o.board.objectPoints();
  calib::HandEyeView view;
  view.name = name;
  view.T_base_gripper = perturb(B, o.robot_rotation_noise_rad, o.robot_translation_noise_m, rng);
  view.board_points = P;
  if (o.camera_pose_by_pnp) {
    for (const auto& p : P)
      view.corners_px.push_back(set.K.project(C * p) + o.pixel_noise_px * Eigen::Vector2d(rng.normal(), rng.normal()));
    if (!calib::estimateBoardPose(P, view.corners_px, set.K, &view.T_camera_board))
      throw Error("calibration set: PnP failed on a generated view (seed " + std::to_string(o.seed) + ")");
  } else {
    view.T_camera_board = perturb(C, o.camera_rotation_noise_rad, o.camera_translation_noise_m, rng);
    for (const auto& p : P)
      view.corners_px.push_back(set.K.project(view.T_camera_board * p) +
                                o.pixel_noise_px * Eigen::Vector2d(rng.normal(), rng.normal()));
  }
  return view;
}

}  // namespace

calib::HandEyeView observeCalibView(const CalibSet& set, const Pose& T_base_gripper, const CalibSetOptions& o,
                                    std::uint64_t seed, const std::string& name) {
  const Pose A = set.mode == calib::HandEyeMode::eye_in_hand ? Pose(T_base_gripper.inverse()) : T_base_gripper;
  const Pose C = set.X_true.inverse() * A * set.Y_true;
  Rng rng(seed);
  return noisyView(set, T_base_gripper, C, o, rng, name);
}

CalibSet generateCalibSet(const CalibSetOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("calibration set options: " + why);
  CalibSet set;
  set.mode = o.mode;
  set.K = cameraModel(o.camera).intrinsics;
  set.board = o.board;
  Rng rng(o.seed);
  // Unknowns, fixed per seed.
  set.X_true = Pose::Identity();
  set.Y_true = Pose::Identity();
  if (o.mode == calib::HandEyeMode::eye_in_hand) {
    set.X_true.linear() = rotationFromVector({rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3)});
    set.X_true.translation() =
        Eigen::Vector3d(rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06), rng.uniform(0.05, 0.12));
    set.Y_true.linear() = rotationFromVector({M_PI, 0, rng.uniform(-0.5, 0.5)});  // board face up on the table
    set.Y_true.translation() = Eigen::Vector3d(rng.uniform(0.4, 0.6), rng.uniform(-0.2, 0.2), 0.0);
  } else {
    set.X_true.linear() = rotationFromVector({rng.uniform(-0.3, 0.3), M_PI / 2 + rng.uniform(-0.2, 0.2), 0});
    set.X_true.translation() = Eigen::Vector3d(rng.uniform(1.0, 1.4), rng.uniform(-0.3, 0.3), rng.uniform(0.3, 0.6));
    set.Y_true.linear() = rotationFromVector({rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)});
    set.Y_true.translation() =
        Eigen::Vector3d(rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), rng.uniform(0.05, 0.1));
  }
  const std::vector<Eigen::Vector3d> P = o.board.objectPoints();
  const Eigen::Vector3d centre((o.board.cols - 1) * o.board.square_m / 2, (o.board.rows - 1) * o.board.square_m / 2, 0);
  for (int v = 0; v < o.n_views; ++v) {
    // A viewpoint: board 0.45-0.7 m away, off-centre a little, tilted 10-35 degrees.
    Pose C = Pose::Identity();
    for (int attempt = 0; attempt < 50; ++attempt) {
      const double tilt = rng.uniform(0.17, 0.6), az = rng.uniform(0, 2 * M_PI);
      C.linear() = rotationFromVector({tilt * std::cos(az), tilt * std::sin(az), rng.uniform(-0.5, 0.5)});
      const Eigen::Vector3d target(rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), rng.uniform(0.45, 0.7));
      C.translation() = target - C.linear() * centre;
      bool inside = true;  // every corner in the image with a margin
      for (const auto& p : P) {
        const Eigen::Vector3d q = C * p;
        const Eigen::Vector2d uv = set.K.project(q);
        inside &= q.z() > 0.1 && uv.x() > 20 && uv.y() > 20 && uv.x() < set.K.width - 20 && uv.y() < set.K.height - 20;
      }
      if (inside) break;
    }
    const Pose B = o.mode == calib::HandEyeMode::eye_in_hand ? set.Y_true * C.inverse() * set.X_true.inverse()
                                                             : set.X_true * C * set.Y_true.inverse();
    set.T_base_gripper_true.push_back(B);
    set.T_camera_board_true.push_back(C);
    char name[32];
    std::snprintf(name, sizeof name, "view_%02d.png", v);
    set.views.push_back(noisyView(set, B, C, o, rng, name));
  }
  return set;
}

ColorImage renderBoardImage(const Intrinsics& K, const calib::BoardDefinition& b, const Pose& T, double noise,
                            std::uint64_t seed) {
  ColorImage im;
  im.width = K.width, im.height = K.height;
  im.bgr.assign(static_cast<size_t>(K.width) * K.height * 3, 0);
  const Pose Tinv = T.inverse();
  const Eigen::Vector3d o = Tinv.translation();  // camera centre in the board frame
  Rng rng(seed);
  const double s = b.square_m;
  const double ppm = 4.0 / 0.001;  // ChArUco texture: 4 px per mm
  const cv::Mat tex = b.type == "charuco" ? calib::detail::drawBoardTexture(b, ppm) : cv::Mat();
  for (int y = 0; y < K.height; ++y)
    for (int x = 0; x < K.width; ++x) {
      double acc = 0;
      for (int sy = 0; sy < 2; ++sy)
        for (int sx = 0; sx < 2; ++sx) {
          const Eigen::Vector3d d = Tinv.linear() * K.ray({x - 0.25 + 0.5 * sx, y - 0.25 + 0.5 * sy});
          double g = 110;  // background
          if (std::abs(d.z()) > 1e-12) {
            const double t = -o.z() / d.z();
            if (t > 0) {
              const Eigen::Vector3d p = o + t * d;
              // Squares: (cols + 1) x (rows + 1), corner (0, 0) of the inner grid at the origin.
              const double u = p.x() / s + 1, v = p.y() / s + 1;
              if (u >= -0.5 && v >= -0.5 && u < b.cols + 1.5 && v < b.rows + 1.5) {
                g = 235;  // white border
                if (u >= 0 && v >= 0 && u < b.cols + 1 && v < b.rows + 1) {
                  if (!tex.empty()) {
                    const int tx = std::min(tex.cols - 1, static_cast<int>(u * s * ppm));
                    const int ty = std::min(tex.rows - 1, static_cast<int>(v * s * ppm));
                    g = 25 + (235 - 25) * tex.at<std::uint8_t>(ty, tx) / 255.0;
                  } else {
                    g = ((static_cast<int>(std::floor(u)) + static_cast<int>(std::floor(v))) % 2 == 0) ? 25 : 235;
                  }
                }
              }
            }
          }
          acc += g;
        }
      const double val = std::clamp(acc / 4 + noise * rng.normal(), 0.0, 255.0);
      std::uint8_t* px = im.at(x, y);
      px[0] = px[1] = px[2] = static_cast<std::uint8_t>(std::lround(val));
    }
  return im;
}

}  // namespace pomona::sim
