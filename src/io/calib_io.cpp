#include "pomona/io/calib_io.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>

#include "util/input_file.hpp"
#include "io/yaml_file.hpp"
#include "pomona/error.hpp"
#include "pomona/pose.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

std::vector<RobotPose> readPosesCsv(const std::string& path, const InputLimits& limits,
                                    const PoseFileReading& reading) {
  if (!(reading.unit_m > 0) || !std::isfinite(reading.unit_m))
    throw Error(path + ": the pose unit must be a positive number of metres");
  util::requireInputFile(path, "poses file");
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open poses file");
  std::string line;
  if (!std::getline(in, line)) throw Error(path + ": empty file (expected header image,tx,ty,tz,qx,qy,qz,qw)");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::string header;
  for (char c : line)
    if (c != ' ') header += c;
  bool wxyz = reading.quaternion_wxyz;
  if (header == "image,tx,ty,tz,qw,qx,qy,qz")
    wxyz = true;  // the header names the order
  else if (header != "image,tx,ty,tz,qx,qy,qz,qw")
    throw Error(path + ":1: header is '" + line +
                "', expected image,tx,ty,tz,qx,qy,qz,qw (or image,tx,ty,tz,qw,qx,qy,qz)");
  std::vector<RobotPose> out;
  std::set<std::string> names;
  for (int n = 2; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (f.size() != 8)
      throw Error(where + "expected 8 fields (image,tx,ty,tz,qx,qy,qz,qw), got " + std::to_string(f.size()));
    double v[7];
    for (int k = 0; k < 7; ++k) {
      try {
        size_t used = 0;
        v[k] = std::stod(f[static_cast<size_t>(k + 1)], &used);
        if (f[static_cast<size_t>(k + 1)].find_first_not_of(" \t", used) != std::string::npos)
          throw std::invalid_argument("trailing");
      } catch (const std::exception&) {
        throw Error(where + "field " + std::to_string(k + 2) + " ('" + f[static_cast<size_t>(k + 1)] +
                    "') is not a number");
      }
      if (!std::isfinite(v[k])) throw Error(where + "field " + std::to_string(k + 2) + " is not finite");
    }
    // Eigen's constructor takes w, x, y, z.
    const Eigen::Quaterniond q =
        wxyz ? Eigen::Quaterniond(v[3], v[4], v[5], v[6]) : Eigen::Quaterniond(v[6], v[3], v[4], v[5]);
    if (std::abs(q.norm() - 1) > 1e-3)
      throw Error(where + "quaternion (" + (wxyz ? "w x y z" : "x y z w") + ") has norm " + std::to_string(q.norm()) +
                  ", expected 1");
    for (int k = 0; k < 3; ++k) v[k] *= reading.unit_m;
    const double t_norm = Eigen::Vector3d(v[0], v[1], v[2]).norm();
    if (t_norm > limits.max_pose_translation_m)
      throw Error(where + "translation " + std::to_string(t_norm) + " m is beyond the limit of " +
                  std::to_string(limits.max_pose_translation_m) +
                  " m (tx ty tz are metres: millimetres given? then --poses-unit mm)");
    RobotPose p;
    p.image = f[0];
    p.line = n;
    p.T_base_gripper.linear() = q.normalized().toRotationMatrix();
    p.T_base_gripper.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    if (reading.inverted) p.T_base_gripper = p.T_base_gripper.inverse();
    if (!names.insert(p.image).second) throw Error(where + "image '" + p.image + "' appears twice");
    for (const auto& o : out)
      if ((o.T_base_gripper.matrix() - p.T_base_gripper.matrix()).cwiseAbs().maxCoeff() < 1e-9)
        throw Error(where + "pose duplicates row " + std::to_string(o.line) + " (" + o.image + ")");
    out.push_back(p);
  }
  if (out.empty()) throw Error(path + ": no pose rows");
  // One row in other units (millimetres among metres) sits orders of magnitude away from the
  // others; a real pose set spans at most a few times its typical reach.
  if (out.size() >= 3) {
    std::vector<double> norms;
    for (const auto& p : out) norms.push_back(p.T_base_gripper.translation().norm());
    std::vector<double> sorted = norms;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (size_t i = 0; i < out.size(); ++i)
      if (median > 0 && norms[i] > 50 * median && norms[i] > 1.0)
        throw Error(path + ":" + std::to_string(out[i].line) + ": translation " + std::to_string(norms[i]) + " m is " +
                    std::to_string(std::lround(std::min(norms[i] / median, 1e9))) + "x the median of the rows (" +
                    std::to_string(median) + " m): is this row in millimetres?");
  }
  return out;
}

