#pragma once
// Shared by the libFuzzer targets: Pomona's readers take paths, so each input is written to a
// file in a per-process scratch directory first. A reader may throw pomona::Error (that is the
// contract: bad input, clear error); anything else escaping, a crash, a leak or a sanitizer
// report is a finding.
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace pomona::fuzz {

inline std::string scratchDir() {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("pomona-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  return dir;
}

inline std::string writeInput(const std::string& name, const std::uint8_t* data, size_t size) {
  const std::string path = scratchDir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

// Several files packed in one input: [u32 little-endian length][bytes], repeated; the last
// part takes whatever is left. Seeds are written by scripts/make_fuzz_seeds.py in this form.
inline std::vector<std::string> splitParts(const std::uint8_t* data, size_t size, size_t n) {
  std::vector<std::string> parts;
  size_t at = 0;
  for (size_t k = 0; k + 1 < n; ++k) {
    std::uint32_t len = 0;
    if (size - at >= 4)
      std::memcpy(&len, data + at, 4), at += 4;
    else
      at = size;
    len = static_cast<std::uint32_t>(std::min<size_t>(len, size - at));
    parts.emplace_back(reinterpret_cast<const char*>(data + at), len);
    at += len;
  }
  parts.emplace_back(reinterpret_cast<const char*>(data + at), size - at);
  return parts;
}

inline std::string writeText(const std::string& name, const std::string& bytes) {
  return writeInput(name, reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}

}  // namespace pomona::fuzz
