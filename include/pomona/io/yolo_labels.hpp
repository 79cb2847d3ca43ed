#pragma once
// YOLO label files (one per image: "class cx cy w h" per line, normalised to 0..1; an empty
// file = no objects), the format of AppleBBCH81/76 and of most detection data sets.
#include <set>
#include <string>
#include <vector>

#include "pomona/types.hpp"

namespace pomona::io {

// The boxes of one label file in pixels of an image_w x image_h image. Throws pomona::Error
// naming the file and line on a malformed row; a missing file is an error.
std::vector<Box> readYoloLabels(const std::string& path, int image_w, int image_h);

// The validation photos of a detector's training record (applenet.train.json, "val_photos"): a
// crop named <photo>_<n> belongs to photo <photo>. Throws pomona::Error naming the file.
std::set<std::string> readValidationPhotos(const std::string& path);

}  // namespace pomona::io
