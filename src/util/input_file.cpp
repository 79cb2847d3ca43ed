#include "util/input_file.hpp"

#include <filesystem>
#include <system_error>

#include "pomona/error.hpp"

namespace fs = std::filesystem;

namespace pomona::util {

fs::file_status examine(const std::string& path, const std::string& what) {
  if (path.empty()) throw Error(what + ": empty path");
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory && ec != std::errc::not_a_directory)
    throw Error(path + ": cannot examine " + what + " (" + ec.message() + ")");
  return st;
}

std::uintmax_t requireInputFile(const std::string& path, const std::string& what) {
  const fs::file_status st = examine(path, what);
  if (!fs::exists(st)) throw Error(path + ": " + what + " not found");
  if (!fs::is_regular_file(st)) throw Error(path + ": " + what + " is not a regular file");
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw Error(path + ": cannot read the size of " + what + " (" + ec.message() + ")");
  return size;
}

void requireInputDirectory(const std::string& path, const std::string& what) {
  const fs::file_status st = examine(path, what);
  if (!fs::exists(st)) throw Error(path + ": " + what + " not found");
  if (!fs::is_directory(st)) throw Error(path + ": not a directory (expected " + what + ")");
}

}  // namespace pomona::util
