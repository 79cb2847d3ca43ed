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

BatchSink::BatchSink(const BatchOutputs& o, const OrganizedCloud* cloud) : o_(o), cloud_(cloud) {
  if (!o.out.empty()) json_.emplace(o.out);
  if (!o.csv.empty()) {
    csv_.emplace(o.csv, "the fruits CSV");
    csv_->write(io::fruitsCsvHeader());
  }
}

void BatchSink::add(const io::FrameResult& frame) {
  if (json_) json_->add(frame);
  if (csv_) csv_->write(io::fruitsCsvRows(frame));
  if (!o_.report.empty()) report_.push_back(report::reportFrame(frame));
  if (!o_.ply.empty()) {
    io::FrameResult slim;
    for (const Fruit& f : frame.fruits) {
      if (f.status != FruitStatus::ok || !f.center_m) continue;
      Fruit s;
      s.status = FruitStatus::ok;
      s.center_m = f.center_m;
      s.center_base_m = f.center_base_m;
      s.radius_m = f.radius_m;
      s.cluster = f.cluster;
      slim.fruits.push_back(s);
    }
    ply_.push_back(std::move(slim));
  }
}

void BatchSink::finish(const io::ShardInfo& shard, std::ostream& log) {
  if (json_) json_->finish(shard);
  if (csv_) csv_->commit();
  if (!o_.report.empty()) {
    report::ReportOptions r = reportOptions(o_);
    r.generated = generatedLine();
    report::writeHtmlReport(o_.report, report_, r);
    log << "report: " << o_.report << "\n";
  }
  if (!o_.ply.empty()) {
    report::PlyOptions p;
    if (!cloud_) {
      // Apples of many frames share coordinates only in the arm base frame.
      size_t located = 0, in_base = 0;
      for (const auto& fr : ply_)
        for (const auto& f : fr.fruits) located++, in_base += f.center_base_m.has_value();
      p.frame = located > 0 && in_base == located ? report::PlyFrame::kBase : report::PlyFrame::kCamera;
    }
    report::writeApplesPly(o_.ply, ply_, cloud_, p);
    log << "ply: " << o_.ply << " (" << (p.frame == report::PlyFrame::kBase ? "arm base frame" : "camera frame")
        << ")\n";
  }
}

void writeBatchOutputs(const BatchOutputs& o, const std::vector<io::FrameResult>& frames, const io::ShardInfo& shard,
                       const OrganizedCloud* cloud, std::ostream& log) {
  BatchSink sink(o, cloud);
  for (const auto& f : frames) sink.add(f);
  sink.finish(shard, log);
}

}  // namespace pomona::app
