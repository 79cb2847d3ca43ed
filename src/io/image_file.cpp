#include "pomona/io/image_file.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"
#include "util/input_file.hpp"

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

cv::Mat wrap(const ColorImage& im) {
  return cv::Mat(im.height, im.width, CV_8UC3, const_cast<std::uint8_t*>(im.bgr.data()));
}

}  // namespace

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

void writeColorImage(const std::string& path, const ColorImage& image) {
  if (image.empty()) throw Error(path + ": refusing to write an empty colour image");
  writeImage(path, wrap(image), "colour image");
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

ColorImage readColorImageOrEmpty(const std::string& path, const InputLimits& limits) {
  try {
    return readColorImage(path, limits);
  } catch (const std::exception&) {  // pomona::Error and what OpenCV may throw on a bad file
    return {};
  }
}

std::vector<std::uint8_t> encodePng(const ColorImage& image) {
  std::vector<std::uint8_t> out;
  if (image.empty() || !cv::imencode(".png", wrap(image), out)) throw Error("cannot encode a PNG image");
  return out;
}

std::vector<std::uint8_t> encodeJpeg(const ColorImage& image, int max_width, int quality) {
  if (image.empty() || max_width < 1) throw Error("cannot encode a JPEG image (empty image or width limit < 1)");
  cv::Mat m = wrap(image);
  cv::Mat small;
  if (m.cols > max_width) {
    const int h = std::max(1, static_cast<int>(std::lround(m.rows * static_cast<double>(max_width) / m.cols)));
    cv::resize(m, small, cv::Size(max_width, h), 0, 0, cv::INTER_AREA);
  } else {
    small = m;
  }
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".jpg", small, out, {cv::IMWRITE_JPEG_QUALITY, std::clamp(quality, 1, 100)}))
    throw Error("cannot encode a JPEG image");
  return out;
}

}  // namespace pomona::io
