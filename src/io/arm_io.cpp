#include "pomona/io/arm_io.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "util/input_file.hpp"
#include "io/yaml_file.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

namespace {

constexpr const char* kAxes[3] = {"x", "y", "z"};
constexpr size_t kMaxRows = 100000;

double parseNumber(const std::string& cell, const std::string& where, int field) {
  try {
    size_t used = 0;
    const double v = std::stod(cell, &used);
    if (cell.find_first_not_of(" \t", used) != std::string::npos) throw std::invalid_argument("trailing");
    if (!std::isfinite(v)) throw std::invalid_argument("not finite");
    return v;
  } catch (const std::exception&) {
    throw Error(where + "field " + std::to_string(field) + " ('" + cell + "') is not a finite number");
  }
}

}  // namespace

std::array<std::vector<plan::AxisSample>, 3> readAxisPairsCsv(const std::string& path) {
  util::requireInputFile(path, "arm pairs file");
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the arm pairs file");
  std::string line;
  if (!std::getline(in, line)) throw Error(path + ": empty file (expected header axis,position_mm,steps)");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::string header;
  for (char c : line)
    if (c != ' ') header += c;
  if (header != "axis,position_mm,steps")
    throw Error(path + ":1: header is '" + line + "', expected axis,position_mm,steps");
  std::array<std::vector<plan::AxisSample>, 3> out;
  size_t rows = 0;
  for (int n = 2; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    if (++rows > kMaxRows) throw Error(path + ": more than " + std::to_string(kMaxRows) + " rows");
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (f.size() != 3)
      throw Error(where + "expected 3 fields (axis,position_mm,steps), got " + std::to_string(f.size()));
    std::string axis;
    for (char c : f[0])
      if (c != ' ' && c != '\t') axis += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    int k = -1;
    for (int a = 0; a < 3; ++a)
      if (axis == kAxes[a]) k = a;
    if (k < 0) throw Error(where + "axis '" + f[0] + "' is not x, y or z");
    plan::AxisSample s;
    s.position_m = parseNumber(f[1], where, 2) / 1000;
    s.steps = parseNumber(f[2], where, 3);
    s.line = n;
    out[static_cast<size_t>(k)].push_back(s);
  }
  return out;
}

void writeCartesianArmYaml(const std::string& path, const plan::CartesianArm& arm) {
  std::string why;
  if (!arm.IsValid(&why)) throw Error(path + ": refusing to write an invalid arm model (" + why + ")");
  writeFileAtomically(path, [&](const std::string& tmp) {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw Error(path + ": cannot write");
    fs.writeComment(
        "Cartesian arm axes (pomona calibrate arm): steps = steps_per_m * position_m + offset_steps, "
        "base frame, metres; workspace [min_m, max_m]; residuals of the least-squares fit in steps");
    for (size_t k = 0; k < 3; ++k) {
      const plan::AxisModel& a = arm.axes[k];
      fs << kAxes[k] << "{"
         << "steps_per_m" << a.steps_per_m << "offset_steps" << a.offset_steps << "min_m" << a.min_m << "max_m"
         << a.max_m << "n_samples" << a.n_samples << "rms_residual_steps" << a.rms_residual_steps
         << "max_residual_steps" << a.max_residual_steps << "}";
    }
    fs.release();
  });
}

plan::CartesianArm readCartesianArmYaml(const std::string& path) {
  cv::FileStorage fs = detail::openYamlForReading(path, "arm model");
  plan::CartesianArm arm;
  for (size_t k = 0; k < 3; ++k) {
    const cv::FileNode n = fs[kAxes[k]];
    if (n.empty() || !n.isMap())
      throw Error(path + ": missing section '" + kAxes[k] + "' (steps_per_m, offset_steps, min_m, max_m)");
    plan::AxisModel& a = arm.axes[k];
    a.name = kAxes[k];
    auto number = [&](const char* key, bool required, double* out) {
      const cv::FileNode v = n[key];
      if (v.empty()) {
        if (required) throw Error(path + ": '" + std::string(kAxes[k]) + "." + key + "' is missing");
        return;
      }
      if (!v.isReal() && !v.isInt())
        throw Error(path + ": '" + std::string(kAxes[k]) + "." + key + "' must be a number");
      *out = static_cast<double>(v);
    };
    number("steps_per_m", true, &a.steps_per_m);
    number("offset_steps", true, &a.offset_steps);
    number("min_m", true, &a.min_m);
    number("max_m", true, &a.max_m);
    double n_samples = 0;
    number("n_samples", false, &n_samples);
    a.n_samples = static_cast<int>(std::clamp(n_samples, 0.0, 1e9));
    number("rms_residual_steps", false, &a.rms_residual_steps);
    number("max_residual_steps", false, &a.max_residual_steps);
  }
  std::string why;
  if (!arm.IsValid(&why)) throw Error(path + ": " + why);
  return arm;
}

}  // namespace pomona::io
