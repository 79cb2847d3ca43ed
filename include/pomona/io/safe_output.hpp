#pragma once
// Never lose a user's file: outputs are refused when they are an input (or another output) of
// the same run, and every file is written through a temporary in its own directory that is
// renamed over the target only once it is complete, so an error or a crash mid-write leaves
// the old file (or none), never half a file.
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace pomona::io {

// A path with what it is for, as error messages name it ("--out", "input colour image", ...).
struct NamedPath {
  std::string path;
  std::string role;
};

// Throws pomona::Error when an output is the same file as an input (after resolving symbolic
// and hard links) or two outputs are the same file, or an output is an existing directory.
// Empty paths are ignored.
void checkOutputPaths(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs);

// True for an existing directory, false for anything else; a path that cannot be examined (a
// link loop, no permission) is a pomona::Error naming it.
bool isInputDirectory(const std::string& path);

// The files readFrameDir(dir) reads (colour image, depth image, intrinsics), as inputs.
std::vector<NamedPath> frameDirInputs(const std::string& dir);

// Calls write(tmp) with a temporary path in path's directory that keeps path's extension (so
// writers that choose the format by extension still do), then renames it over path. If write
// throws, the temporary is removed and the exception propagates; path is untouched.
void writeFileAtomically(const std::string& path, const std::function<void(const std::string& tmp)>& write);
// A text file written so (what names it in the error when the write fails: "the fruits CSV").
void writeTextFileAtomically(const std::string& path, const std::string& text, const std::string& what);

// A file written piece by piece (a batch's results, frame after frame) through a temporary in
// its directory, renamed over path only by commit(). Destroyed without commit() (an
// exception, a crash's unwinding), it removes the temporary: path keeps its old content.
class AtomicFileWriter {
 public:
  // what names the file in errors ("the results JSON"). Throws pomona::Error when the
  // directory does not exist or the temporary cannot be created.
  AtomicFileWriter(const std::string& path, const std::string& what);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;
  void write(const std::string& text);  // throws pomona::Error naming the file on a failed write
  void commit();                        // flushes, closes and renames; throws naming the file

 private:
  std::string path_, tmp_, what_;
  std::ofstream out_;
  bool committed_ = false;
};

// A directory of outputs (a synthetic scene, a calibration set): refused when dir exists and is
// not empty unless overwrite is true. write(tmp_dir) fills a temporary sibling directory, whose
// entries then replace files of the same names in dir (subdirectories are merged, never
// deleted; a file where dir has a directory is refused). dir is created when missing. On an
// exception nothing of the run is left behind.
void writeDirectoryAtomically(const std::string& dir, bool overwrite,
                              const std::function<void(const std::string& tmp_dir)>& write);

}  // namespace pomona::io
