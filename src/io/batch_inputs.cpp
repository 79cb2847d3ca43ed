#include "pomona/io/batch_inputs.hpp"

#include <glob.h>

#include <algorithm>
#include <fstream>
#include <filesystem>

#include "pomona/error.hpp"

namespace pomona::io {

namespace fs = std::filesystem;

namespace {

bool exists(const std::string& path) {
  std::error_code ec;
  return fs::exists(fs::symlink_status(path, ec)) || fs::exists(path, ec);
}

bool isDirectory(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

// A frame directory holds any of the files readFrameDir reads; one that misses some is still
// one (reading it then names what is missing).
bool isFrameDirectory(const std::string& dir) {
  std::error_code ec;
  for (const char* name : {"intrinsics.yaml", "color.png", "color.jpg", "depth.png"})
    if (fs::exists(fs::path(dir) / name, ec)) return true;
  return false;
}

bool isPcd(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".pcd";
}

std::vector<std::string> globMatches(const std::string& pattern) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), GLOB_NOSORT, nullptr, &g);
  std::vector<std::string> out;
  if (rc == 0)
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  globfree(&g);
  if (rc == GLOB_NOMATCH || (rc == 0 && out.empty())) throw Error(pattern + ": the pattern matches no file");
  if (rc != 0) throw Error(pattern + ": cannot expand the pattern (glob error " + std::to_string(rc) + ")");
  return out;
}

// The frame inputs directly inside a directory that is not itself a frame directory.
std::vector<std::string> framesInside(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string p = it->path().string();
    std::error_code ec_entry;
    if (it->is_directory(ec_entry) ? isFrameDirectory(p) : isPcd(it->path())) out.push_back(p);
  }
  if (ec) throw Error(dir + ": cannot list the directory (" + ec.message() + ")");
  if (out.empty())
    throw Error(dir +
                ": neither a frame directory (intrinsics.yaml, color.png, depth.png) nor a directory of frame "
                "directories or .pcd files");
  return out;
}

void addInput(const std::string& path, std::vector<std::string>& out) {
  if (isDirectory(path) && !isFrameDirectory(path)) {
    const auto inside = framesInside(path);
    out.insert(out.end(), inside.begin(), inside.end());
  } else {
    out.push_back(path);
  }
}

}  // namespace

BatchInputs expandBatchInputs(const std::vector<std::string>& named) {
  std::vector<std::string> all;
  for (const std::string& arg : named) {
    if (arg.empty()) throw Error("analyze: an input is an empty path");
    if (!exists(arg) && arg.find_first_of("*?[") != std::string::npos) {
      for (const std::string& m : globMatches(arg)) addInput(m, all);
    } else {
      addInput(arg, all);
    }
  }
  std::sort(all.begin(), all.end());
  BatchInputs b;
  for (size_t i = 0; i < all.size(); ++i) {
    if (i > 0 && all[i] == all[i - 1]) {
      if (b.notes.empty() || b.notes.back().rfind(all[i] + ":", 0) != 0)
        b.notes.push_back(all[i] + ": given more than once; analysed once");
      continue;
    }
    b.inputs.push_back(all[i]);
  }
  return b;
}

bool Shard::IsValid(std::string* why) const {
  if (count >= 1 && count <= 1000000 && index >= 1 && index <= count) return true;
  if (why) *why = "need 1 <= K <= N <= 1000000, got " + std::to_string(index) + "/" + std::to_string(count);
  return false;
}

Shard parseShard(const std::string& text) {
  const size_t slash = text.find('/');
  auto whole = [](const std::string& s, int& v) {
    if (s.empty() || s.size() > 7 || s.find_first_not_of("0123456789") != std::string::npos) return false;
    v = std::stoi(s);
    return true;
  };
  Shard s;
  if (slash == std::string::npos || !whole(text.substr(0, slash), s.index) || !whole(text.substr(slash + 1), s.count))
    throw Error("--shard: expected K/N (shard K of N, e.g. 2/8), got '" + text + "'");
  std::string why;
  if (!s.IsValid(&why)) throw Error("--shard " + text + ": " + why);
  return s;
}

std::vector<std::string> shardInputs(const std::vector<std::string>& sorted, const Shard& shard) {
  std::string why;
  if (!shard.IsValid(&why)) throw Error("shard: " + why);
  const size_t n = sorted.size();
  const size_t k = static_cast<size_t>(shard.index), N = static_cast<size_t>(shard.count);
  const size_t begin = (k - 1) * n / N, end = k * n / N;
  return {sorted.begin() + static_cast<std::ptrdiff_t>(begin), sorted.begin() + static_cast<std::ptrdiff_t>(end)};
}

std::vector<std::string> readInputList(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot read the --list file");
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    out.push_back(line.substr(b, line.find_last_not_of(" \t") - b + 1));
  }
  if (out.empty()) throw Error(path + ": the --list file names no input");
  return out;
}

}  // namespace pomona::io
