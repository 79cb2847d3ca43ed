#pragma once
// Checks on an input path before a reader opens it, private to the library. They never throw
// std::filesystem errors (a symbolic-link loop, a permission problem): every failure is a
// pomona::Error that names the path and what it should have been.
#include <cstdint>
#include <filesystem>
#include <string>

namespace pomona::util {

// The status of `path` (following links); "not found" is a status, other failures throw.
std::filesystem::file_status examine(const std::string& path, const std::string& what);
// `path` exists and is a regular file (after following links); returns its size in bytes.
std::uintmax_t requireInputFile(const std::string& path, const std::string& what);
// `path` exists and is a directory (after following links).
void requireInputDirectory(const std::string& path, const std::string& what);

}  // namespace pomona::util
