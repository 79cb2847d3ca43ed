// pomona report merge: the shards of a batch (`analyze --shard K/N --out shardK.json`) into the
// results JSON, fruits CSV, HTML report and PLY that one run over all inputs writes.
#include <iostream>
#include <map>

#include "batch_outputs.hpp"
#include "commands.hpp"
#include "pomona/error.hpp"

namespace pomona::app {

namespace {

struct MergeArgs {
  std::vector<std::string> shards;
  BatchOutputs outputs;
};

// Every shard 1..N of one batch exactly once, each holding its block of the inputs; the frames
// concatenated in shard order are the sorted inputs' results, as one run gives them.
std::vector<io::FrameResult> mergeShards(const std::vector<std::string>& paths) {
  std::map<int, io::ResultsFile> by_index;
  std::map<int, std::string> path_of;
  int count = 0;
  size_t total = 0;
  for (const std::string& p : paths) {
    io::ResultsFile r = io::readResultsFile(p);
    if (r.shard.index == 0)
      throw Error(p + ": not a shard's results (no \"shard\" field; made without analyze --shard K/N)");
    if (count == 0) count = r.shard.count, total = r.shard.inputs_total;
    if (r.shard.count != count || r.shard.inputs_total != total)
      throw Error(p + ": shard " + std::to_string(r.shard.index) + "/" + std::to_string(r.shard.count) + " of " +
                  std::to_string(r.shard.inputs_total) + " inputs does not belong with " + paths[0] + " (shard of " +
                  std::to_string(count) + ", " + std::to_string(total) + " inputs)");
    const size_t k = static_cast<size_t>(r.shard.index), n = static_cast<size_t>(count);
    const size_t expected = k * total / n - (k - 1) * total / n;
    if (r.frames.size() != expected)
      throw Error(p + ": shard " + std::to_string(k) + "/" + std::to_string(n) + " holds " +
                  std::to_string(r.frames.size()) + " frames but its block of the " + std::to_string(total) +
                  " inputs has " + std::to_string(expected) + " (an incomplete or edited file?)");
    const int index = r.shard.index;
    if (!by_index.emplace(index, std::move(r)).second)
      throw Error(p + ": shard " + std::to_string(index) + " given twice (also " + path_of[index] + ")");
    path_of[index] = p;
  }
  for (int k = 1; k <= count; ++k)
    if (!by_index.count(k))
      throw Error("report merge: shard " + std::to_string(k) + "/" + std::to_string(count) + " is missing");
  std::vector<io::FrameResult> frames;
  frames.reserve(total);
  for (auto& [k, r] : by_index)
    for (auto& f : r.frames) frames.push_back(std::move(f));
  return frames;
}

}  // namespace

void addReport(CLI::App& app, Runner& run) {
  CLI::App* report = app.add_subcommand("report", "Work on batch results");
  report->require_subcommand(1);
  auto a = std::make_shared<MergeArgs>();
  CLI::App* merge = report->add_subcommand("merge", "Merge the shards of a batch into one run's outputs");
  merge->add_option("shards", a->shards, "Results JSON of every shard (analyze --shard K/N --out ...)")->required();
  addBatchOutputOptions(merge, a->outputs);
  merge->callback([a, &run] {
    run = [a] {
      std::vector<io::NamedPath> inputs;
      for (const auto& s : a->shards) inputs.push_back({s, "shard results"});
      io::checkOutputPaths(inputs, batchOutputPaths(a->outputs));
      reportOptions(a->outputs);
      if (a->outputs.out.empty() && a->outputs.csv.empty() && a->outputs.report.empty() && a->outputs.ply.empty())
        throw Error("report merge: nothing to write (give --out, --csv, --report or --ply)");
      const std::vector<io::FrameResult> frames = mergeShards(a->shards);
      writeBatchOutputs(a->outputs, frames, {}, nullptr, std::cout);
      size_t failed = 0;
      for (const auto& f : frames) failed += !f.error.empty();
      std::cout << a->shards.size() << " shards merged: " << frames.size() << " inputs, " << failed << " failed";
      if (!a->outputs.out.empty()) std::cout << "; results: " << a->outputs.out;
      std::cout << "\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
