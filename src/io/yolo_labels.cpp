#include "pomona/io/yolo_labels.hpp"

#include <filesystem>
#include <set>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pomona/error.hpp"

namespace pomona::io {

std::vector<Box> readYoloLabels(const std::string& path, int w, int h) {
  if (!std::filesystem::exists(path)) throw Error(path + ": label file not found");
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open label file");
  std::vector<Box> boxes;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    double cls, cx, cy, bw, bh;
    std::string extra;
    if (!(ss >> cls >> cx >> cy >> bw >> bh) || (ss >> extra))
      throw Error(path + ":" + std::to_string(n) + ": expected 'class cx cy w h' (5 numbers)");
    if (!(cx >= 0 && cx <= 1 && cy >= 0 && cy <= 1 && bw > 0 && bw <= 1 && bh > 0 && bh <= 1))
      throw Error(path + ":" + std::to_string(n) + ": cx cy w h must be normalised to 0..1 (w, h > 0)");
    boxes.push_back({(cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h});
  }
  return boxes;
}

std::set<std::string> readValidationPhotos(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path + ": split file not found or not a regular file");
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open split file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error(path + ": invalid JSON (" + std::string(e.what()) + ")");
  }
  if (!j.contains("val_photos") || !j["val_photos"].is_array()) throw Error(path + ": expected an array 'val_photos'");
  std::set<std::string> s;
  for (const auto& p : j["val_photos"]) {
    if (!p.is_string()) throw Error(path + ": val_photos must hold strings");
    s.insert(p.get<std::string>());
  }
  return s;
}

}  // namespace pomona::io
