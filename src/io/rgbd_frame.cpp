#include "pomona/io/rgbd_frame.hpp"

#include <cmath>
#include <filesystem>

#include <opencv2/core.hpp>

#include "util/input_file.hpp"
#include "io/yaml_file.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

namespace fs = std::filesystem;

namespace pomona::io {
namespace {

double readNumber(const cv::FileStorage& fs, const std::string& path, const char* key, bool required, double fallback) {
  const cv::FileNode node = fs[key];
  if (node.empty()) {
    if (required) throw Error(path + ": field '" + key + "' is missing (expected a number)");
    return fallback;
  }
  if (!node.isReal() && !node.isInt()) throw Error(path + ": field '" + key + "' must be a number");
  const double v = static_cast<double>(node);
  if (!std::isfinite(v)) throw Error(path + ": field '" + key + "' must be a finite number");
  return v;
}

}  // namespace

CameraFile readIntrinsicsYaml(const std::string& path) {
  cv::FileStorage fs = detail::openYamlForReading(path, "intrinsics file");
  CameraFile out;
  try {
    Intrinsics& K = out.intrinsics;
    const double w = readNumber(fs, path, "width", true, 0), h = readNumber(fs, path, "height", true, 0);
    if (w != std::floor(w) || h != std::floor(h) || !(w >= 1 && w <= 1e6 && h >= 1 && h <= 1e6))
      throw Error(path + ": width/height must be integers in 1..1000000 (pixels)");
    K.width = static_cast<int>(w);
    K.height = static_cast<int>(h);
    K.fx = readNumber(fs, path, "fx", true, 0);
    K.fy = readNumber(fs, path, "fy", true, 0);
    K.cx = readNumber(fs, path, "cx", true, 0);
    K.cy = readNumber(fs, path, "cy", true, 0);
    out.depth_scale = readNumber(fs, path, "depth_scale", false, 0.001);
    const cv::FileNode dist = fs["distortion"];
    if (!dist.empty()) {
      std::vector<double> d;
      if (dist.isSeq()) {
        for (const auto& n : dist) d.push_back(static_cast<double>(n));
      } else {
        const int n = dist.isMap() && dist["cols"].isInt() && static_cast<int>(dist["cols"]) == 4 ? 4 : 5;
        const cv::Mat m = detail::readSmallMatrix(dist, path, "distortion", 1, n);
        d.assign(m.begin<double>(), m.end<double>());
      }
      if (d.size() != 5 && d.size() != 4)
        throw Error(path + ": field 'distortion' must have 4 or 5 values (k1 k2 p1 p2 [k3]), got " +
                    std::to_string(d.size()));
      for (size_t i = 0; i < d.size(); ++i) K.distortion[i] = d[i];
    }
    const cv::FileNode model = fs["model"];
    if (!model.empty() && model.isString()) out.model = static_cast<std::string>(model);
    const cv::FileNode sensor = fs["sensor"];
    if (!sensor.empty()) {
      if (!sensor.isString())
        throw Error(path + ": field 'sensor' must be a string (one of: " + sensorPresetNames() + ")");
      out.sensor = static_cast<std::string>(sensor);
      if (!findSensorPreset(out.sensor))
        throw Error(path + ": field 'sensor' is '" + out.sensor.substr(0, 60) +
                    "', expected one of: " + sensorPresetNames());
    } else if (findSensorPreset(out.model)) {
      out.sensor = out.model;
    }
  } catch (const cv::Exception& e) {
    throw Error(path + ": malformed field (" + e.msg + ")");
  }
  std::string why;
  if (!out.intrinsics.IsValid(&why)) throw Error(path + ": " + why);
  if (!(out.depth_scale > 0) || !std::isfinite(out.depth_scale))
    throw Error(path + ": field 'depth_scale' must be positive (metres per depth unit)");
  return out;
}

void writeIntrinsicsYaml(const std::string& path, const Intrinsics& K, double depth_scale, const std::string& model) {
  writeFileAtomically(path, [&](const std::string& tmp) {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) throw Error(path + ": cannot be opened for writing");
    if (!model.empty()) fs << "model" << model;
    fs << "width" << K.width << "height" << K.height;
    fs << "fx" << K.fx << "fy" << K.fy << "cx" << K.cx << "cy" << K.cy;
    fs << "depth_scale" << depth_scale;
    if (K.hasDistortion()) {
      fs << "distortion"
         << "[";
      for (double d : K.distortion) fs << d;
      fs << "]";
    }
    fs.release();
  });
}
Frame readFrameDir(const std::string& dir, const InputLimits& limits) {
  util::requireInputDirectory(dir, "an RGB-D frame directory");
  Frame f;
  f.source = dir;
  const fs::path d(dir);
  std::string color = (d / "color.png").string();
  std::error_code ec;
  if (!fs::exists(color, ec) && fs::exists(d / "color.jpg", ec)) color = (d / "color.jpg").string();
  const CameraFile cam = readIntrinsicsYaml((d / "intrinsics.yaml").string());
  f.intrinsics = cam.intrinsics;
  f.sensor = cam.sensor;
  f.color = readColorImage(color, limits);
  f.depth = readDepthPng((d / "depth.png").string(), cam.depth_scale, limits);
  const Intrinsics& K = f.intrinsics;
  if (f.color.width != K.width || f.color.height != K.height)
    throw Error(color + ": size " + std::to_string(f.color.width) + "x" + std::to_string(f.color.height) +
                " does not match intrinsics.yaml (" + std::to_string(K.width) + "x" + std::to_string(K.height) + ")");
  if (f.depth.width != K.width || f.depth.height != K.height)
    throw Error((d / "depth.png").string() + ": size " + std::to_string(f.depth.width) + "x" +
                std::to_string(f.depth.height) + " does not match intrinsics.yaml (" + std::to_string(K.width) + "x" +
                std::to_string(K.height) + ")");
  return f;
}

void writeFrameDir(const std::string& dir, const Frame& frame, const std::string& model) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create directory (" + ec.message() + ")");
  const fs::path d(dir);
  writeColorImage((d / "color.png").string(), frame.color);
  writeDepthPng((d / "depth.png").string(), frame.depth);
  writeIntrinsicsYaml((d / "intrinsics.yaml").string(), frame.intrinsics, frame.depth.scale_m, model);
}

}  // namespace pomona::io
