#pragma once
// Opening the OpenCV YAML files Pomona reads (intrinsics, boards, hand-eye results), private.
#include <string>

#include <opencv2/core.hpp>

namespace pomona::io::detail {

// An OpenCV YAML/XML FileStorage open for reading. Throws pomona::Error naming the file and
// `what` it should be: missing, not a regular file, or not parseable.
cv::FileStorage openYamlForReading(const std::string& path, const std::string& what);

// An !!opencv-matrix node of exactly rows x cols (one channel), read as CV_64F. Its declared
// size is checked before OpenCV allocates it (a corrupt "cols" would ask for gigabytes).
// Throws pomona::Error naming the file and the key.
cv::Mat readSmallMatrix(const cv::FileNode& node, const std::string& path, const std::string& key, int rows, int cols);

}  // namespace pomona::io::detail
