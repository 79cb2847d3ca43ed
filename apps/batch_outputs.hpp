#pragma once
// What a batch writes (`pomona analyze` with many inputs and `pomona report merge`): the
// results JSON, the fruits CSV, the HTML report and the PLY, from one list of frame results,
// so that a merge of shards writes exactly what one run over all inputs writes.
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "pomona/io/json.hpp"
#include "pomona/io/safe_output.hpp"
#include "pomona/report/html_report.hpp"
#include "pomona/types.hpp"

namespace pomona::app {

struct BatchOutputs {
  std::string out;     // --out: results JSON
  std::string csv;     // --csv: one row per fruit
  std::string report;  // --report: HTML
  std::string ply;     // --ply: fitted apples as a coloured mesh
  std::vector<double> size_classes_mm{60, 65, 70, 75, 80};
  double histogram_bin_mm = 2.5;
};

void addBatchOutputOptions(CLI::App* cmd, BatchOutputs& o);
std::vector<io::NamedPath> batchOutputPaths(const BatchOutputs& o);
// The report options the flags give; throws pomona::Error naming the flag when not valid.
report::ReportOptions reportOptions(const BatchOutputs& o);

// The outputs of a batch, fed one frame at a time in input order, so that memory stays flat
// however many frames: the results JSON and the fruits CSV are streamed to temporaries, the
// report keeps a few hundred bytes a frame (report::ReportFrame) and the PLY each located
// apple's sphere. finish() completes them, most valuable first (JSON, CSV, report, PLY), so
// that a failure late leaves the earlier ones; destroyed unfinished, no file is replaced.
// cloud: the one input's cloud for a one-input PLY (else null: the PLY then holds the apples
// only, in the base frame when every located apple has a base-frame centre). The report's
// "generated" line is the one part that differs between runs.
class BatchSink {
 public:
  BatchSink(const BatchOutputs& o, const OrganizedCloud* cloud = nullptr);
  void add(const io::FrameResult& frame);
  void finish(const io::ShardInfo& shard, std::ostream& log);

 private:
  const BatchOutputs& o_;
  const OrganizedCloud* cloud_;
  std::optional<io::ResultsJsonWriter> json_;
  std::optional<io::AtomicFileWriter> csv_;
  std::vector<report::ReportFrame> report_;
  std::vector<io::FrameResult> ply_;  // located fruits only, without their strings
};

// All frames through one BatchSink.
void writeBatchOutputs(const BatchOutputs& o, const std::vector<io::FrameResult>& frames, const io::ShardInfo& shard,
                       const OrganizedCloud* cloud, std::ostream& log);

}  // namespace pomona::app
