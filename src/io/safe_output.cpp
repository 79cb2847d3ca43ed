#include "pomona/io/safe_output.hpp"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "pomona/error.hpp"
#include "util/input_file.hpp"

namespace fs = std::filesystem;

namespace pomona::io {
namespace {

// A name no other writer uses: process id plus a per-process counter.
std::string uniqueSuffix() {
  static std::atomic<unsigned> counter{0};
  return ".pomona-tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

// Same file: both exist and are equivalent (links resolved), or both resolve to one path.
bool sameFile(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) {
    const bool eq = fs::equivalent(a, b, ec);
    if (!ec) return eq;
  }
  const fs::path ca = fs::weakly_canonical(a, ec);
  if (ec) return false;
  const fs::path cb = fs::weakly_canonical(b, ec);
  return !ec && ca == cb;
}

// A file of `from` where `to` has a directory (or the reverse) is refused before anything moves.
void checkMergeable(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(from)) {
    const fs::path dest = to / e.path().filename();
    const bool src_dir = fs::is_directory(e.path(), ec);
    if (!fs::exists(dest, ec)) continue;
    if (fs::is_directory(dest, ec) != src_dir)
      throw Error(dest.string() + ": exists as a " + (src_dir ? "file" : "directory") + "; refusing to replace it");
    if (src_dir) checkMergeable(e.path(), dest);
  }
}

// Moves every entry of `from` into `to`: files replace files of the same name, directories are
// merged entry by entry (never deleted: --force must not lose a user's other files in them).
void mergeInto(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(from)) {
    const fs::path dest = to / e.path().filename();
    if (fs::is_directory(e.path(), ec) && fs::exists(dest, ec)) {
      mergeInto(e.path(), dest);
      continue;
    }
    fs::rename(e.path(), dest, ec);
    if (ec) throw Error(dest.string() + ": cannot replace (" + ec.message() + ")");
  }
}

}  // namespace

void checkOutputPaths(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    const NamedPath& out = outputs[i];
    if (out.path.empty()) continue;
    std::error_code ec;
    if (fs::is_directory(out.path, ec))
      throw Error(out.role + " " + out.path + ": is a directory (expected a file name to write)");
    for (const auto& in : inputs)
      if (!in.path.empty() && sameFile(out.path, in.path))
        throw Error(out.role + " " + out.path + " is the " + in.role + " (" + in.path +
                    "): refusing to overwrite an input; choose another output path");
    for (size_t k = 0; k < i; ++k)
      if (!outputs[k].path.empty() && sameFile(out.path, outputs[k].path))
        throw Error(out.role + " and " + outputs[k].role + " are the same file (" + out.path + ")");
  }
}

std::vector<NamedPath> frameDirInputs(const std::string& dir) {
  const fs::path d(dir);
  return {{(d / "color.png").string(), "input colour image"},
          {(d / "color.jpg").string(), "input colour image"},
          {(d / "depth.png").string(), "input depth image"},
          {(d / "intrinsics.yaml").string(), "input intrinsics file"}};
}

namespace {

// A temporary beside path that keeps its extension (writers choosing the format by extension
// still do); throws when path is a directory or its directory does not exist.
fs::path temporaryBeside(const std::string& path) {
  if (path.empty()) throw Error("output path is empty");
  const fs::path target(path);
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw Error(path + ": is a directory (expected a file name to write)");
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(parent, ec)) throw Error(path + ": directory " + parent.string() + " does not exist");
  return parent / ("." + target.stem().string() + uniqueSuffix() + target.extension().string());
}

}  // namespace

void writeFileAtomically(const std::string& path, const std::function<void(const std::string& tmp)>& write) {
  const fs::path target(path);
  const fs::path tmp = temporaryBeside(path);
  std::error_code ec;
  try {
    write(tmp.string());
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    std::error_code ignore;
    fs::remove(tmp, ignore);
    throw Error(path + ": cannot replace the file (" + ec.message() + ")");
  }
}

void writeDirectoryAtomically(const std::string& dir, bool overwrite,
                              const std::function<void(const std::string& tmp_dir)>& write) {
  if (dir.empty()) throw Error("output directory path is empty");
  fs::path target(dir);
  if (target.filename().empty()) target = target.parent_path();  // "out/" -> "out"
  std::error_code ec;
  const bool exists = fs::exists(target, ec);
  if (exists) {
    if (!fs::is_directory(target, ec)) throw Error(dir + ": exists and is not a directory");
    if (!fs::is_empty(target, ec) && !overwrite)
      throw Error(dir +
                  ": directory is not empty; refusing to write into it (its files would be replaced: use --force "
                  "to allow that, or choose a new directory)");
  }
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  if (ec) throw Error(parent.string() + ": cannot create directory (" + ec.message() + ")");
  const fs::path tmp = parent / ("." + target.filename().string() + uniqueSuffix());
  fs::create_directory(tmp, ec);
  if (ec) throw Error(tmp.string() + ": cannot create a temporary directory (" + ec.message() + ")");
  try {
    write(tmp.string());
    if (!exists) {
      fs::rename(tmp, target, ec);
      if (ec) throw Error(dir + ": cannot create the directory (" + ec.message() + ")");
      return;
    }
    checkMergeable(tmp, target);
    mergeInto(tmp, target);
    fs::remove_all(tmp, ec);
  } catch (...) {
    std::error_code ignore;
    fs::remove_all(tmp, ignore);
    throw;
  }
}

AtomicFileWriter::AtomicFileWriter(const std::string& path, const std::string& what)
    : path_(path), tmp_(temporaryBeside(path).string()), what_(what) {
  out_.open(tmp_, std::ios::binary);
  if (!out_) throw Error(path + ": cannot open a temporary file to write " + what);
}

AtomicFileWriter::~AtomicFileWriter() {
  if (committed_) return;
  out_.close();
  std::error_code ignore;
  fs::remove(tmp_, ignore);
}

void AtomicFileWriter::write(const std::string& text) {
  if (committed_) throw Error(path_ + ": " + what_ + " is already complete");
  out_ << text;
  if (!out_) throw Error(path_ + ": cannot write " + what_ + " (disk full?)");
}

void AtomicFileWriter::commit() {
  if (committed_) return;
  out_.close();
  if (!out_) throw Error(path_ + ": cannot write " + what_ + " (disk full?)");
  std::error_code ec;
  fs::rename(tmp_, path_, ec);
  if (ec) throw Error(path_ + ": cannot replace the file (" + ec.message() + ")");
  committed_ = true;
}

void writeTextFileAtomically(const std::string& path, const std::string& text, const std::string& what) {
  AtomicFileWriter file(path, what);
  file.write(text);
  file.commit();
}

bool isInputDirectory(const std::string& path) { return std::filesystem::is_directory(util::examine(path, "input")); }

}  // namespace pomona::io
