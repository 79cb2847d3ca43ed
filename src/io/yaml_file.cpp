#include "io/yaml_file.hpp"

#include <fstream>

#include "io/input_file.hpp"
#include "pomona/error.hpp"

namespace pomona::io::detail {

constexpr std::uintmax_t kMaxYamlBytes = 4u << 20;

cv::FileStorage openYamlForReading(const std::string& path, const std::string& what) {
  const std::uintmax_t size = requireInputFile(path, what);
  // Text, and small: OpenCV's parser loops forever on an embedded NUL byte (found by
  // fuzz_handeye_yaml), and no calibration file is megabytes long.
  if (size > kMaxYamlBytes) throw Error(path + ": " + what + " is " + std::to_string(size) + " bytes; expected a small text file");
  {
    std::ifstream in(path, std::ios::binary);
    std::string text(static_cast<size_t>(size), '\0');
    if (!in.read(text.data(), static_cast<std::streamsize>(size))) throw Error(path + ": cannot read " + what);
    if (text.find('\0') != std::string::npos) throw Error(path + ": " + what + " contains a NUL byte (not a text file)");
  }
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw Error(path + ": not a readable " + what + " (OpenCV YAML/XML: " + std::string(e.err) + ")");
  } catch (const std::exception& e) {  // OpenCV's parser also lets std::length_error through
    throw Error(path + ": not a readable " + what + " (OpenCV YAML/XML: " + std::string(e.what()) + ")");
  }
  if (!fs.isOpened()) throw Error(path + ": cannot open " + what + " as OpenCV YAML/XML");
  // Keys are looked up on the root: OpenCV asserts (throws past callers) when it is a list.
  if (!fs.root().isMap()) throw Error(path + ": " + what + " must be a YAML mapping of keys (found a list or a scalar)");
  return fs;
}

cv::Mat readSmallMatrix(const cv::FileNode& node, const std::string& path, const std::string& key, int rows, int cols) {
  const std::string shape = std::to_string(rows) + "x" + std::to_string(cols);
  if (node.empty()) throw Error(path + ": missing '" + key + "' (a " + shape + " matrix)");
  if (!node.isMap() || !node["rows"].isInt() || !node["cols"].isInt() || static_cast<int>(node["rows"]) != rows ||
      static_cast<int>(node["cols"]) != cols || !node["data"].isSeq() || static_cast<int>(node["data"].size()) != rows * cols)
    throw Error(path + ": '" + key + "' must be a " + shape + " !!opencv-matrix");
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception& e) {
    throw Error(path + ": '" + key + "' is not a readable matrix (" + e.err + ")");
  }
  if (m.rows != rows || m.cols != cols || m.channels() != 1) throw Error(path + ": '" + key + "' must be a " + shape + " matrix");
  m.convertTo(m, CV_64F);
  return m;
}

}  // namespace pomona::io::detail
