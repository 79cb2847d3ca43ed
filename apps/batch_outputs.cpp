#include "batch_outputs.hpp"

#include <chrono>
#include <ctime>
#include <ostream>

#include "pomona/error.hpp"
#include "pomona/io/fruits_csv.hpp"
#include "pomona/report/ply_export.hpp"

namespace pomona::app {

void addBatchOutputOptions(CLI::App* cmd, BatchOutputs& o) {
  cmd->add_option("--out", o.out, "Results JSON to write");
  cmd->add_option("--csv", o.csv, "Fruits CSV to write: one row per fruit of every input");
  cmd->add_option("--report", o.report, "HTML report to write (self-contained; opens offline)");
  cmd->add_option("--ply", o.ply, "PLY to write: the fitted apples as sphere meshes (one input: with its cloud)");
  cmd->add_option("--size-classes", o.size_classes_mm, "Report size-class edges, mm, ascending")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--histogram-bin", o.histogram_bin_mm, "Report histogram bar width, mm")->capture_default_str();
}

std::vector<io::NamedPath> batchOutputPaths(const BatchOutputs& o) {
  return {{o.out, "--out"}, {o.csv, "--csv"}, {o.report, "--report"}, {o.ply, "--ply"}};
}

report::ReportOptions reportOptions(const BatchOutputs& o) {
  report::ReportOptions r;
  r.size_class_edges_mm = o.size_classes_mm;
  r.histogram_bin_mm = o.histogram_bin_mm;
  std::string why;
  if (!r.IsValid(&why)) throw Error("--size-classes / --histogram-bin: " + why);
  return r;
}

namespace {

std::string generatedLine() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[64];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return std::string("Generated ") + b + " by pomona";
}

}  // namespace

void writeBatchOutputs(const BatchOutputs& o, const std::vector<io::FrameResult>& frames, const io::ShardInfo& shard,
                       const OrganizedCloud* cloud, std::ostream& log) {
  if (!o.out.empty()) io::writeResultsJson(o.out, frames, shard);
  if (!o.csv.empty()) io::writeFruitsCsv(o.csv, frames);
  if (!o.report.empty()) {
    report::ReportOptions r = reportOptions(o);
    r.generated = generatedLine();
    report::writeHtmlReport(o.report, frames, r);
    log << "report: " << o.report << "\n";
  }
  if (!o.ply.empty()) {
    report::PlyOptions p;
    if (!cloud) {
      // Apples of many frames share coordinates only in the arm base frame.
      size_t located = 0, in_base = 0;
      for (const auto& fr : frames)
        for (const auto& f : fr.fruits)
          if (f.status == "ok" && f.center_m) located++, in_base += f.center_base_m.has_value();
      p.frame = located > 0 && in_base == located ? report::PlyFrame::kBase : report::PlyFrame::kCamera;
    }
    report::writeApplesPly(o.ply, frames, cloud, p);
    log << "ply: " << o.ply << " (" << (p.frame == report::PlyFrame::kBase ? "arm base frame" : "camera frame") << ")\n";
  }
}

}  // namespace pomona::app
