#pragma once
// Obstacle maps as OctoMap .ot files (full occupancy probabilities; the voxel kinds are not
// saved), readable by OctoMap's own tools (octovis).
#include <string>

#include "pomona/map/obstacle_map.hpp"

namespace pomona::io {

// Through a temporary file in the same directory, renamed; throws pomona::Error naming path.
void writeObstacleMap(const std::string& path, const map::ObstacleMap& map);
// Throws pomona::Error naming path: missing, or not an OcTree.
map::ObstacleMap readObstacleMap(const std::string& path);

}  // namespace pomona::io