namespace {

cv::Mat toMat(const Pose& T) {
  cv::Mat m(4, 4, CV_64F);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.at<double>(r, c) = T.matrix()(r, c);
  return m;
}

void writeHandEye(cv::FileStorage& fs, const calib::HandEyeResult& r) {
  const bool in_hand = r.mode == calib::HandEyeMode::eye_in_hand;
  fs << "mode" << calib::toString(r.mode);
  fs << (in_hand ? "T_gripper_camera" : "T_base_camera") << toMat(r.X);
  fs << (in_hand ? "T_base_board" : "T_gripper_board") << toMat(r.Y);
  const Eigen::Quaterniond q(r.X.linear());
  fs << "translation_m" << std::vector<double>{r.X.translation().x(), r.X.translation().y(), r.X.translation().z()};
  fs << "quaternion_xyzw" << std::vector<double>{q.x(), q.y(), q.z(), q.w()};
  fs << "sigma_rotation_rad"
     << std::vector<double>{r.sigma_rotation_rad.x(), r.sigma_rotation_rad.y(), r.sigma_rotation_rad.z()};
  fs << "sigma_translation_m"
     << std::vector<double>{r.sigma_translation_m.x(), r.sigma_translation_m.y(), r.sigma_translation_m.z()};
  fs << "rms_reprojection_px" << r.rms_reprojection_px;
  fs << "views_used" << r.views_used;
  // What the residuals say about the inputs (pose objective): per axis, 1 sigma.
  fs << "estimated_noise"
     << "{"
     << "robot_rotation_rad" << r.noise.robot_rotation_rad << "camera_rotation_rad" << r.noise.camera_rotation_rad
     << "translation_m" << r.noise.translation_m << "corner_px" << r.noise.corner_px << "}";
  fs << "warnings"
     << "[";
  for (const auto& w : r.warnings) fs << w;
  fs << "]";
  fs << "views"
     << "[";
  for (const auto& v : r.views)
    fs << "{"
       << "name" << v.name << "rms_px" << v.rms_px << "used" << int(v.used) << "}";
  fs << "]";
}

}  // namespace

std::string posesCsvRow(const RobotPose& p) {
  const Eigen::Quaterniond q(p.T_base_gripper.linear());
  const Eigen::Vector3d t = p.T_base_gripper.translation();
  std::ostringstream row;
  row << std::setprecision(10) << p.image << "," << t.x() << "," << t.y() << "," << t.z() << "," << q.x() << ","
      << q.y() << "," << q.z() << "," << q.w();
  return row.str();
}

void writePosesCsv(const std::string& path, const std::vector<RobotPose>& poses) {
  std::string csv = "image,tx,ty,tz,qx,qy,qz,qw\n";
  for (const RobotPose& p : poses) csv += posesCsvRow(p) + "\n";
  writeTextFileAtomically(path, csv, "poses file");
}

void writeHandEyeYaml(const std::string& path, const calib::HandEyeResult& r) {
  if (!r.X.matrix().allFinite() || !r.Y.matrix().allFinite() || !r.covariance.allFinite() ||
      !std::isfinite(r.rms_reprojection_px))
    throw Error(path + ": refusing to write a hand-eye result with non-finite values");
  writeFileAtomically(path, [&](const std::string& tmp) {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw Error(path + ": cannot write");
    writeHandEye(fs, r);
    fs.release();
  });
}

HandEyeFile readHandEyeYaml(const std::string& path) {
  cv::FileStorage fs = detail::openYamlForReading(path, "hand-eye file");
  HandEyeFile h;
  if (fs["mode"].empty() || !fs["mode"].isString()) throw Error(path + ": missing 'mode' (eye_in_hand | eye_to_hand)");
  h.mode = calib::parseHandEyeMode(static_cast<std::string>(fs["mode"]));
  const bool in_hand = h.mode == calib::HandEyeMode::eye_in_hand;
  auto rigid = [&](const char* key) {
    const cv::Mat m = detail::readSmallMatrix(fs[key], path, key, 4, 4);
    Pose T = Pose::Identity();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m.at<double>(r, c);
    std::string why;
    if (!isRigid(T, &why, 1e-4)) throw Error(path + ": '" + key + "' is not a rigid transform (" + why + ")");
    return T;
  };
  h.T = rigid(in_hand ? "T_gripper_camera" : "T_base_camera");
  const char* board_key = in_hand ? "T_base_board" : "T_gripper_board";
  if (!fs[board_key].empty()) {
    h.T_board = rigid(board_key);
    h.has_board = true;
  }
  if (!fs["rms_reprojection_px"].empty()) {
    if (!fs["rms_reprojection_px"].isReal() && !fs["rms_reprojection_px"].isInt())
      throw Error(path + ": 'rms_reprojection_px' must be a number");
    h.rms_reprojection_px = static_cast<double>(fs["rms_reprojection_px"]);
    if (!(h.rms_reprojection_px >= 0) || !std::isfinite(h.rms_reprojection_px))
      throw Error(path + ": 'rms_reprojection_px' must be a finite number >= 0");
  }
  return h;
}

}  // namespace pomona::io
