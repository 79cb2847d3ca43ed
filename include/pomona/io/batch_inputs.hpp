#pragma once
// The input list of a batch (`pomona analyze` with many inputs, `--list`, `--shard`): what the
// user named, expanded into frame inputs in one deterministic order, and one shard of it.
#include <string>
#include <vector>

namespace pomona::io {

struct BatchInputs {
  std::vector<std::string> inputs;  // sorted by path (byte order), each once
  std::vector<std::string> notes;   // what the expansion did that a user should know ("given twice")
};

// Expands what the user named into frame inputs:
//  - a pattern with * ? or [ that names no existing file is a glob (glob(3));
//  - a directory holding intrinsics.yaml is one frame directory; another directory stands for
//    the frame directories and .pcd files directly inside it;
//  - anything else (a .pcd, or a path that does not exist) is passed on as it is, so that
//    reading it fails as that input's error entry, not the whole batch's.
// The result is sorted (so shards and merges agree on the order) with repeats dropped (an apple
// must not be counted twice). Throws pomona::Error naming the argument when a glob matches
// nothing or a directory holds no frame input.
BatchInputs expandBatchInputs(const std::vector<std::string>& named);

// An input list (`analyze --list FILE`): one input per line; blank lines and lines starting
// with # are skipped, surrounding blanks trimmed. Throws pomona::Error naming the file when it
// cannot be read or names no input.
std::vector<std::string> readInputList(const std::string& path);

// Shard K of N (1-based) of a batch.
struct Shard {
  int index = 1;                                   // K
  int count = 1;                                   // N
  bool IsValid(std::string* why = nullptr) const;  // 1 <= K <= N <= 1,000,000
};

// "K/N" (e.g. "2/8"). Throws pomona::Error naming --shard and the expected form.
Shard parseShard(const std::string& text);

// Shard K's inputs: the K-th of N contiguous blocks of the sorted list, [floor((K-1)n/N),
// floor(Kn/N)): blocks differ in size by at most one and concatenated in K order are the list.
std::vector<std::string> shardInputs(const std::vector<std::string>& sorted, const Shard& shard);

}  // namespace pomona::io
