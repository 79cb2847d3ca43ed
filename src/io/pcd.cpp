#include "pomona/io/pcd.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>

#include "pomona/error.hpp"
#include "pomona/io/pcl_adapter.hpp"

namespace pomona::io {
namespace {

struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<int> sizes, counts;
  long width = -1, height = -1, points = -1;
  std::string data;
  std::streamoff data_offset = 0;
  size_t pointStep() const {
    size_t s = 0;
    for (size_t i = 0; i < sizes.size(); ++i) s += static_cast<size_t>(sizes[i]) * counts[i];
    return s;
  }
  bool has(const std::string& f) const { return std::find(fields.begin(), fields.end(), f) != fields.end(); }
};

// Parses and checks the header and the payload size. PCL's own reader would print and
// sometimes read past a truncated payload; this gives one clear error instead.
PcdHeader checkPcd(const std::string& path) {
  namespace fs = std::filesystem;
  if (!fs::exists(path)) throw Error(path + ": PCD file not found");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open PCD file");
  PcdHeader h;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    auto ints = [&](std::vector<int>& v) {
      int x;
      while (ss >> x) v.push_back(x);
    };
    if (key == "VERSION") {
    } else if (key == "FIELDS") {
      std::string f;
      while (ss >> f) h.fields.push_back(f);
    } else if (key == "SIZE") {
      ints(h.sizes);
    } else if (key == "TYPE") {
    } else if (key == "COUNT") {
      ints(h.counts);
    } else if (key == "WIDTH") {
      ss >> h.width;
    } else if (key == "HEIGHT") {
      ss >> h.height;
    } else if (key == "VIEWPOINT") {
    } else if (key == "POINTS") {
      ss >> h.points;
    } else if (key == "DATA") {
      ss >> h.data;
      h.data_offset = in.tellg();
      break;
    } else {
      throw Error(path + ": line " + std::to_string(line_no) + ": not a PCD header line ('" + key.substr(0, 40) + "')");
    }
    if (line_no > 64) break;
  }
  if (h.data.empty()) throw Error(path + ": not a PCD file (no DATA line in the header)");
  if (h.fields.empty() || h.sizes.size() != h.fields.size())
    throw Error(path + ": PCD header FIELDS and SIZE disagree or are missing");
  if (h.counts.empty()) h.counts.assign(h.fields.size(), 1);
  if (h.counts.size() != h.fields.size()) throw Error(path + ": PCD header COUNT does not match FIELDS");
  if (h.height < 0) h.height = 1;
  if (h.width <= 0 || h.height <= 0) throw Error(path + ": PCD header WIDTH/HEIGHT must be positive");
  if (h.points < 0) h.points = h.width * h.height;
  if (h.points != h.width * h.height)
    throw Error(path + ": PCD header POINTS (" + std::to_string(h.points) + ") != WIDTH*HEIGHT (" +
                std::to_string(h.width * h.height) + ")");
  if (!h.has("x") || !h.has("y") || !h.has("z")) throw Error(path + ": PCD has no x y z fields");

  in.seekg(0, std::ios::end);
  const std::streamoff payload = static_cast<std::streamoff>(in.tellg()) - h.data_offset;
  const std::streamoff expected = static_cast<std::streamoff>(h.points * h.pointStep());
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
      throw Error(path + ": corrupt PCD: uncompressed size " + std::to_string(sizes[1]) + " != " +
                  std::to_string(expected) + " expected from the header");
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
      while (ss >> t) ++n;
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

OrganizedCloud load(const std::string& path, bool require_organized) {
  const PcdHeader h = checkPcd(path);
  if (require_organized && h.height <= 1)
    throw Error(path + ": PCD is not organized (HEIGHT=1, WIDTH=" + std::to_string(h.width) +
                "); an organized cloud with width x height = image size is required");
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path, blob) < 0) throw Error(path + ": PCL could not parse the PCD file");
  bool has_colour = false;
  for (auto& f : blob.fields) {
    if (f.name == "rgba") f.name = "rgb";
    if (f.name == "rgb") has_colour = true;
  }
  if (has_colour) {
    pcl::PointCloud<pcl::PointXYZRGB> pc;
    pcl::fromPCLPointCloud2(blob, pc);
    return fromPcl(pc);
  }
  pcl::PointCloud<pcl::PointXYZ> pc;
  pcl::fromPCLPointCloud2(blob, pc);
  OrganizedCloud out;
  out.width = static_cast<int>(pc.width);
  out.height = static_cast<int>(pc.height);
  out.xyz.resize(pc.size());
  out.bgr.assign(pc.size(), {0, 0, 0});
  for (size_t i = 0; i < pc.size(); ++i) out.xyz[i] = pc[i].getVector3fMap();
  return out;
}

}  // namespace

OrganizedCloud readOrganizedPcd(const std::string& path) { return load(path, true); }
OrganizedCloud readPcd(const std::string& path) { return load(path, false); }

void writeOrganizedPcd(const std::string& path, const OrganizedCloud& cloud, PcdEncoding encoding) {
  if (cloud.empty() || cloud.xyz.size() != static_cast<size_t>(cloud.width) * cloud.height)
    throw Error(path + ": refusing to write an empty or inconsistent cloud");
  const pcl::PointCloud<pcl::PointXYZRGB> pc = toPcl(cloud);
  pcl::PCDWriter writer;
  int rc = 0;
  switch (encoding) {
    case PcdEncoding::ascii: rc = writer.writeASCII(path, pc, 9); break;
    case PcdEncoding::binary: rc = writer.writeBinary(path, pc); break;
    case PcdEncoding::binary_compressed: rc = writer.writeBinaryCompressed(path, pc); break;
  }
  if (rc < 0) throw Error(path + ": cannot write PCD file");
}

}  // namespace pomona::io
