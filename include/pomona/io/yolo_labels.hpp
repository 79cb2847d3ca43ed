#pragma once
// YOLO label files (one per image: "class cx cy w h" per line, normalised to 0..1; an empty
// file = no objects), the format of AppleBBCH81/76 and of most detection data sets.
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::io {

// The boxes of one label file in pixels of an image_w x image_h image. Throws pomona::Error
// naming the file and line on a malformed row; a missing file is an error.
std::vector<Box> readYoloLabels(const std::string& path, int image_w, int image_h);

}  // namespace pomona::io
