#include <gtest/gtest.h>

#include <cmath>

#include <pcl/io/pcd_io.h>

#include "pomona/error.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/pcl_adapter.hpp"
#include "test_util.hpp"

using namespace pomona;

namespace {

OrganizedCloud smallCloud(int w = 16, int h = 12) {
  OrganizedCloud c;
  c.width = w, c.height = h;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float z = 0.5f + 0.01f * static_cast<float>(x + y);
      if ((x + 3 * y) % 7 == 0) {
        c.xyz.emplace_back(NAN, NAN, NAN);
      } else {
        c.xyz.emplace_back((x - 8) * z / 20.0f, (y - 6) * z / 20.0f, z);
      }
      c.bgr.push_back({static_cast<std::uint8_t>(x * 9), static_cast<std::uint8_t>(y * 17), 200});
    }
  return c;
}

void expectSame(const OrganizedCloud& a, const OrganizedCloud& b, float tol) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  for (size_t i = 0; i < a.xyz.size(); ++i) {
    ASSERT_EQ(a.valid(i), b.valid(i)) << i;
    if (a.valid(i)) {
      EXPECT_LE((a.xyz[i] - b.xyz[i]).norm(), tol) << i;
    }
    EXPECT_EQ(a.bgr[i], b.bgr[i]) << i;
  }
}

std::string errorOf(const std::string& path) {
  try {
    io::readOrganizedPcd(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Pcd, RoundTripAllEncodings) {
  const std::string dir = test::scratch("pcd_rt");
  const OrganizedCloud c = smallCloud();
  for (auto enc : {io::PcdEncoding::binary, io::PcdEncoding::binary_compressed, io::PcdEncoding::ascii}) {
    const std::string p = dir + "/c" + std::to_string(static_cast<int>(enc)) + ".pcd";
    io::writeOrganizedPcd(p, c, enc);
    expectSame(c, io::readOrganizedPcd(p), enc == io::PcdEncoding::ascii ? 1e-6f : 0.0f);
  }
}

TEST(Pcd, SensorComment) {
  const std::string dir = test::scratch("pcd_sensor");
  const OrganizedCloud c = smallCloud();
  for (auto enc : {io::PcdEncoding::binary, io::PcdEncoding::binary_compressed, io::PcdEncoding::ascii}) {
    const std::string p = dir + "/s" + std::to_string(static_cast<int>(enc)) + ".pcd";
    io::writeOrganizedPcd(p, c, enc, "azure-kinect");
    EXPECT_EQ(io::readPcdSensor(p), "azure-kinect");
    expectSame(c, io::readOrganizedPcd(p), enc == io::PcdEncoding::ascii ? 1e-6f : 0.0f);  // still a valid PCD
    io::writeOrganizedPcd(p, c, enc);
    EXPECT_EQ(io::readPcdSensor(p), "");
  }
  EXPECT_THROW(io::writeOrganizedPcd(dir + "/x.pcd", c, io::PcdEncoding::binary, "kinect-v1"), Error);
  const std::string p = dir + "/bad.pcd";
  io::writeOrganizedPcd(p, c, io::PcdEncoding::ascii);
  std::string text = test::readBytes(p);
  text.insert(text.find('\n') + 1, "# sensor: kinect-v1\n");
  test::writeBytes(p, text);
  try {
    io::readPcdSensor(p);
    FAIL() << "unknown sensor accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pcd"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("azure-kinect"), std::string::npos) << e.what();
  }
}

TEST(Pcd, PclAdapterRoundTrip) {
  const OrganizedCloud c = smallCloud();
  const auto pc = io::toPcl(c);
  EXPECT_EQ(pc.width, 16u);
  EXPECT_EQ(pc.height, 12u);
  EXPECT_FALSE(pc.is_dense);
  expectSame(c, io::fromPcl(pc), 0.0f);
}

TEST(Pcd, MissingAndGarbage) {
  EXPECT_NE(errorOf("/nonexistent/x.pcd").find("not found"), std::string::npos);
  const std::string dir = test::scratch("pcd_bad");
  test::writeBytes(dir + "/g.pcd", "hello world\nthis is not a pcd\n");
  EXPECT_NE(errorOf(dir + "/g.pcd").find("g.pcd"), std::string::npos);
}

TEST(Pcd, TruncatedFilesAreRejected) {
  const std::string dir = test::scratch("pcd_trunc");
  const OrganizedCloud c = smallCloud();
  for (auto enc : {io::PcdEncoding::binary, io::PcdEncoding::binary_compressed, io::PcdEncoding::ascii}) {
    const std::string p = dir + "/t.pcd";
    io::writeOrganizedPcd(p, c, enc);
    const std::string bytes = test::readBytes(p);
    test::writeBytes(p, bytes.substr(0, bytes.size() - bytes.size() / 4));
    const std::string e = errorOf(p);
    EXPECT_NE(e.find("truncated"), std::string::npos) << static_cast<int>(enc) << ": " << e;
    EXPECT_NE(e.find("t.pcd"), std::string::npos);
  }
}

TEST(Pcd, UnorganizedRejectedWhereOrganizedRequired) {
  const std::string dir = test::scratch("pcd_unorg");
  OrganizedCloud c = smallCloud();
  c.width = c.width * c.height;
  c.height = 1;
  io::writeOrganizedPcd(dir + "/u.pcd", c);
  const std::string e = errorOf(dir + "/u.pcd");
  EXPECT_NE(e.find("not organized"), std::string::npos) << e;
  EXPECT_EQ(io::readPcd(dir + "/u.pcd").xyz.size(), c.xyz.size());
}

TEST(Pcd, HeaderInconsistencies) {
  const std::string dir = test::scratch("pcd_hdr");
  const std::string head = "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  test::writeBytes(dir + "/a.pcd",
                   head + "WIDTH 2\nHEIGHT 2\nPOINTS 5\nDATA ascii\n1 2 3\n1 2 3\n1 2 3\n1 2 3\n1 2 3\n");
  EXPECT_NE(errorOf(dir + "/a.pcd").find("POINTS"), std::string::npos);
  test::writeBytes(dir + "/b.pcd", head + "WIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA ascii\n1 2 3\n1 2\n1 2 3\n1 2 3\n");
  EXPECT_NE(errorOf(dir + "/b.pcd").find("row 2"), std::string::npos);
  test::writeBytes(dir + "/c.pcd",
                   "VERSION .7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 2\nPOINTS 2\nDATA "
                   "ascii\n1 2 3\n1 2 3\n");
  EXPECT_NE(errorOf(dir + "/c.pcd").find("x y z"), std::string::npos);
  // XYZ only (no colour) organized: readable, black colour.
  test::writeBytes(dir + "/d.pcd",
                   head + "WIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA ascii\n1 2 3\nnan nan nan\n1 2 3\n1 2 4\n");
  const OrganizedCloud d = io::readOrganizedPcd(dir + "/d.pcd");
  EXPECT_EQ(d.countValid(), 3u);
  EXPECT_EQ(d.bgr[0][0], 0);
}

