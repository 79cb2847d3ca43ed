#include "pomona/report/html_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "pomona/error.hpp"
#include "util/format.hpp"
#include "pomona/io/image_file.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::report {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o += c;
    }
  }
  return o;
}

// Numbers in the page: the library's one fixed-decimals formatter, under a short name.
std::string num(double v, int decimals) { return util::fixedDecimals(v, decimals); }

std::string base64(const std::vector<std::uint8_t>& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (size_t i = 0; i < in.size(); i += 3) {
    const std::uint32_t a = in[i], b = i + 1 < in.size() ? in[i + 1] : 0, c = i + 2 < in.size() ? in[i + 2] : 0;
    const std::uint32_t t = (a << 16) | (b << 8) | c;
    out += k[(t >> 18) & 63];
    out += k[(t >> 12) & 63];
    out += i + 1 < in.size() ? k[(t >> 6) & 63] : '=';
    out += i + 2 < in.size() ? k[t & 63] : '=';
  }
  return out;
}

std::vector<double> diameters(const std::vector<ReportFrame>& frames) {
  std::vector<double> d;
  for (const auto& fr : frames) d.insert(d.end(), fr.diameters_mm.begin(), fr.diameters_mm.end());
  return d;
}

std::string className(const std::vector<double>& e, size_t i) {
  if (i == 0) return "&lt; " + num(e[0], 0) + " mm";
  if (i == e.size()) return "&ge; " + num(e.back(), 0) + " mm";
  return num(e[i - 1], 0) + "&ndash;" + num(e[i], 0) + " mm";
}

// Bars of located diameters as inline SVG (id "diameter-histogram"; the bars' fill is the one
// colour the browser test looks for).
std::string histogramSvg(const std::vector<double>& d, double bin) {
  if (d.empty()) return "<p>No apple was located, so there is no size histogram.</p>\n";
  const double lo = std::floor(*std::min_element(d.begin(), d.end()) / bin) * bin;
  const double hi = std::max(lo + bin, std::ceil(*std::max_element(d.begin(), d.end()) / bin) * bin);
  const size_t nbins = std::min<size_t>(400, static_cast<size_t>(std::lround((hi - lo) / bin)) + 1);
  std::vector<size_t> counts(nbins, 0);
  for (double v : d) counts[std::min(nbins - 1, static_cast<size_t>((v - lo) / bin))]++;
  const size_t top = *std::max_element(counts.begin(), counts.end());
  const double W = 720, H = 260, left = 50, bottom = 40, plot_w = W - left - 10, plot_h = H - bottom - 10;
  const double bw = plot_w / static_cast<double>(nbins);
  std::string s = "<svg id=\"diameter-histogram\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(W, 0) +
                  "\" height=\"" + num(H, 0) + "\" role=\"img\" aria-label=\"diameter histogram\">\n";
  s += "<line x1=\"" + num(left, 0) + "\" y1=\"" + num(10 + plot_h, 0) + "\" x2=\"" + num(W - 10, 0) + "\" y2=\"" +
       num(10 + plot_h, 0) + "\" stroke=\"#333\"/>\n";
  for (size_t i = 0; i < nbins; ++i) {
    const double h = plot_h * static_cast<double>(counts[i]) / static_cast<double>(top);
    const double x = left + bw * static_cast<double>(i);
    if (counts[i] > 0)
      s += "<rect class=\"bar\" x=\"" + num(x + 1, 1) + "\" y=\"" + num(10 + plot_h - h, 1) + "\" width=\"" +
           num(std::max(1.0, bw - 2), 1) + "\" height=\"" + num(h, 1) + "\" fill=\"#c0392b\"><title>" +
           num(lo + bin * static_cast<double>(i), 1) + "&ndash;" + num(lo + bin * static_cast<double>(i + 1), 1) +
           " mm: " + std::to_string(counts[i]) + "</title></rect>\n";
    const size_t every = std::max<size_t>(1, nbins / 12);
    if (i % every == 0)
      s += "<text x=\"" + num(x, 1) + "\" y=\"" + num(H - 22, 0) + "\" font-size=\"11\">" +
           num(lo + bin * static_cast<double>(i), bin == std::floor(bin) ? 0 : 1) + "</text>\n";
  }
  s += "<text x=\"" + num(left + plot_w / 2 - 60, 0) + "\" y=\"" + num(H - 4, 0) +
       "\" font-size=\"12\">fitted diameter, mm</text>\n";
  s += "<text x=\"4\" y=\"20\" font-size=\"11\">" + std::to_string(top) + "</text>\n";
  s += "<text x=\"4\" y=\"" + num(10 + plot_h, 0) + "\" font-size=\"11\">0</text>\n</svg>\n";
  return s;
}

