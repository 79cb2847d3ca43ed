// io/safe_output: outputs never replace inputs, and a failed write never leaves half a file.
#include <gtest/gtest.h>

#include <filesystem>

#include "pomona/error.hpp"
#include "pomona/io/input_limits.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/safe_output.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace pomona;
using pomona::test::readBytes;
using pomona::test::writeBytes;

namespace {

size_t entries(const std::string& dir) {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

}  // namespace

TEST(SafeOutput, SameFileAfterLinksIsRefused) {
  const std::string d = test::scratch("safe_same");
  writeBytes(d + "/in.json", "{}");
  fs::create_symlink(d + "/in.json", d + "/sym.json");
  fs::create_hard_link(d + "/in.json", d + "/hard.json");
  const std::vector<io::NamedPath> in{{d + "/in.json", "input"}};
  for (const char* name : {"/in.json", "/sym.json", "/hard.json", "/./in.json"})
    EXPECT_THROW(io::checkOutputPaths(in, {{d + name, "--out"}}), Error) << name;
  EXPECT_NO_THROW(io::checkOutputPaths(in, {{d + "/other.json", "--out"}, {"", "--map-out"}}));
  EXPECT_THROW(io::checkOutputPaths(in, {{d + "/a.json", "--out"}, {d + "/a.json", "--map-out"}}), Error);
  EXPECT_THROW(io::checkOutputPaths(in, {{d, "--out"}}), Error);  // a directory
  try {
    io::checkOutputPaths(in, {{d + "/sym.json", "--out"}});
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--out"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("refusing to overwrite an input"), std::string::npos) << e.what();
  }
}

TEST(SafeOutput, FailedWriteKeepsTheOldFile) {
  const std::string d = test::scratch("safe_atomic");
  writeBytes(d + "/r.json", "old");
  EXPECT_THROW(io::writeFileAtomically(d + "/r.json",
                                       [](const std::string& tmp) {
                                         writeBytes(tmp, "half");
                                         throw Error("disk full");
                                       }),
               Error);
  EXPECT_EQ(readBytes(d + "/r.json"), "old");
  EXPECT_EQ(entries(d), 1u);  // no temporary left behind
  io::writeFileAtomically(d + "/r.json", [](const std::string& tmp) {
    EXPECT_EQ(fs::path(tmp).extension(), ".json");  // writers that pick the format by extension
    writeBytes(tmp, "new");
  });
  EXPECT_EQ(readBytes(d + "/r.json"), "new");
  EXPECT_EQ(entries(d), 1u);
  EXPECT_THROW(io::writeFileAtomically(d + "/no/such/dir/r.json", [](const std::string&) {}), Error);
}

TEST(SafeOutput, NonFiniteResultsAreNeverWritten) {
  const std::string d = test::scratch("safe_nan");
  io::FrameResult fr;
  Fruit f;
  f.id = "a0";
  f.center_m = Eigen::Vector3d(0.1, 0.2, 0.5);
  f.center_base_m = Eigen::Vector3d(std::nan(""), 0, 0);
  fr.fruits.push_back(f);
  try {
    io::writeResultsJson(d + "/r.json", {fr});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("center_base_m"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(d + "/r.json"));
}

TEST(SafeOutput, DirectoryIsAllOrNothing) {
  const std::string parent = test::scratch("safe_dir");
  const std::string out = parent + "/scene";
  // A writer that fails after some files (truth.json unwritable): nothing is left behind.
  EXPECT_THROW(io::writeDirectoryAtomically(out, false,
                                            [](const std::string& tmp) {
                                              writeBytes(tmp + "/color.png", "x");
                                              writeBytes(tmp + "/depth.png", "x");
                                              throw Error("truth.json: cannot open for writing");
                                            }),
               Error);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(entries(parent), 0u);
  io::writeDirectoryAtomically(out, false, [](const std::string& tmp) { writeBytes(tmp + "/a.txt", "1"); });
  EXPECT_EQ(readBytes(out + "/a.txt"), "1");
  // Not empty now: refused without overwrite, merged with it.
  EXPECT_THROW(io::writeDirectoryAtomically(out, false, [](const std::string&) {}), Error);
  io::writeDirectoryAtomically(out, true, [](const std::string& tmp) { writeBytes(tmp + "/b.txt", "2"); });
  EXPECT_EQ(readBytes(out + "/a.txt"), "1");
  EXPECT_EQ(readBytes(out + "/b.txt"), "2");
  EXPECT_EQ(entries(parent), 1u);
  // --force merges subdirectories: a user's other files in images/ survive.
  fs::create_directories(out + "/images");
  writeBytes(out + "/images/mine.png", "user");
  io::writeDirectoryAtomically(out, true, [](const std::string& tmp) {
    fs::create_directories(tmp + "/images");
    writeBytes(tmp + "/images/view_00.png", "new");
  });
  EXPECT_EQ(readBytes(out + "/images/mine.png"), "user");
  EXPECT_EQ(readBytes(out + "/images/view_00.png"), "new");
  // A file where the user has a directory is refused, not deleted.
  fs::create_directories(out + "/truth.json");
  EXPECT_THROW(
      io::writeDirectoryAtomically(out, true, [](const std::string& tmp) { writeBytes(tmp + "/truth.json", "{}"); }),
      Error);
  EXPECT_TRUE(fs::is_directory(out + "/truth.json"));
  EXPECT_EQ(entries(parent), 1u);
}

TEST(InputLimits, CheckedProductAndValidation) {
  std::int64_t p = 0;
  EXPECT_TRUE(io::checkedProduct(640, 480, 1'000'000, &p));
  EXPECT_EQ(p, 307200);
  EXPECT_FALSE(io::checkedProduct(100000, 100000, 64'000'000, &p));
  EXPECT_FALSE(
      io::checkedProduct(std::numeric_limits<std::int64_t>::max(), 3, std::numeric_limits<std::int64_t>::max(), &p));
  EXPECT_FALSE(io::checkedProduct(-1, 3, 100, &p));
  io::InputLimits l;
  std::string why;
  EXPECT_TRUE(l.IsValid(&why));
  l.max_pose_translation_m = std::nan("");
  EXPECT_FALSE(l.IsValid(&why));
  EXPECT_NE(why.find("max_pose_translation_m"), std::string::npos);
}
