#include "pomona/io/pcd.hpp"

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <limits>
#include <set>
#include <fstream>
#include <sstream>

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/lzf.h>
#include <pcl/io/pcd_io.h>

#include "util/input_file.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/error.hpp"
#include "pomona/io/pcl_adapter.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {
namespace {

struct PcdHeader {
  std::vector<std::string> fields, types;
  std::vector<int> sizes, counts;
  std::int64_t width = -1, height = -1, points = -1;
  std::string data;
  std::streamoff data_offset = 0;
  std::int64_t point_step = 0;  // bytes per point, checked
  bool has(const std::string& f) const { return std::find(fields.begin(), fields.end(), f) != fields.end(); }
  size_t index(const std::string& f) const {
    return static_cast<size_t>(std::find(fields.begin(), fields.end(), f) - fields.begin());
  }
};

// One header value: an integer in [lo, hi], or an error naming the line.
std::int64_t headerInt(const std::string& path, int line_no, const std::string& key, const std::string& token,
                       std::int64_t lo, std::int64_t hi) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(token.c_str(), &end, 10);
  if (token.empty() || *end != '\0' || errno == ERANGE || v < lo || v > hi)
    throw Error(path + ": line " + std::to_string(line_no) + ": " + key + " '" + token.substr(0, 40) +
                "' is not an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

// An ASCII data token must be a number (PCL would read junk as 0 and carry on).
bool isNumberToken(const std::string& t) {
  if (t == "nan" || t == "NaN" || t == "-nan" || t == "inf" || t == "-inf") return true;
  char* end = nullptr;
  std::strtod(t.c_str(), &end);
  return !t.empty() && *end == '\0';
}

// The header lines up to DATA, each key checked as it is read; in is left at the DATA line's end.
PcdHeader readHeaderLines(const std::string& path, const InputLimits& limits, std::ifstream& in) {
  PcdHeader h;
  std::string line;
  int line_no = 0;
  std::set<std::string> seen;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    // PCL re-parses this header: each key once, FIELDS before what sizes it, so that both
    // parsers read the same layout (a second FIELDS line made them disagree).
    if (!seen.insert(key).second)
      throw Error(path + ": line " + std::to_string(line_no) + ": PCD header key " + key.substr(0, 40) +
                  " appears twice");
    if ((key == "SIZE" || key == "TYPE" || key == "COUNT") && !seen.count("FIELDS"))
      throw Error(path + ": line " + std::to_string(line_no) + ": PCD header " + key + " comes before FIELDS");
    auto ints = [&](std::vector<int>& v, std::int64_t hi) {
      for (std::string t; ss >> t;) v.push_back(static_cast<int>(headerInt(path, line_no, key, t, 1, hi)));
    };
    auto one = [&](std::int64_t lo, std::int64_t hi) {
      std::string t;
      ss >> t;
      return headerInt(path, line_no, key, t, lo, hi);
    };
    if (key == "VERSION") {
    } else if (key == "FIELDS") {
      std::string f;
      while (ss >> f) h.fields.push_back(f);
    } else if (key == "SIZE") {
      ints(h.sizes, 8);
    } else if (key == "TYPE") {
      for (std::string t; ss >> t;) h.types.push_back(t);
    } else if (key == "COUNT") {
      ints(h.counts, 4096);
    } else if (key == "WIDTH") {
      h.width = one(1, std::min<std::int64_t>(limits.max_cloud_points, std::numeric_limits<int>::max()));
    } else if (key == "HEIGHT") {
      h.height = one(1, std::min<std::int64_t>(limits.max_cloud_points, std::numeric_limits<int>::max()));
    } else if (key == "VIEWPOINT") {
    } else if (key == "POINTS") {
      h.points = one(0, limits.max_cloud_points);
    } else if (key == "DATA") {
      ss >> h.data;
      h.data_offset = in.tellg();
      break;
    } else {
      throw Error(path + ": line " + std::to_string(line_no) + ": not a PCD header line ('" + key.substr(0, 40) + "')");
    }
    if (line_no > 64) break;
  }
  return h;
}

// The field layout and declared sizes: types PCL sizes correctly, WIDTH x HEIGHT = POINTS
// within the limits (checked arithmetic), x y z as 32-bit floats, packed colour in 4 bytes.
void checkHeaderLayout(const std::string& path, const InputLimits& limits, PcdHeader& h) {
  if (h.data.empty()) throw Error(path + ": not a PCD file (no DATA line in the header)");
  if (h.fields.empty() || h.sizes.size() != h.fields.size())
    throw Error(path + ": PCD header FIELDS and SIZE disagree or are missing");
  if (h.counts.empty()) h.counts.assign(h.fields.size(), 1);
  if (h.counts.size() != h.fields.size()) throw Error(path + ": PCD header COUNT does not match FIELDS");
  if (h.types.empty()) h.types.assign(h.fields.size(), "F");
  if (h.types.size() != h.fields.size()) throw Error(path + ": PCD header TYPE does not match FIELDS");
  for (size_t i = 0; i < h.fields.size(); ++i) {
    // Only what the format defines: PCL mis-sizes anything else (a fuzzed TYPE '%U' had it
    // allocate terabytes).
    const std::string& t = h.types[i];
    const int s = h.sizes[i];
    const bool ok =
        (t == "F" && (s == 4 || s == 8)) || ((t == "U" || t == "I") && (s == 1 || s == 2 || s == 4 || s == 8));
    if (!ok)
      throw Error(path + ": PCD field '" + h.fields[i].substr(0, 40) + "' has TYPE '" + t.substr(0, 8) + "' SIZE " +
                  std::to_string(s) + " (expected F with 4 or 8, or U/I with 1, 2, 4 or 8)");
  }
  if (h.height < 0) h.height = 1;
  if (h.width <= 0) throw Error(path + ": PCD header WIDTH is missing");
  std::int64_t grid = 0;
  if (!checkedProduct(h.width, h.height, limits.max_cloud_points, &grid))
    throw Error(path + ": PCD header WIDTH x HEIGHT (" + std::to_string(h.width) + " x " + std::to_string(h.height) +
                ") exceeds the limit of " + std::to_string(limits.max_cloud_points) +
                " points (corrupt header? raise --max-points for a genuinely larger cloud)");
  if (h.points < 0) h.points = grid;
  if (h.points != grid)
    throw Error(path + ": PCD header POINTS (" + std::to_string(h.points) + ") != WIDTH*HEIGHT (" +
                std::to_string(grid) + ")");
  if (!h.has("x") || !h.has("y") || !h.has("z")) throw Error(path + ": PCD has no x y z fields");
  for (const char* f : {"x", "y", "z"}) {
    const size_t i = h.index(f);
    if (h.types[i] != "F" || h.sizes[i] != 4 || h.counts[i] != 1)
      throw Error(path + ": PCD field '" + f + "' is TYPE " + h.types[i] + " SIZE " + std::to_string(h.sizes[i]) +
                  " COUNT " + std::to_string(h.counts[i]) +
                  "; Pomona reads x y z as 32-bit floats (TYPE F SIZE 4 COUNT 1)");
  }
  for (const char* f : {"rgb", "rgba"})
    if (h.has(f) && h.sizes[h.index(f)] != 4)
      throw Error(path + ": PCD field '" + f + "' must be 4 bytes (packed colour)");
  for (size_t i = 0; i < h.fields.size(); ++i) h.point_step += std::int64_t(h.sizes[i]) * h.counts[i];
}

// Parses and checks the header and the payload size. PCL's own reader would print and
// sometimes read past a truncated payload; this gives one clear error instead.
// The header alone, checked (keys, field layout, declared sizes within the limits); in is left
// at the DATA line's end.
PcdHeader readPcdHeader(const std::string& path, const InputLimits& limits, std::ifstream& in) {
  PcdHeader h = readHeaderLines(path, limits, in);
  checkHeaderLayout(path, limits, h);
  return h;
}

std::ifstream openPcd(const std::string& path) {
  util::requireInputFile(path, "PCD file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open PCD file");
  return in;
}

// The header and the payload it declares: present in full (binary), consistent (compressed),
// every ascii row a row of numbers.
PcdHeader checkPcd(const std::string& path, const InputLimits& limits) {
  std::ifstream in = openPcd(path);
  const PcdHeader h = readPcdHeader(path, limits, in);
  std::string line;
  in.seekg(0, std::ios::end);
  const std::streamoff payload = static_cast<std::streamoff>(in.tellg()) - h.data_offset;
  std::int64_t expected64 = 0;
  if (!checkedProduct(h.points, h.point_step, std::numeric_limits<std::int64_t>::max() / 2, &expected64))
    throw Error(path + ": PCD header declares more data than can be addressed");
  const std::streamoff expected = static_cast<std::streamoff>(expected64);
  if (h.data == "binary") {
    if (payload < expected)
      throw Error(path + ": truncated PCD: binary payload is " + std::to_string(payload) + " bytes, expected " +
                  std::to_string(expected));
  } else if (h.data == "binary_compressed") {
    std::uint32_t sizes[2] = {0, 0};
    in.seekg(h.data_offset);
    if (payload < 8 || !in.read(reinterpret_cast<char*>(sizes), 8))
      throw Error(path + ": truncated PCD: binary_compressed payload has no size prefix");
    if (static_cast<std::streamoff>(sizes[0]) + 8 > payload)
      throw Error(path + ": truncated PCD: compressed payload is " + std::to_string(payload - 8) +
                  " bytes, header says " + std::to_string(sizes[0]));
    if (static_cast<std::streamoff>(sizes[1]) != expected)
      throw Error(path + ": corrupt PCD: uncompressed size " + std::to_string(sizes[1]) +
                  " != " + std::to_string(expected) + " expected from the header");
    // LZF expands at most ~100x (a 2-byte back-reference covers 264 bytes): a payload that claims
    // more is corrupt, and would have PCL decompress for minutes first.
    if (static_cast<std::int64_t>(sizes[1]) > 128 * static_cast<std::int64_t>(sizes[0]) + 1024)
      throw Error(path + ": corrupt PCD: " + std::to_string(sizes[0]) + " compressed bytes cannot hold the " +
                  std::to_string(sizes[1]) + " bytes the header declares");
  } else if (h.data == "ascii") {
    in.seekg(h.data_offset);
    long rows = 0;
    size_t tokens_per_row = 0;
    for (int c : h.counts) tokens_per_row += static_cast<size_t>(c);
    while (std::getline(in, line)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      std::istringstream ss(line);
      size_t n = 0;
      std::string t;
      while (ss >> t) {
        if (!isNumberToken(t))
          throw Error(path + ": corrupt PCD: data row " + std::to_string(rows + 1) + " has a token '" +
                      t.substr(0, 40) + "' that is not a number");
        ++n;
      }
      if (n != tokens_per_row && in.peek() == std::char_traits<char>::eof() && rows + 1 < h.points)
        throw Error(path + ": truncated PCD: ascii data ends inside row " + std::to_string(rows + 1) + " of " +
                    std::to_string(h.points));
      if (n != tokens_per_row)
        throw Error(path + ": corrupt PCD: data row " + std::to_string(rows + 1) + " has " + std::to_string(n) +
                    " values, expected " + std::to_string(tokens_per_row));
      ++rows;
    }
    if (rows < h.points)
      throw Error(path + ": truncated PCD: " + std::to_string(rows) + " ascii rows, expected " +
                  std::to_string(h.points));
  } else {
    throw Error(path + ": unknown PCD DATA encoding '" + h.data + "'");
  }
  return h;
}

// Where each field's values sit: binary and ascii store points one after another (offset
// within the point), binary_compressed stores each field for all points in turn.
struct FieldSlot {
  std::int64_t offset = -1;  // bytes (binary), field index (ascii)
  int size = 0;
  std::string type;
};

FieldSlot slotOf(const PcdHeader& h, const std::string& name, bool columnar) {
  FieldSlot s;
  std::int64_t at = 0;
  for (size_t i = 0; i < h.fields.size(); ++i) {
    if (h.fields[i] == name) {
      s.offset = at, s.size = h.sizes[i], s.type = h.types[i];
      return s;
    }
    at += std::int64_t(h.sizes[i]) * h.counts[i] * (columnar ? h.points : 1);
  }
  return s;
}

// Packed colour (0x00RRGGBB, rgba 0xAARRGGBB) as stored: 4 bytes, any of F/U/I.
std::array<std::uint8_t, 3> unpack(std::uint32_t v) {
  return {static_cast<std::uint8_t>(v & 0xff), static_cast<std::uint8_t>((v >> 8) & 0xff),
          static_cast<std::uint8_t>((v >> 16) & 0xff)};
}

// The payload is read here from the header checkPcd validated, not by PCL's reader: PCL 1.13
// keeps parsing header keys inside the binary payload (a line "WIDTH 100000" in the data had
// it allocate 12 GB, and a "FIELDS" line there misplaced every field: found by fuzz_pcd).
OrganizedCloud load(const std::string& path, bool require_organized, const InputLimits& limits) {
  const PcdHeader h = checkPcd(path, limits);
  if (require_organized && h.height <= 1)
    throw Error(path + ": PCD is not organized (HEIGHT=1, WIDTH=" + std::to_string(h.width) +
                "); an organized cloud with width x height = image size is required");
  const size_t n = static_cast<size_t>(h.points);
  OrganizedCloud out;
  out.width = static_cast<int>(h.width);
  out.height = static_cast<int>(h.height);
  out.xyz.resize(n);
  out.bgr.assign(n, {0, 0, 0});
  const std::string colour = h.has("rgb") ? "rgb" : (h.has("rgba") ? "rgba" : "");
  std::ifstream in(path, std::ios::binary);
  in.seekg(h.data_offset);
  if (h.data == "ascii") {
    // Token index of each field (COUNT > 1 fields take several tokens); checkPcd has checked
    // that every row has them all and that each is a number.
    std::vector<size_t> first_token(h.fields.size());
    for (size_t i = 1; i < h.fields.size(); ++i)
      first_token[i] = first_token[i - 1] + static_cast<size_t>(h.counts[i - 1]);
    const size_t tx = first_token[h.index("x")], ty = first_token[h.index("y")], tz = first_token[h.index("z")];
    const size_t tc = colour.empty() ? 0 : first_token[h.index(colour)];
    const std::string ctype = colour.empty() ? "" : h.types[h.index(colour)];
    std::string line;
    std::vector<std::string> tok;
    for (size_t i = 0; i < n && std::getline(in, line);) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      std::istringstream ss(line);
      tok.clear();
      for (std::string t; ss >> t;) tok.push_back(t);
      out.xyz[i] = Eigen::Vector3f(std::strtof(tok[tx].c_str(), nullptr), std::strtof(tok[ty].c_str(), nullptr),
                                   std::strtof(tok[tz].c_str(), nullptr));
      if (!colour.empty()) {
        std::uint32_t v = 0;
        if (ctype == "F") {
          const float f = std::strtof(tok[tc].c_str(), nullptr);
          std::memcpy(&v, &f, 4);
        } else {
          v = static_cast<std::uint32_t>(std::strtoull(tok[tc].c_str(), nullptr, 10));
        }
        out.bgr[i] = unpack(v);
      }
      ++i;
    }
    return out;
  }
  std::vector<std::uint8_t> data(static_cast<size_t>(h.points * h.point_step));
  const bool columnar = h.data == "binary_compressed";
  if (columnar) {
    std::uint32_t sizes[2];
    in.read(reinterpret_cast<char*>(sizes), 8);
    std::vector<char> packed(sizes[0]);
    if (!in.read(packed.data(), static_cast<std::streamsize>(packed.size())))
      throw Error(path + ": truncated PCD: compressed payload shorter than its size prefix");
    const unsigned got = pcl::lzfDecompress(packed.data(), sizes[0], data.data(), static_cast<unsigned>(data.size()));
    if (got != data.size())
      throw Error(path + ": corrupt PCD: the compressed payload decompresses to " + std::to_string(got) +
                  " bytes, not " + std::to_string(data.size()));
  } else if (!in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(data.size()))) {
    throw Error(path + ": truncated PCD: binary payload shorter than the header declares");
  }
  const FieldSlot sx = slotOf(h, "x", columnar), sy = slotOf(h, "y", columnar), sz = slotOf(h, "z", columnar);
  const FieldSlot sc = colour.empty() ? FieldSlot{} : slotOf(h, colour, columnar);
  auto at = [&](const FieldSlot& s, size_t i) {
    return data.data() + s.offset + static_cast<std::int64_t>(i) * (columnar ? s.size : h.point_step);
  };
  for (size_t i = 0; i < n; ++i) {
    float x, y, z;
    std::memcpy(&x, at(sx, i), 4), std::memcpy(&y, at(sy, i), 4), std::memcpy(&z, at(sz, i), 4);
    out.xyz[i] = Eigen::Vector3f(x, y, z);
    if (sc.offset >= 0) {
      std::uint32_t v;
      std::memcpy(&v, at(sc, i), 4);
      out.bgr[i] = unpack(v);
    }
  }
  return out;
}

}  // namespace

