#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <filesystem>
#include <set>

#include "pomona/error.hpp"
#include "pomona/io/batch_inputs.hpp"
#include "pomona/io/image_file.hpp"
#include "pomona/io/rgbd_frame.hpp"
#include "pomona/io/yolo_labels.hpp"
#include "test_util.hpp"

using namespace pomona;

namespace {

Frame smallFrame() {
  Frame f;
  f.intrinsics.width = 32, f.intrinsics.height = 24;
  f.intrinsics.fx = 30, f.intrinsics.fy = 31, f.intrinsics.cx = 15.5, f.intrinsics.cy = 11.5;
  f.color.width = 32, f.color.height = 24;
  f.color.bgr.resize(32 * 24 * 3);
  for (size_t i = 0; i < f.color.bgr.size(); ++i) f.color.bgr[i] = static_cast<std::uint8_t>(i * 7);
  f.depth.width = 32, f.depth.height = 24;
  f.depth.raw.resize(32 * 24);
  for (size_t i = 0; i < f.depth.raw.size(); ++i)
    f.depth.raw[i] = static_cast<std::uint16_t>(i % 5 == 0 ? 0 : 500 + 37 * i);
  return f;
}

// Expects an Error whose message contains every fragment.
template <typename F>
void expectError(F&& f, std::initializer_list<std::string> fragments) {
  try {
    f();
    FAIL() << "expected pomona::Error";
  } catch (const Error& e) {
    for (const auto& s : fragments) EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(FrameDir, RoundTripIsBitExact) {
  const std::string dir = test::scratch("frame_rt");
  const Frame f = smallFrame();
  io::writeFrameDir(dir, f);
  const Frame g = io::readFrameDir(dir);
  EXPECT_EQ(g.color.bgr, f.color.bgr);
  EXPECT_EQ(g.depth.raw, f.depth.raw);
  EXPECT_DOUBLE_EQ(g.depth.scale_m, 0.001);
  EXPECT_DOUBLE_EQ(g.intrinsics.fx, 30);
  EXPECT_DOUBLE_EQ(g.intrinsics.cy, 11.5);
  EXPECT_EQ(g.intrinsics.width, 32);
}

// io/image_file: the in-memory encodings decode to what went in (PNG exactly; JPEG scaled down
// to the width asked for, never up), and an unreadable file reads as an empty image where a
// report only wants to show it missing.
TEST(ImageFile, EncodingsRoundTrip) {
  const std::string dir = test::scratch("image_file");
  const ColorImage im = smallFrame().color;
  const std::vector<std::uint8_t> png = io::encodePng(im);
  test::writeBytes(dir + "/a.png", std::string(png.begin(), png.end()));
  EXPECT_EQ(io::readColorImage(dir + "/a.png").bgr, im.bgr);
  const std::vector<std::uint8_t> small = io::encodeJpeg(im, 16), same = io::encodeJpeg(im, 100);
  test::writeBytes(dir + "/s.jpg", std::string(small.begin(), small.end()));
  test::writeBytes(dir + "/t.jpg", std::string(same.begin(), same.end()));
  const ColorImage s = io::readColorImage(dir + "/s.jpg"), t = io::readColorImage(dir + "/t.jpg");
  EXPECT_EQ(s.width, 16);
  EXPECT_EQ(s.height, 12);
  EXPECT_EQ(t.width, 32);
  EXPECT_THROW(io::encodePng(ColorImage{}), Error);
  EXPECT_THROW(io::encodeJpeg(im, 0), Error);
  test::writeBytes(dir + "/bad.png", "not a png");
  EXPECT_TRUE(io::readColorImageOrEmpty(dir + "/bad.png").empty());
  EXPECT_TRUE(io::readColorImageOrEmpty(dir + "/missing.png").empty());
  expectError([&] { io::writeColorImage(dir + "/a.unknown", im); }, {"a.unknown", "cannot write colour image"});
  EXPECT_FALSE(std::filesystem::exists(dir + "/a.unknown"));
}

TEST(FrameDir, DistortionAndScaleSurvive) {
  const std::string dir = test::scratch("frame_dist");
  Frame f = smallFrame();
  f.intrinsics.distortion = {0.1, -0.2, 0.001, 0.002, 0.03};
  f.depth.scale_m = 0.0001;
  io::writeFrameDir(dir, f);
  const Frame g = io::readFrameDir(dir);
  EXPECT_DOUBLE_EQ(g.depth.scale_m, 0.0001);
  EXPECT_DOUBLE_EQ(g.intrinsics.distortion[1], -0.2);
  EXPECT_DOUBLE_EQ(g.intrinsics.distortion[4], 0.03);
}

TEST(FrameDir, MissingDirectoryAndFiles) {
  expectError([] { io::readFrameDir("/nonexistent/pomona"); }, {"/nonexistent/pomona", "frame directory not found"});
  const std::string dir = test::scratch("frame_missing");
  expectError([&] { io::readFrameDir(dir); }, {"intrinsics.yaml", "not found"});
  io::writeFrameDir(dir, smallFrame());
  std::filesystem::remove(dir + "/depth.png");
  expectError([&] { io::readFrameDir(dir); }, {"depth.png", "not found"});
}

TEST(FrameDir, UnreadableImage) {
  const std::string dir = test::scratch("frame_garbage");
  io::writeFrameDir(dir, smallFrame());
  test::writeBytes(dir + "/color.png", "this is not a png");
  expectError([&] { io::readFrameDir(dir); }, {"color.png", "cannot be decoded"});
  // A truncated PNG.
  io::writeFrameDir(dir, smallFrame());
  const std::string bytes = test::readBytes(dir + "/depth.png");
  test::writeBytes(dir + "/depth.png", bytes.substr(0, bytes.size() / 3));
  expectError([&] { io::readFrameDir(dir); }, {"depth.png"});
}

TEST(FrameDir, DepthMustBe16Bit) {
  const std::string dir = test::scratch("frame_8bit");
  io::writeFrameDir(dir, smallFrame());
  cv::imwrite(dir + "/depth.png", cv::Mat(24, 32, CV_8UC1, cv::Scalar(9)));
  expectError([&] { io::readFrameDir(dir); }, {"depth.png", "16-bit"});
}

TEST(FrameDir, SizeMismatch) {
  const std::string dir = test::scratch("frame_size");
  io::writeFrameDir(dir, smallFrame());
  cv::imwrite(dir + "/color.png", cv::Mat(20, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
  expectError([&] { io::readFrameDir(dir); }, {"color.png", "32x20", "32x24"});
  io::writeFrameDir(dir, smallFrame());
  cv::imwrite(dir + "/depth.png", cv::Mat(24, 30, CV_16UC1, cv::Scalar(900)));
  expectError([&] { io::readFrameDir(dir); }, {"depth.png", "30x24"});
}

TEST(FrameDir, BadIntrinsics) {
  const std::string dir = test::scratch("frame_intr");
  io::writeFrameDir(dir, smallFrame());
  const std::string y = dir + "/intrinsics.yaml";
  test::writeBytes(y, "%YAML:1.0\n---\nwidth: 32\nheight: 24\nfx: -3\nfy: 31\ncx: 15\ncy: 11\n");
  expectError([&] { io::readFrameDir(dir); }, {"intrinsics.yaml", "fx"});
  test::writeBytes(y, "%YAML:1.0\n---\nwidth: 32\nheight: 24\nfx: 30\ncx: 15\ncy: 11\n");
  expectError([&] { io::readFrameDir(dir); }, {"intrinsics.yaml", "'fy'", "missing"});
  test::writeBytes(y, "%YAML:1.0\n---\nwidth: 32\nheight: 24\nfx: thirty\nfy: 31\ncx: 15\ncy: 11\n");
  expectError([&] { io::readFrameDir(dir); }, {"intrinsics.yaml", "'fx'", "number"});
  test::writeBytes(y, "\x01\x02 not yaml {{{");
  expectError([&] { io::readFrameDir(dir); }, {"intrinsics.yaml"});
  test::writeBytes(y, "%YAML:1.0\n---\nwidth: 32\nheight: 24\nfx: 30\nfy: 31\ncx: 15\ncy: 11\ndepth_scale: 0\n");
  expectError([&] { io::readFrameDir(dir); }, {"depth_scale"});
  test::writeBytes(y, "%YAML:1.0\n---\nwidth: 32\nheight: 24\nfx: 30\nfy: 31\ncx: 15\ncy: 11\ndistortion: [1, 2]\n");
  expectError([&] { io::readFrameDir(dir); }, {"distortion"});
}

TEST(FrameDir, SensorField) {
  const std::string dir = test::scratch("frame_sensor");
  io::writeFrameDir(dir, smallFrame());
  const std::string y = dir + "/intrinsics.yaml";
  const std::string base = "%YAML:1.0\n---\nwidth: 32\nheight: 24\nfx: 30\nfy: 31\ncx: 15\ncy: 11\n";
  EXPECT_EQ(io::readFrameDir(dir).sensor, "");  // not said
  test::writeBytes(y, base + "sensor: azure-kinect\n");
  EXPECT_EQ(io::readFrameDir(dir).sensor, "azure-kinect");
  test::writeBytes(y, base + "model: zed2\n");  // a camera model that names a preset
  EXPECT_EQ(io::readFrameDir(dir).sensor, "zed2");
  test::writeBytes(y, base + "model: my-rig\n");
  EXPECT_EQ(io::readFrameDir(dir).sensor, "");
  test::writeBytes(y, base + "sensor: kinect-v1\n");
  expectError([&] { io::readFrameDir(dir); }, {"intrinsics.yaml", "'sensor'", "azure-kinect"});
  test::writeBytes(y, base + "sensor: 3\n");
  expectError([&] { io::readFrameDir(dir); }, {"intrinsics.yaml", "'sensor'"});
}

TEST(FrameDir, ShippedCameraFilesParse) {
  for (const char* name : {"realsense-d415", "azure-kinect", "zed2"}) {
    const io::CameraFile c = io::readIntrinsicsYaml(test::sourcePath(std::string("calib/") + name + ".yaml"));
    EXPECT_EQ(c.model, name);
    EXPECT_TRUE(c.intrinsics.IsValid());
  }
}

TEST(BatchInputs, ShardsAreContiguousBlocksThatCoverTheList) {
  std::vector<std::string> list;
  for (int i = 0; i < 10; ++i) list.push_back("f" + std::to_string(i));
  for (int n : {1, 3, 4, 10, 13}) {
    std::vector<std::string> joined;
    size_t smallest = 100, largest = 0;
    for (int k = 1; k <= n; ++k) {
      const auto part = io::shardInputs(list, {k, n});
      smallest = std::min(smallest, part.size()), largest = std::max(largest, part.size());
      joined.insert(joined.end(), part.begin(), part.end());
    }
    EXPECT_EQ(joined, list) << n << " shards";
    EXPECT_LE(largest - smallest, 1u);
  }
  EXPECT_EQ(io::parseShard("2/8").index, 2);
  EXPECT_EQ(io::parseShard("2/8").count, 8);
  for (const char* bad : {"0/2", "3/2", "2", "a/b", "-1/2", "1/", "/2", "1/2/3", "99999999/99999999"})
    EXPECT_THROW(io::parseShard(bad), Error) << bad;
}

TEST(BatchInputs, DirectoriesGlobsAndRepeatsExpandSorted) {
  namespace fs = std::filesystem;
  const std::string d = test::scratch("batch_inputs");
  for (const char* f : {"b/intrinsics.yaml", "a/intrinsics.yaml", "c/color.png"}) {
    fs::create_directories(fs::path(d + "/" + f).parent_path());
    test::writeBytes(d + "/" + f, "x");
  }
  test::writeBytes(d + "/z.pcd", "x");
  test::writeBytes(d + "/notes.txt", "x");
  fs::create_directories(d + "/empty");
  // The directory stands for its frame directories and PCDs; a frame directory for itself.
  const io::BatchInputs all = io::expandBatchInputs({d, d + "/a"});
  EXPECT_EQ(all.inputs, (std::vector<std::string>{d + "/a", d + "/b", d + "/c", d + "/z.pcd"}));
  ASSERT_EQ(all.notes.size(), 1u);  // d/a twice
  EXPECT_NE(all.notes[0].find("given more than once"), std::string::npos);
  EXPECT_EQ(io::expandBatchInputs({d + "/[ab]"}).inputs, (std::vector<std::string>{d + "/a", d + "/b"}));
  // A path that does not exist is passed on (its reading fails as that input's error entry).
  EXPECT_EQ(io::expandBatchInputs({d + "/missing.pcd"}).inputs, (std::vector<std::string>{d + "/missing.pcd"}));
  EXPECT_THROW(io::expandBatchInputs({d + "/nothing*"}), Error);
  EXPECT_THROW(io::expandBatchInputs({d + "/empty"}), Error);
  EXPECT_THROW(io::expandBatchInputs({""}), Error);
}

TEST(YoloLabels, ReadsBoxesAndNamesTheBadLine) {
  const std::string dir = test::scratch("labels");
  test::writeBytes(dir + "/a.txt", "0 0.5 0.5 0.2 0.1\n\n0 0.25 0.25 0.5 0.5\n");
  const auto b = io::readYoloLabels(dir + "/a.txt", 100, 200);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_NEAR(b[0].x0, 40, 1e-9);
  EXPECT_NEAR(b[0].y1, 110, 1e-9);
  test::writeBytes(dir + "/empty.txt", "");
  EXPECT_TRUE(io::readYoloLabels(dir + "/empty.txt", 10, 10).empty());
  test::writeBytes(dir + "/bad.txt", "0 0.5 0.5 0.2\n");
  try {
    io::readYoloLabels(dir + "/bad.txt", 10, 10);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(io::readYoloLabels(dir + "/none.txt", 10, 10), Error);
}

TEST(YoloLabels, ValidationPhotosOfATrainingRecord) {
  const std::string dir = test::scratch("val_photos");
  test::writeBytes(dir + "/train.json", R"({"val_photos": ["p1", "p7"], "n_train": 3})");
  EXPECT_EQ(io::readValidationPhotos(dir + "/train.json"), (std::set<std::string>{"p1", "p7"}));
  test::writeBytes(dir + "/bad.json", R"({"val": []})");
  try {
    io::readValidationPhotos(dir + "/bad.json");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("val_photos"), std::string::npos) << e.what();
  }
  EXPECT_THROW(io::readValidationPhotos(dir + "/none.json"), Error);
}
