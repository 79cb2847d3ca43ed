#include "pomona/io/board_yaml.hpp"

#include <opencv2/core.hpp>

#include "io/yaml_file.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

calib::BoardDefinition readBoardYaml(const std::string& path, const InputLimits& limits) {
  cv::FileStorage fs = detail::openYamlForReading(path, "board file");
  calib::BoardDefinition b;
  auto need = [&](const char* key) {
    if (fs[key].empty()) throw Error(path + ": missing field '" + key + "'");
    return fs[key];
  };
  b.type = static_cast<std::string>(need("type"));
  if (!need("cols").isInt() || !need("rows").isInt())
    throw Error(path + ": cols and rows must be integers (inner corners)");
  b.cols = static_cast<int>(fs["cols"]);
  b.rows = static_cast<int>(fs["rows"]);
  if (b.cols > limits.max_board_side || b.rows > limits.max_board_side)
    throw Error(path + ": cols x rows = " + std::to_string(b.cols) + "x" + std::to_string(b.rows) +
                " inner corners, more than the limit of " + std::to_string(limits.max_board_side) +
                " per side (cols and rows count inner corners, not millimetres)");
  if (!need("square_m").isReal() && !fs["square_m"].isInt()) throw Error(path + ": square_m must be a number (metres)");
  b.square_m = static_cast<double>(fs["square_m"]);
  if (b.type == "charuco") {
    if (!need("marker_m").isReal() && !fs["marker_m"].isInt())
      throw Error(path + ": marker_m must be a number (metres)");
    b.marker_m = static_cast<double>(fs["marker_m"]);
    if (!fs["dictionary"].empty()) b.dictionary = static_cast<std::string>(fs["dictionary"]);
  }
  std::string why;
  if (!b.IsValid(&why)) throw Error(path + ": " + why);
  return b;
}

void writeBoardYaml(const std::string& path, const calib::BoardDefinition& b) {
  writeFileAtomically(path, [&](const std::string& tmp) {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw Error(path + ": cannot write board file");
    fs << "type" << b.type << "cols" << b.cols << "rows" << b.rows << "square_m" << b.square_m;
    if (b.type == "charuco") fs << "marker_m" << b.marker_m << "dictionary" << b.dictionary;
    fs.release();
  });
}

}  // namespace pomona::io
