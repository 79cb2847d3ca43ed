// Reports people look at (issue 11): annotated images, the HTML report in a real headless
// browser, and the PLY that CloudCompare and MeshLab open (read back here by PCL's reader).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <regex>

#include <pcl/PolygonMesh.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <pcl/conversions.h>

#include "pomona/error.hpp"
#include "pomona/io/ply_mesh.hpp"
#include "pomona/io/rgbd_frame.hpp"
#include "pomona/report/annotate.hpp"
#include "pomona/report/html_report.hpp"
#include "pomona/report/ply_export.hpp"
#include "scene_util.hpp"
#include "test_util.hpp"

using namespace pomona;

namespace {

Fruit locatedFruit(const std::string& id, const Eigen::Vector3d& c, double r, int cluster, int rank) {
  Fruit f;
  f.id = id;
  f.status = FruitStatus::ok;
  f.center_m = c;
  f.radius_m = r;
  f.cluster = cluster;
  f.pick_rank = rank;
  f.detection.box_px = {0, 0, 10, 10};
  return f;
}

io::FrameResult frameWith(const std::string& source, const std::vector<double>& diameters_mm) {
  io::FrameResult fr;
  fr.source = source;
  fr.camera = test::testIntrinsics(320, 240, 300);
  for (size_t i = 0; i < diameters_mm.size(); ++i)
    fr.fruits.push_back(locatedFruit("a" + std::to_string(i), {0.1 * static_cast<double>(i), 0, 1.0},
                                     diameters_mm[i] / 2000, 0, static_cast<int>(i)));
  return fr;
}

ColorImage blank(int w, int h) {
  ColorImage im;
  im.width = w, im.height = h;
  im.bgr.assign(static_cast<size_t>(w) * h * 3, 0);
  return im;
}

}  // namespace

TEST(Annotate, ImageNamesAreStableDistinctAndSafe) {
  const std::string a = report::annotatedImageName("orchard/row1/f0007");
  EXPECT_EQ(a, report::annotatedImageName("orchard/row1/f0007"));
  EXPECT_NE(a, report::annotatedImageName("orchard/row2/f0007"));  // same last component
  EXPECT_EQ(a.rfind("f0007-", 0), 0u) << a;
  EXPECT_EQ(a.size(), std::string("f0007-").size() + 16 + 4) << a;
  EXPECT_EQ(report::annotatedImageName("a b/c d:e.pcd").rfind("c_d_e.pcd-", 0), 0u);
  EXPECT_EQ(report::annotatedImageName("frames/x/").rfind("x-", 0), 0u);
}

TEST(Annotate, SphereOutlineIsTheProjectedSilhouette) {
  // An apple straight ahead: its silhouette is a circle of radius f r / sqrt(d² - r²) pixels.
  io::FrameResult fr = frameWith("t", {});
  const Eigen::Vector3d c(0, 0, 0.5);
  const double r = 0.04;
  fr.fruits.push_back(locatedFruit("a0", c, r, 2, 0));
  fr.fruits[0].detection.box_px = {100, 60, 110, 70};  // the box away from the outline
  const ColorImage out = report::annotateFrame(blank(320, 240), fr);
  const auto colour = report::clusterColour(2);
  const double expect = 300 * r / std::sqrt(c.squaredNorm() - r * r);
  int n = 0;
  double worst = 0;
  for (int y = 0; y < 200; ++y)  // above the legend
    for (int x = 0; x < 320; ++x) {
      const auto* p = out.at(x, y);
      if (p[0] == colour[0] && p[1] == colour[1] && p[2] == colour[2]) {
        ++n;
        worst = std::max(worst, std::abs(std::hypot(x - 160.0, y - 120.0) - expect));
      }
    }
  EXPECT_GT(n, 100);
  EXPECT_LT(worst, 2.5) << "outline off the silhouette by " << worst << " px (radius " << expect << ")";
}

TEST(Annotate, RefusesAnImageOfAnotherSize) {
  EXPECT_THROW(report::annotateFrame(blank(100, 100), frameWith("t", {70})), Error);
  EXPECT_THROW(report::annotateFrame(ColorImage{}, frameWith("t", {70})), Error);
}