OrganizedCloud readOrganizedPcd(const std::string& path, const InputLimits& limits) { return load(path, true, limits); }
OrganizedCloud readPcd(const std::string& path, const InputLimits& limits) { return load(path, false, limits); }
bool isOrganizedPcd(const std::string& path, const InputLimits& limits) {
  std::ifstream in = openPcd(path);
  return readPcdHeader(path, limits, in).height > 1;
}

std::string readPcdSensor(const std::string& path) {
  util::requireInputFile(path, "PCD file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open PCD file");
  std::string line;
  for (int n = 0; n < 64 && std::getline(in, line); ++n) {
    if (line.rfind("DATA", 0) == 0) break;
    if (line.empty() || line[0] != '#') continue;
    std::istringstream ss(line.substr(1));
    std::string key, name;
    ss >> key >> name;
    if (key != "sensor:" && key != "sensor") continue;
    if (!findSensorPreset(name))
      throw Error(path + ": header comment 'sensor' is '" + name.substr(0, 60) +
                  "', expected one of: " + sensorPresetNames());
    return name;
  }
  return "";
}

void writeOrganizedPcd(const std::string& path, const OrganizedCloud& cloud, PcdEncoding encoding,
                       const std::string& sensor) {
  if (cloud.empty() || cloud.xyz.size() != static_cast<size_t>(cloud.width) * cloud.height)
    throw Error(path + ": refusing to write an empty or inconsistent cloud");
  if (!sensor.empty() && !findSensorPreset(sensor))
    throw Error(path + ": unknown sensor '" + sensor + "' for the header comment");
  const pcl::PointCloud<pcl::PointXYZRGB> pc = toPcl(cloud);
  writeFileAtomically(path, [&](const std::string& tmp) {
    pcl::PCDWriter writer;
    int rc = 0;
    try {
      switch (encoding) {
        case PcdEncoding::ascii: rc = writer.writeASCII(tmp, pc, 9); break;
        case PcdEncoding::binary: rc = writer.writeBinary(tmp, pc); break;
        case PcdEncoding::binary_compressed: rc = writer.writeBinaryCompressed(tmp, pc); break;
      }
    } catch (const pcl::PCLException& e) {
      throw Error(path + ": cannot write PCD file (" + e.detailedMessage() + ")");
    }
    if (rc < 0) throw Error(path + ": cannot write PCD file");
    if (!sensor.empty()) {  // PCL writes its own first comment line; ours follows it
      std::ifstream in(tmp, std::ios::binary);
      std::string first, rest;
      std::getline(in, first);
      rest.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      in.close();
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out << first << "\n# sensor: " << sensor << "\n" << rest;
      if (!out) throw Error(path + ": cannot write PCD file");
    }
  });
}

}  // namespace pomona::io