std::string thumbnailCell(const ReportFrame& fr, const std::string& report_dir, int width, bool want) {
  if (fr.annotated_png.empty()) return "<td>&ndash;</td>";
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path png = fs::absolute(fr.annotated_png, ec).lexically_normal();
  const std::string link = png.lexically_relative(fs::absolute(report_dir, ec).lexically_normal()).generic_string();
  std::string cell = "<td><a href=\"" + esc(link) + "\">";
  const ColorImage im = want ? io::readColorImageOrEmpty(fr.annotated_png) : ColorImage{};
  if (!im.empty())
    cell +=
        "<img alt=\"" + esc(fr.source) + "\" src=\"data:image/jpeg;base64," + base64(io::encodeJpeg(im, width)) + "\">";
  else
    cell += want ? "image missing" : "image";
  return cell + "</a></td>";
}

const char* kStyle =
    "body{font-family:sans-serif;margin:2em;color:#222}table{border-collapse:collapse;margin:1em 0}"
    "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}td:first-child,th:first-child{text-align:left}"
    ".failed td{background:#fdecea}img{display:block;max-width:none}.generated{color:#777;font-size:90%}";

}  // namespace

bool ReportOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (size_class_edges_mm.size() > 64) return fail("size class edges: at most 64");
  for (size_t i = 0; i < size_class_edges_mm.size(); ++i) {
    const double e = size_class_edges_mm[i];
    if (!(e > 0 && e < 1000)) return fail("size class edges: each must be in (0, 1000) mm, got " + num(e, 3));
    if (i > 0 && !(e > size_class_edges_mm[i - 1])) return fail("size class edges: must be strictly ascending");
  }
  if (!(histogram_bin_mm >= 0.1 && histogram_bin_mm <= 100)) return fail("histogram bin: must be in [0.1, 100] mm");
  if (max_thumbnails < 0) return fail("max thumbnails: must be >= 0");
  if (thumbnail_width_px < 16 || thumbnail_width_px > 4096) return fail("thumbnail width: must be in [16, 4096] px");
  return true;
}

ReportFrame reportFrame(const io::FrameResult& fr) {
  ReportFrame r;
  r.source = fr.source;
  r.error = fr.error;
  r.annotated_png = fr.annotated_png;
  r.detections = fr.fruits.size();
  r.clusters = fr.clusters.size();
  r.planned = fr.pick_order.size();
  for (const auto& f : fr.fruits)
    if (f.status == FruitStatus::ok && f.center_m) r.diameters_mm.push_back(static_cast<float>(2000 * f.radius_m));
  return r;
}

std::vector<size_t> sizeClassCounts(const std::vector<ReportFrame>& frames, const std::vector<double>& edges_mm) {
  std::vector<size_t> counts(edges_mm.size() + 1, 0);
  for (double d : diameters(frames))
    counts[static_cast<size_t>(std::upper_bound(edges_mm.begin(), edges_mm.end(), d) - edges_mm.begin())]++;
  return counts;
}

std::string htmlReport(const std::vector<io::FrameResult>& frames, const ReportOptions& o,
                       const std::string& report_path) {
  std::vector<ReportFrame> r;
  r.reserve(frames.size());
  for (const auto& f : frames) r.push_back(reportFrame(f));
  return htmlReport(r, o, report_path);
}