// Found by fuzz_pcd (fuzz/regressions/pcd/): a TYPE the format does not define made PCL
// allocate terabytes; headers that declare more than the limits never reach an allocation.
TEST(Pcd, HostileHeadersAreRefusedBeforeAllocating) {
  const std::string dir = test::scratch("pcd_hostile");
  const std::string head = "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F %U\nCOUNT 1 1 1 1\n";
  test::writeBytes(dir + "/t.pcd", head + "WIDTH 4\nHEIGHT 3\nPOINTS 12\nDATA binary\n" + std::string(192, '\0'));
  EXPECT_NE(errorOf(dir + "/t.pcd").find("TYPE '%U'"), std::string::npos) << errorOf(dir + "/t.pcd");
  const std::string xyz = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  test::writeBytes(dir + "/big.pcd", xyz + "WIDTH 100000\nHEIGHT 100000\nDATA binary\n");
  EXPECT_NE(errorOf(dir + "/big.pcd").find("exceeds the limit"), std::string::npos) << errorOf(dir + "/big.pcd");
  io::InputLimits small;
  small.max_cloud_points = 10;
  EXPECT_THROW(io::readPcd(dir + "/t.pcd", small), Error);
  test::writeBytes(dir + "/neg.pcd", xyz + "WIDTH -4\nHEIGHT 3\nDATA ascii\n");
  EXPECT_NE(errorOf(dir + "/neg.pcd").find("WIDTH"), std::string::npos) << errorOf(dir + "/neg.pcd");
}

// Pomona reads PCD payloads itself (PCL 1.13 parses header keys inside binary data: a payload
// line "WIDTH 100000" made it allocate 12 GB). On valid files both readers must agree exactly.
TEST(Pcd, OwnReaderAgreesWithPclOnValidFiles) {
  const std::string dir = test::scratch("pcd_agree");
  const OrganizedCloud c = smallCloud(24, 18);
  std::vector<std::string> files = {test::sourcePath("data/samples/zed2_orchard.pcd")};
  for (auto [name, enc] : {std::pair{"a.pcd", io::PcdEncoding::ascii}, std::pair{"b.pcd", io::PcdEncoding::binary},
                           std::pair{"c.pcd", io::PcdEncoding::binary_compressed}}) {
    io::writeOrganizedPcd(dir + "/" + name, c, enc);
    files.push_back(dir + "/" + name);
  }
  for (const auto& f : files) {
    pcl::PointCloud<pcl::PointXYZRGB> pc;
    ASSERT_EQ(pcl::io::loadPCDFile(f, pc), 0) << f;
    const OrganizedCloud ours = io::readOrganizedPcd(f);
    ASSERT_EQ(ours.width, static_cast<int>(pc.width)) << f;
    ASSERT_EQ(ours.height, static_cast<int>(pc.height)) << f;
    for (size_t i = 0; i < pc.size(); ++i) {
      const Eigen::Vector3f p = pc[i].getVector3fMap();
      ASSERT_EQ(ours.valid(i), std::isfinite(p.z())) << f << " " << i;
      if (ours.valid(i)) {
        ASSERT_EQ(ours.xyz[i], p) << f << " " << i;
      }
      ASSERT_EQ(ours.bgr[i][0], pc[i].b) << f << " " << i;
      ASSERT_EQ(ours.bgr[i][2], pc[i].r) << f << " " << i;
    }
  }
  // The payload that misled PCL: header keys inside binary data are data to Pomona.
  const std::string hdr =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 3\nPOINTS 12\nDATA binary\n";
  std::string body = "\nWIDTH 100000\nHEIGHT 10000\nPOINTS 1000000000\nFIELDS a b\n";
  body.resize(144, '\0');
  test::writeBytes(dir + "/keys_in_data.pcd", hdr + body);
  const OrganizedCloud k = io::readOrganizedPcd(dir + "/keys_in_data.pcd");
  EXPECT_EQ(k.width, 4);
  EXPECT_EQ(k.height, 3);
}
