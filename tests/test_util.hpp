#pragma once
// Helpers shared by the tests: scratch directories, file bytes, error messages.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "pomona/error.hpp"

namespace pomona::test {

inline std::string scratch(const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path p = fs::path(POMONA_TEST_TMP) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

inline std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

// The message of the pomona::Error that f() throws; "" when it throws none.
template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

inline std::string sourcePath(const std::string& rel) { return std::string(POMONA_SOURCE_DIR) + "/" + rel; }

}  // namespace pomona::test
