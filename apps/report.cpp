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

// Every shard 1..N of one batch exactly once, each holding its block of the inputs, checked
// before anything is written; then the frames in shard order (the sorted inputs' results, as
// one run gives them) stream to the outputs, one shard in memory at a time.
size_t mergeShards(const std::vector<std::string>& paths, BatchSink& sink, size_t* failed) {
  std::map<int, std::string> path_of;
  int count = 0;
  size_t total = 0;
  for (const std::string& p : paths) {
    const io::ResultsFile r = io::readResultsFile(p);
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
    if (!path_of.emplace(r.shard.index, p).second)
      throw Error(p + ": shard " + std::to_string(r.shard.index) + " given twice (also " + path_of[r.shard.index] +
                  ")");
  }
  for (int k = 1; k <= count; ++k)
    if (!path_of.count(k))
      throw Error("report merge: shard " + std::to_string(k) + "/" + std::to_string(count) + " is missing");
  *failed = 0;
  for (const auto& [k, p] : path_of)
    for (const io::FrameResult& f : io::readResultsFile(p).frames) {
      *failed += !f.error.empty();
      sink.add(f);
    }
  return total;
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
      BatchSink sink(a->outputs);
      size_t failed = 0;
      const size_t total = mergeShards(a->shards, sink, &failed);
      sink.finish({}, std::cout);
      std::cout << a->shards.size() << " shards merged: " << total << " inputs, " << failed << " failed";
      if (!a->outputs.out.empty()) std::cout << "; results: " << a->outputs.out;
      std::cout << "\n";
      return 0;
    };
  });
}

}  // namespace pomona::app
