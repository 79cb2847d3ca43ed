#include "pomona/io/rgbd_frame.hpp"

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "util/input_file.hpp"
#include "io/yaml_file.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

namespace fs = std::filesystem;

namespace pomona::io {
namespace {

// The width and height an image file's header declares (PNG, JPEG, BMP), read before decoding so
// that a header claiming 100000 x 100000 is refused without allocating; false for other formats
// (they are checked after decoding, behind OpenCV's own limit).
bool declaredImageSize(const std::string& path, std::int64_t* w, std::int64_t* h) {
  std::ifstream in(path, std::ios::binary);
  std::array<unsigned char, 26> b{};
  if (!in.read(reinterpret_cast<char*>(b.data()), b.size())) return false;
  auto be32 = [&](size_t i) { return (std::int64_t(b[i]) << 24) | (b[i + 1] << 16) | (b[i + 2] << 8) | b[i + 3]; };
  auto le32 = [&](size_t i) {
    return static_cast<std::int32_t>(std::uint32_t(b[i]) | (std::uint32_t(b[i + 1]) << 8) |
                                     (std::uint32_t(b[i + 2]) << 16) | (std::uint32_t(b[i + 3]) << 24));
  };
  static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::memcmp(b.data(), png, 8) == 0) {
    *w = be32(16), *h = be32(20);
    return true;
  }
  if (b[0] == 'B' && b[1] == 'M') {
    *w = std::abs(std::int64_t(le32(18))), *h = std::abs(std::int64_t(le32(22)));
    return true;
  }
  if (b[0] == 0xFF && b[1] == 0xD8) {  // JPEG: walk the segments to the first start-of-frame
    in.clear();
    in.seekg(2);
    for (int segments = 0; segments < 1000; ++segments) {
      unsigned char m[4];
      if (!in.read(reinterpret_cast<char*>(m), 4) || m[0] != 0xFF) return false;
      const int marker = m[1], len = (m[2] << 8) | m[3];
      const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) {
        unsigned char f[5];
        if (!in.read(reinterpret_cast<char*>(f), 5)) return false;
        *h = (f[1] << 8) | f[2], *w = (f[3] << 8) | f[4];
        return true;
      }
      if (len < 2) return false;
      in.seekg(len - 2, std::ios::cur);
    }
  }
  return false;
}

// Decodes an image with every failure as a pomona::Error: missing, a declared size over the
// limit, undecodable, or OpenCV refusing it.
cv::Mat decodeImage(const std::string& path, const char* what, const InputLimits& limits) {
  util::requireInputFile(path, what);
  std::int64_t w = 0, h = 0, pixels = 0;
  if (declaredImageSize(path, &w, &h) && !checkedProduct(w, h, limits.max_image_pixels, &pixels))
    throw Error(path + ": " + what + " declares " + std::to_string(w) + "x" + std::to_string(h) +
                " pixels, more than the limit of " + std::to_string(limits.max_image_pixels) +
                " (corrupt header? raise --max-pixels for a genuinely larger image)");
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw Error(path + ": cannot be decoded as an image (OpenCV: " + e.err + ")");
  }
  if (m.empty()) throw Error(path + ": cannot be decoded as an image");
  if (!checkedProduct(m.cols, m.rows, limits.max_image_pixels, &pixels))
    throw Error(path + ": " + what + " is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                " pixels, more than the limit of " + std::to_string(limits.max_image_pixels) + " (--max-pixels)");
  return m;
}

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

ColorImage readColorImage(const std::string& path, const InputLimits& limits) {
  cv::Mat m = decodeImage(path, "colour image", limits);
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

namespace {

void writeImage(const std::string& path, const cv::Mat& m, const char* what) {
  writeFileAtomically(path, [&](const std::string& tmp) {
    bool ok = false;
    try {
      ok = cv::imwrite(tmp, m);
    } catch (const cv::Exception& e) {
      throw Error(path + ": cannot write " + what + " (OpenCV: " + e.err + ")");
    }
    if (!ok) throw Error(path + ": cannot write " + what + " (unknown image extension or unwritable directory)");
  });
}

}  // namespace

void writeColorImage(const std::string& path, const ColorImage& image) {
  if (image.empty()) throw Error(path + ": refusing to write an empty colour image");
  writeImage(path, cv::Mat(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data())),
             "colour image");
}

DepthImage readDepthPng(const std::string& path, double scale_m, const InputLimits& limits) {
  cv::Mat m = decodeImage(path, "depth image", limits);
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
  writeImage(path, cv::Mat(depth.height, depth.width, CV_16UC1, const_cast<std::uint16_t*>(depth.raw.data())),
             "depth image");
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