TEST(HtmlReport, CountsSizeClassesAndEscapes) {
  std::vector<io::FrameResult> frames = {frameWith("<script>alert(1)</script>", {59.9, 60.0, 64.9, 80.0, 95.0})};
  io::FrameResult failed;
  failed.source = "bad.pcd";
  failed.error = "bad.pcd: truncated";
  frames.push_back(failed);
  frames[0].fruits.push_back(frames[0].fruits[0]);
  frames[0].fruits.back().status = FruitStatus::too_few_points;  // not located: neither sized nor counted
  std::vector<report::ReportFrame> rf;
  for (const auto& f : frames) rf.push_back(report::reportFrame(f));
  EXPECT_EQ(report::sizeClassCounts(rf, {60, 65, 70, 75, 80}), (std::vector<size_t>{1, 2, 0, 0, 0, 2}));
  report::ReportOptions o;
  const std::string h = report::htmlReport(frames, o, "out/report.html");
  EXPECT_EQ(h.find("<script>"), std::string::npos);  // escaped, and the report has no script
  EXPECT_NE(h.find("&lt;script&gt;"), std::string::npos);
  EXPECT_NE(h.find("id=\"diameter-histogram\""), std::string::npos);
  EXPECT_NE(h.find("bad.pcd: truncated"), std::string::npos);
  EXPECT_NE(h.find("60&ndash;65 mm</td><td>2</td><td>40.0 %"), std::string::npos) << h;
  o.size_class_edges_mm = {70, 60};
  EXPECT_THROW(report::htmlReport(frames, o, "r.html"), Error);
  o = {};
  o.histogram_bin_mm = 0;
  EXPECT_FALSE(o.IsValid());
}

TEST(HtmlReport, ThumbnailsEmbeddedAndLinkedRelativeToTheReport) {
  const std::string d = test::scratch("report_thumbs");
  std::vector<io::FrameResult> frames = {frameWith("f1", {70}), frameWith("f2", {72}), frameWith("f3", {74})};
  std::filesystem::create_directories(d + "/img");
  io::writeColorImage(d + "/img/f1.png", blank(320, 240));
  frames[0].annotated_png = d + "/img/f1.png";
  frames[1].annotated_png = d + "/img/gone.png";  // missing: said so, no failure
  frames[2].annotated_png = d + "/img/f1.png";
  report::ReportOptions o;
  o.max_thumbnails = 2;
  const std::string h = report::htmlReport(frames, o, d + "/report.html");
  EXPECT_NE(h.find("<a href=\"img/f1.png\"><img alt=\"f1\" src=\"data:image/jpeg;base64,"), std::string::npos) << h;
  EXPECT_NE(h.find("image missing"), std::string::npos);
  // The third frame is over max_thumbnails: linked, not embedded.
  EXPECT_NE(h.find("<a href=\"img/f1.png\">image</a>"), std::string::npos);
}

