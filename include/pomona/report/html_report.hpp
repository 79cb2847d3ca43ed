#pragma once
// The batch report for a grower (`pomona analyze --report`, `pomona report merge --report`):
// one self-contained HTML file that opens offline (no script, no network: the histogram is
// inline SVG, the thumbnails are embedded JPEGs linking to the annotated images).
#include <string>
#include <vector>

#include "pomona/io/json.hpp"

namespace pomona::report {

struct ReportOptions {
  // Size classes by fitted diameter, millimetres, ascending: {60, 65} gives < 60, 60–65, >= 65.
  std::vector<double> size_class_edges_mm{60, 65, 70, 75, 80};
  double histogram_bin_mm = 2.5;  // width of one histogram bar
  int max_thumbnails = 500;       // frames after this many are listed without a thumbnail
  int thumbnail_width_px = 240;
  std::string title = "Pomona orchard report";
  std::string generated;  // a line saying when and by what it was made; "" = none

  // True when the edges are finite, strictly ascending in (0, 1000) mm and at most 64, the bin
  // in [0.1, 100] mm, max_thumbnails >= 0 and the thumbnail width in [16, 4096]; else why.
  bool IsValid(std::string* why = nullptr) const;
};

// What the report keeps of a frame: its counts and located diameters, a few hundred bytes, so
// that a batch of any size can be reported.
struct ReportFrame {
  std::string source, error, annotated_png;
  size_t detections = 0, clusters = 0, planned = 0;
  std::vector<float> diameters_mm;  // of the fruits with status "ok"
};
ReportFrame reportFrame(const io::FrameResult& frame);

// Counts per frame and in total (detections, apples located, clusters, planned), a histogram
// of the located apples' diameters, the size-class table, a row per frame with its thumbnail
// (read from the frame's annotated_png; links are relative to report_path's directory) and the
// frames that failed with their reasons. Only fruits with status "ok" are sized and counted as
// located. Throws pomona::Error when the options are not valid.
std::string htmlReport(const std::vector<ReportFrame>& frames, const ReportOptions& options,
                       const std::string& report_path);
std::string htmlReport(const std::vector<io::FrameResult>& frames, const ReportOptions& options,
                       const std::string& report_path);
// The same, written through a temporary (io/safe_output.hpp).
void writeHtmlReport(const std::string& path, const std::vector<ReportFrame>& frames, const ReportOptions& options);

// Located apples per size class: counts[i] for class i of the edges (edges.size() + 1 classes).
std::vector<size_t> sizeClassCounts(const std::vector<ReportFrame>& frames, const std::vector<double>& edges_mm);

}  // namespace pomona::report
