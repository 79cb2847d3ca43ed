#pragma once
// One exception type for bad input that cannot be turned into a per-item status
// (unreadable files, malformed data, violated preconditions). Messages name the file
// or field and say what was expected.
#include <stdexcept>
#include <string>

namespace pomona {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace pomona
