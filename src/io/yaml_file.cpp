#include "io/yaml_file.hpp"

#include <filesystem>

#include "pomona/error.hpp"

namespace pomona::io::detail {

cv::FileStorage openYamlForReading(const std::string& path, const std::string& what) {
  if (!std::filesystem::exists(path)) throw Error(path + ": " + what + " not found");
  if (!std::filesystem::is_regular_file(path)) throw Error(path + ": " + what + " is not a regular file");
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw Error(path + ": not a readable " + what + " (OpenCV YAML/XML: " + std::string(e.err) + ")");
  }
  if (!fs.isOpened()) throw Error(path + ": cannot open " + what + " as OpenCV YAML/XML");
  return fs;
}

}  // namespace pomona::io::detail
