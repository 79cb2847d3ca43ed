#pragma once
// What a batch writes (`pomona analyze` with many inputs and `pomona report merge`): the
// results JSON, the fruits CSV, the HTML report and the PLY, from one list of frame results,
// so that a merge of shards writes exactly what one run over all inputs writes.
#include <iosfwd>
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

// Writes every output that was asked for, most valuable first (JSON, CSV, report, PLY), so that
// a failure late leaves the earlier ones. cloud: frames[0]'s cloud for a one-input PLY (else
// null: the PLY then holds the apples only, in the base frame when every located apple has a
// base-frame centre). The report's "generated" line is the one part that differs between runs.
void writeBatchOutputs(const BatchOutputs& o, const std::vector<io::FrameResult>& frames, const io::ShardInfo& shard,
                       const OrganizedCloud* cloud, std::ostream& log);

}  // namespace pomona::app
