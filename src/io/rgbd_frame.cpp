#include "pomona/io/rgbd_frame.hpp"

#include <cmath>
#include <cstring>
#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "io/yaml_file.hpp"
#include "pomona/error.hpp"

namespace fs = std::filesystem;

namespace pomona::io {
namespace {

void requireFile(const std::string& path, const char* what) {
  if (!fs::exists(path)) throw Error(path + ": " + what + " not found");
  if (!fs::is_regular_file(path)) throw Error(path + ": " + what + " is not a regular file");
}

double readNumber(const cv::FileStorage& fs, const std::string& path, const char* key, bool required,
                  double fallback) {
  const cv::FileNode node = fs[key];
  if (node.empty()) {
    if (required) throw Error(path + ": field '" + key + "' is missing (expected a number)");
    return fallback;
  }
  if (!node.isReal() && !node.isInt())
    throw Error(path + ": field '" + key + "' must be a number");
  return static_cast<double>(node);
}

}  // namespace

CameraFile readIntrinsicsYaml(const std::string& path) {
  cv::FileStorage fs = detail::openYamlForReading(path, "intrinsics file");
  CameraFile out;
  try {
    Intrinsics& K = out.intrinsics;
    const double w = readNumber(fs, path, "width", true, 0), h = readNumber(fs, path, "height", true, 0);
    if (w != std::floor(w) || h != std::floor(h)) throw Error(path + ": width/height must be integers");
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
        cv::Mat m;
        dist >> m;
        m.reshape(1, 1).convertTo(m, CV_64F);
        d.assign(m.begin<double>(), m.end<double>());
      }
      if (d.size() != 5 && d.size() != 4)
        throw Error(path + ": field 'distortion' must have 4 or 5 values (k1 k2 p1 p2 [k3]), got " +
                    std::to_string(d.size()));
      for (size_t i = 0; i < d.size(); ++i) K.distortion[i] = d[i];
    }
    const cv::FileNode model = fs["model"];
    if (!model.empty() && model.isString()) out.model = static_cast<std::string>(model);
  } catch (const cv::Exception& e) {
    throw Error(path + ": malformed field (" + e.msg + ")");
  }
  std::string why;
  if (!out.intrinsics.IsValid(&why)) throw Error(path + ": " + why);
  if (!(out.depth_scale > 0) || !std::isfinite(out.depth_scale))
    throw Error(path + ": field 'depth_scale' must be positive (metres per depth unit)");
  return out;
}

void writeIntrinsicsYaml(const std::string& path, const Intrinsics& K, double depth_scale,
                         const std::string& model) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  if (!fs.isOpened()) throw Error(path + ": cannot be opened for writing");
  if (!model.empty()) fs << "model" << model;
  fs << "width" << K.width << "height" << K.height;
  fs << "fx" << K.fx << "fy" << K.fy << "cx" << K.cx << "cy" << K.cy;
  fs << "depth_scale" << depth_scale;
  if (K.hasDistortion()) {
    fs << "distortion" << "[";
    for (double d : K.distortion) fs << d;
    fs << "]";
  }
}

ColorImage readColorImage(const std::string& path) {
  requireFile(path, "colour image");
  cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (m.empty()) throw Error(path + ": cannot be decoded as an image");
  if (m.depth() != CV_8U) throw Error(path + ": colour image must be 8-bit per channel");
  if (m.channels() == 1) {
    cv::Mat c;
    cv::merge(std::vector<cv::Mat>{m, m, m}, c);
    m = c;
  } else if (m.channels() == 4) {
    cv::Mat bgr(m.size(), CV_8UC3);
    int from_to[] = {0, 0, 1, 1, 2, 2};
    cv::mixChannels(&m, 1, &bgr, 1, from_to, 3);
    m = bgr;
  } else if (m.channels() != 3) {
    throw Error(path + ": colour image must have 1, 3 or 4 channels");
  }
  ColorImage img;
  img.width = m.cols;
  img.height = m.rows;
  img.bgr.resize(static_cast<size_t>(m.cols) * m.rows * 3);
  for (int y = 0; y < m.rows; ++y) std::memcpy(img.at(0, y), m.ptr<std::uint8_t>(y), static_cast<size_t>(m.cols) * 3);
  return img;
}

void writeColorImage(const std::string& path, const ColorImage& image) {
  if (image.empty()) throw Error(path + ": refusing to write an empty colour image");
  cv::Mat m(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data()));
  if (!cv::imwrite(path, m)) throw Error(path + ": cannot write image");
}

DepthImage readDepthPng(const std::string& path, double scale_m) {
  requireFile(path, "depth image");
  cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (m.empty()) throw Error(path + ": cannot be decoded as an image");
  if (m.depth() != CV_16U || m.channels() != 1)
    throw Error(path + ": depth image must be 16-bit unsigned single-channel (got " +
                std::to_string(m.elemSize1() * 8) + "-bit, " + std::to_string(m.channels()) + " channel(s))");
  DepthImage d;
  d.width = m.cols;
  d.height = m.rows;
  d.scale_m = scale_m;
  d.raw.resize(static_cast<size_t>(m.cols) * m.rows);
  for (int y = 0; y < m.rows; ++y)
    std::memcpy(&d.raw[static_cast<size_t>(y) * m.cols], m.ptr<std::uint16_t>(y), sizeof(std::uint16_t) * m.cols);
  return d;
}

void writeDepthPng(const std::string& path, const DepthImage& depth) {
  if (depth.empty()) throw Error(path + ": refusing to write an empty depth image");
  cv::Mat m(depth.height, depth.width, CV_16UC1, const_cast<std::uint16_t*>(depth.raw.data()));
  if (!cv::imwrite(path, m)) throw Error(path + ": cannot write depth image");
}

Frame readFrameDir(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error(dir + ": not a directory (expected an RGB-D frame directory)");
  Frame f;
  f.source = dir;
  const fs::path d(dir);
  std::string color = (d / "color.png").string();
  if (!fs::exists(color) && fs::exists(d / "color.jpg")) color = (d / "color.jpg").string();
  const CameraFile cam = readIntrinsicsYaml((d / "intrinsics.yaml").string());
  f.intrinsics = cam.intrinsics;
  f.color = readColorImage(color);
  f.depth = readDepthPng((d / "depth.png").string(), cam.depth_scale);
  const Intrinsics& K = f.intrinsics;
  if (f.color.width != K.width || f.color.height != K.height)
    throw Error(color + ": size " + std::to_string(f.color.width) + "x" + std::to_string(f.color.height) +
                " does not match intrinsics.yaml (" + std::to_string(K.width) + "x" + std::to_string(K.height) + ")");
  if (f.depth.width != K.width || f.depth.height != K.height)
    throw Error((d / "depth.png").string() + ": size " + std::to_string(f.depth.width) + "x" +
                std::to_string(f.depth.height) + " does not match intrinsics.yaml (" + std::to_string(K.width) +
                "x" + std::to_string(K.height) + ")");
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
