#pragma once
// Opening the OpenCV YAML files Pomona reads (intrinsics, boards, hand-eye results), private.
#include <string>

#include <opencv2/core.hpp>

namespace pomona::io::detail {

// An OpenCV YAML/XML FileStorage open for reading. Throws pomona::Error naming the file and
// `what` it should be: missing, not a regular file, or not parseable.
cv::FileStorage openYamlForReading(const std::string& path, const std::string& what);

}  // namespace pomona::io::detail
