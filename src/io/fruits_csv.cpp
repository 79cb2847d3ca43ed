#include "pomona/io/fruits_csv.hpp"

#include <cstdio>

#include "pomona/error.hpp"
#include "util/format.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

namespace {

// A cell: quoted (with quotes doubled) when it holds a comma, a quote or a line break.
std::string cell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

std::string fruitsCsvHeader() {
  return "frame,id,status,x_m,y_m,z_m,diameter_mm,sigma_x_mm,sigma_y_mm,sigma_z_mm,visible_fraction,cluster,pick_rank,"
         "error\n";
}

std::string fruitsCsvRows(const FrameResult& fr) {
  if (!fr.error.empty()) return cell(fr.source) + ",,,,,,,,,,,,," + cell(fr.error) + "\n";
  std::string out;
  for (const Fruit& f : fr.fruits) {
    out += cell(fr.source) + "," + cell(f.id) + "," + cell(toString(f.status)) + ",";
    if (f.center_m) {
      const Eigen::Vector3d& c = *f.center_m;
      const auto d = util::fixedDecimals;
      out += d(c.x(), 4) + "," + d(c.y(), 4) + "," + d(c.z(), 4) + "," + d(2000 * f.radius_m, 1) + "," +
             d(1000 * f.center_sigma_m.x(), 2) + "," + d(1000 * f.center_sigma_m.y(), 2) + "," +
             d(1000 * f.center_sigma_m.z(), 2) + "," + d(f.visible_fraction, 3) + ",";
    } else {
      out += ",,,,,,,,";
    }
    out += std::to_string(f.cluster) + "," + std::to_string(f.pick_rank) + ",\n";
  }
  return out;
}

std::string fruitsCsvString(const std::vector<FrameResult>& frames) {
  std::string out = fruitsCsvHeader();
  for (const FrameResult& fr : frames) out += fruitsCsvRows(fr);
  return out;
}

void writeFruitsCsv(const std::string& path, const std::vector<FrameResult>& frames) {
  const std::string text = fruitsCsvString(frames);
  writeTextFileAtomically(path, text, "the fruits CSV");
}

}  // namespace pomona::io