// A real browser: chromium --headless loads the report without a console message and its
// screenshot shows the histogram's bars. The same check on a page with a script error fails,
// so the check itself is shown to see errors.
TEST(HtmlReport, OpensInAHeadlessBrowser) {
  if (std::system("command -v chromium > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "chromium is not installed (scripts/install-deps.sh installs it)";
  const std::string d = test::scratch("report_browser");
  std::vector<io::FrameResult> frames = {frameWith("f1", {62, 66, 67, 70, 71, 71.5, 74, 78, 83})};
  test::writeBytes(d + "/report.html", report::htmlReport(frames, {}, d + "/report.html"));
  test::writeBytes(d + "/broken.html", "<!DOCTYPE html><html><body><script>nosuchfunction();</script></body></html>");
  auto browse = [&](const std::string& page, const std::string& shot) {
    const std::string log = d + "/" + shot + ".log";
    const std::string cmd =
        "timeout 120 chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir=" + d +
        "/profile --window-size=1000,900 --enable-logging=stderr --v=0 --screenshot=" + d + "/" + shot + " file://" +
        d + "/" + page + " > " + log + " 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << test::readBytes(log);
    return test::readBytes(log);
  };
  const std::string broken_log = browse("broken.html", "broken.png");
  EXPECT_NE(broken_log.find(":CONSOLE"), std::string::npos) << "the console check sees nothing:\n" << broken_log;
  const std::string log = browse("report.html", "report.png");
  EXPECT_EQ(log.find(":CONSOLE"), std::string::npos) << log;
  const ColorImage shot = io::readColorImage(d + "/report.png");
  ASSERT_FALSE(shot.empty());
  size_t bar = 0;  // pixels of the bars' #c0392b
  for (int y = 0; y < shot.height; ++y)
    for (int x = 0; x < shot.width; ++x) {
      const auto* p = shot.at(x, y);
      bar += std::abs(p[2] - 0xc0) < 8 && std::abs(p[1] - 0x39) < 8 && std::abs(p[0] - 0x2b) < 8;
    }
  EXPECT_GT(bar, 5000u) << "no histogram in the screenshot";
}

TEST(Ply, PclReadsTheCloudAndOutwardSphereMeshes) {
  const std::string d = test::scratch("report_ply");
  OrganizedCloud cloud;
  cloud.width = 4, cloud.height = 2;
  cloud.xyz.assign(8, Eigen::Vector3f(0.1f, 0.2f, 1.0f));
  cloud.bgr.assign(8, {10, 20, 30});
  cloud.xyz[3].z() = std::nanf("");  // no depth: left out
  io::FrameResult fr = frameWith("f", {70, 80});
  fr.fruits.push_back(fr.fruits[0]);
  fr.fruits.back().status = FruitStatus::too_few_points;  // not located: no sphere
  report::PlyOptions o;
  o.sphere_segments = 12;
  report::writeApplesPly(d + "/a.ply", {fr}, &cloud, o);
  pcl::PolygonMesh mesh;
  ASSERT_EQ(pcl::io::loadPLYFile(d + "/a.ply", mesh), 0);
  pcl::PointCloud<pcl::PointXYZRGB> pts;
  pcl::fromPCLPointCloud2(mesh.cloud, pts);
  const size_t per_sphere = 12 * 5 + 2;
  ASSERT_EQ(pts.size(), 7 + 2 * per_sphere);
  ASSERT_EQ(mesh.polygons.size(), 2u * 12 * 2 * 5);
  EXPECT_EQ(pts[0].r, 30);
  EXPECT_EQ(pts[0].b, 10);
  for (const auto& poly : mesh.polygons) {
    ASSERT_EQ(poly.vertices.size(), 3u);
    const auto v = [&](int k) { return pts[poly.vertices[static_cast<size_t>(k)]].getVector3fMap().cast<double>(); };
    const size_t sphere = (poly.vertices[0] - 7) / per_sphere;
    const Eigen::Vector3d c = *fr.fruits[sphere].center_m;
    const Eigen::Vector3d n = (v(1) - v(0)).cross(v(2) - v(0));
    EXPECT_GT(n.dot((v(0) + v(1) + v(2)) / 3 - c), 0) << "an inward face";
    EXPECT_NEAR((v(0) - c).norm(), fr.fruits[sphere].radius_m, 1e-6);
  }
  EXPECT_THROW(report::writeApplesPly(d + "/b.ply", {fr}, &cloud, {report::PlyFrame::kBase}), Error);
}

// io/ply_mesh: the byte layout on its own (one vertex is 19 bytes, one face 13), and meshes it
// cannot write faithfully refused before a file is made.
TEST(Ply, MeshBytesAndRefusals) {
  io::PlyMesh m;
  m.comment = "three points";
  m.vertices = {{0, 0, 1, 255, 0, 0, 0}, {1, 0, 1, 0, 255, 0, 0}, {0, 1, 1, 0, 0, 255, 2}};
  m.faces = {{0, 1, 2}};
  const std::string bytes = io::plyBytes(m);
  const size_t end = bytes.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const size_t header = end + 11;
  EXPECT_NE(bytes.find("comment three points\nelement vertex 3\n"), std::string::npos);
  EXPECT_EQ(bytes.size() - header, 3 * 19 + 13u);
  EXPECT_EQ(static_cast<unsigned char>(bytes[header + 12]), 255);  // the first vertex's red
  const std::string d = test::scratch("report_ply_bad");
  io::PlyMesh bad = m;
  bad.faces = {{0, 1, 3}};
  EXPECT_NE(test::errorOf([&] { io::writePly(d + "/bad.ply", bad); }).find("outside the 3 vertices"),
            std::string::npos);
  bad = m;
  bad.comment = "two\nlines";
  EXPECT_NE(test::errorOf([&] { io::writePly(d + "/bad.ply", bad); }).find("one line"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(d + "/bad.ply"));
}
