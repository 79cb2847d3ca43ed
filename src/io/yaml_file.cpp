#include "io/yaml_file.hpp"

#include "io/input_file.hpp"
#include "pomona/error.hpp"

namespace pomona::io::detail {

cv::FileStorage openYamlForReading(const std::string& path, const std::string& what) {
  requireInputFile(path, what);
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