std::string htmlReport(const std::vector<ReportFrame>& frames, const ReportOptions& o, const std::string& report_path) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("report: " + why);
  std::string report_dir = std::filesystem::path(report_path).parent_path().string();
  if (report_dir.empty()) report_dir = ".";
  size_t failed = 0, detections = 0, clusters = 0, planned = 0;
  for (const auto& fr : frames) {
    failed += !fr.error.empty();
    detections += fr.detections;
    clusters += fr.clusters;
    planned += fr.planned;
  }
  const std::vector<double> d = diameters(frames);
  double mean = 0;
  for (double v : d) mean += v / static_cast<double>(d.size());
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + esc(o.title) +
                  "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n<h1>" + esc(o.title) + "</h1>\n";
  if (!o.generated.empty()) h += "<p class=\"generated\">" + esc(o.generated) + "</p>\n";
  h += "<h2>Totals</h2>\n<table id=\"totals\">\n<tr><th>inputs</th><th>analysed</th><th>failed</th><th>detections</th>"
       "<th>apples located</th><th>mean diameter, mm</th><th>picking clusters</th><th>planned picks</th></tr>\n";
  h += "<tr><td>" + std::to_string(frames.size()) + "</td><td>" + std::to_string(frames.size() - failed) + "</td><td>" +
       std::to_string(failed) + "</td><td>" + std::to_string(detections) + "</td><td>" + std::to_string(d.size()) +
       "</td><td>" + (d.empty() ? std::string("&ndash;") : num(mean, 1)) + "</td><td>" + std::to_string(clusters) +
       "</td><td>" + std::to_string(planned) + "</td></tr>\n</table>\n";
  h += "<h2>Diameters</h2>\n" + histogramSvg(d, o.histogram_bin_mm);
  h += "<h2>Size classes</h2>\n<table id=\"size-classes\">\n<tr><th>class</th><th>apples</th><th>share</th></tr>\n";
  const std::vector<size_t> counts = sizeClassCounts(frames, o.size_class_edges_mm);
  for (size_t i = 0; i < counts.size(); ++i)
    h += "<tr><td>" + className(o.size_class_edges_mm, i) + "</td><td>" + std::to_string(counts[i]) + "</td><td>" +
         (d.empty() ? std::string("&ndash;")
                    : num(100.0 * static_cast<double>(counts[i]) / static_cast<double>(d.size()), 1) + " %") +
         "</td></tr>\n";
  h += "</table>\n<h2>Frames</h2>\n<table id=\"frames\">\n<tr><th>frame</th><th>detections</th><th>apples located</th>"
       "<th>mean diameter, mm</th><th>clusters</th><th>planned</th><th>picture</th></tr>\n";
  int thumbs = 0;
  for (const auto& fr : frames) {
    if (!fr.error.empty()) {
      h += "<tr class=\"failed\"><td>" + esc(fr.source) + "</td><td colspan=\"6\">failed: " + esc(fr.error) +
           "</td></tr>\n";
      continue;
    }
    const std::vector<float>& fd = fr.diameters_mm;
    double m = 0;
    for (double v : fd) m += v / static_cast<double>(fd.size());
    const bool want = !fr.annotated_png.empty() && thumbs < o.max_thumbnails;
    thumbs += want;
    h += "<tr><td>" + esc(fr.source) + "</td><td>" + std::to_string(fr.detections) + "</td><td>" +
         std::to_string(fd.size()) + "</td><td>" + (fd.empty() ? std::string("&ndash;") : num(m, 1)) + "</td><td>" +
         std::to_string(fr.clusters) + "</td><td>" + std::to_string(fr.planned) + "</td>" +
         thumbnailCell(fr, report_dir, o.thumbnail_width_px, want) + "</tr>\n";
  }
  h += "</table>\n";
  if (failed) {
    h += "<h2>Failures</h2>\n<table id=\"failures\">\n<tr><th>input</th><th>reason</th></tr>\n";
    for (const auto& fr : frames)
      if (!fr.error.empty())
        h += "<tr class=\"failed\"><td>" + esc(fr.source) + "</td><td>" + esc(fr.error) + "</td></tr>\n";
    h += "</table>\n";
  }
  return h + "</body>\n</html>\n";
}

void writeHtmlReport(const std::string& path, const std::vector<ReportFrame>& frames, const ReportOptions& options) {
  io::writeTextFileAtomically(path, htmlReport(frames, options, path), "the HTML report");
}

}  // namespace pomona::report
