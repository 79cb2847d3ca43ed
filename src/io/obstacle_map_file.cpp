#include "pomona/io/obstacle_map_file.hpp"

#include <fstream>

#include "util/input_file.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

void writeObstacleMap(const std::string& path, const map::ObstacleMap& map) {
  writeFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw Error(path + ": cannot open for writing");
    map.write(out, path);
    out.close();
    if (!out) throw Error(path + ": write failed (disk full?)");
  });
}

map::ObstacleMap readObstacleMap(const std::string& path) {
  util::requireInputFile(path, "octree file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the octree file");
  return map::ObstacleMap::read(in, path);
}

}  // namespace pomona::io
