// The bad-input matrix: every `pomona` subcommand fed malformed, hostile or mistaken input.
// Each row says the exit code and a fragment of the one-line reason it must give; after every
// row the fixture files (the user's inputs) must be byte-identical, the program must not have
// died of a signal or hung, printed "unexpected error", or used more than twice the memory of
// a good run.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <sstream>
#include <thread>

#include "pomona/io/rgbd_frame.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using pomona::test::readBytes;
using pomona::test::writeBytes;

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

struct CliRun {
  int code = -1;        // exit code; -1 when killed by a signal or the time limit
  std::string out;      // stdout + stderr
  long max_rss_kb = 0;  // peak resident memory of the process
  bool hung = false;
};

// Runs the CLI with arguments split on spaces (fixture paths have none), with a time limit.
CliRun cli(const std::string& args, int limit_s = 120) {
  std::vector<std::string> words{POMONA_CLI};
  std::istringstream ss(args);
  for (std::string w; ss >> w;) words.push_back(w);
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  int fds[2];
  if (pipe(fds) != 0) return {};
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(fds[1]);
  fcntl(fds[0], F_SETFL, O_NONBLOCK);
  CliRun r;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(limit_s);
  int status = 0;
  struct rusage ru {};
  for (;;) {
    char buf[4096];
    ssize_t n;
    while ((n = read(fds[0], buf, sizeof buf)) > 0) r.out.append(buf, static_cast<size_t>(n));
    const pid_t done = wait4(pid, &status, WNOHANG, &ru);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      wait4(pid, &status, 0, &ru);
      r.hung = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  char buf[4096];
  ssize_t n;
  while ((n = read(fds[0], buf, sizeof buf)) > 0) r.out.append(buf, static_cast<size_t>(n));
  close(fds[0]);
  r.code = !r.hung && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.max_rss_kb = ru.ru_maxrss;
  return r;
}

// The fixture: copies of the bundled samples and a small synthetic calibration set.
class BadInput : public ::testing::Test {
 protected:
  // ctest runs each test in its own process, two at a time: each process has its own fixture.
  static void SetUpTestSuite() {
    root_ = pomona::test::scratch("bad_input/" + std::to_string(getpid()));
    const std::string samples = pomona::test::sourcePath("data/samples");
    fs::copy(samples + "/d415_orchard", fr(), fs::copy_options::recursive);
    fs::copy_file(samples + "/zed2_orchard.pcd", root_ + "/z.pcd");
    fs::copy_file(samples + "/d415_orchard/detections.json", root_ + "/d.json");
    fs::copy_file(samples + "/d415_orchard/color.png", root_ + "/in.png");
    const CliRun good = cli("analyze " + fr() + " --out " + root_ + "/good.json");
    ASSERT_EQ(good.code, 0) << good.out;
    good_rss_kb_ = good.max_rss_kb;
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  void SetUp() override {
    if (needsCalibrationSet()) cal_dir();
    snapshot_ = snapshot();
  }
  static bool needsCalibrationSet() {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    return name != "PcdHeadersThatLie" && name != "EmptyOrAbsurdDepthIsSaid" && name != "FilesystemFailuresNameThePath";
  }

  // Every row leaves every fixture file as it was and ends cleanly.
  void TearDown() override {
    for (const auto& [path, bytes] : snapshot_) EXPECT_TRUE(readBytes(path) == bytes) << path << " was changed";
    std::map<std::string, std::string> now = snapshot();
    for (const auto& [path, bytes] : now)
      EXPECT_TRUE(snapshot_.count(path) || path.find(".pomona-tmp") == std::string::npos) << path << " left behind";
  }

  static std::map<std::string, std::string> snapshot() {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(root_)) {
      std::error_code ec;  // rows make link loops on purpose: skip every link
      if (!e.is_symlink(ec) && e.is_regular_file(ec)) files[e.path().string()] = readBytes(e.path().string());
    }
    return files;
  }

  // Runs a row: exit code, a fragment of the reason, no crash / hang / unexpected error, and
  // memory within twice a good analysis of the sample frame.
  static CliRun expect(const std::string& args, int code, const std::string& fragment) {
    const CliRun r = cli(args);
    EXPECT_FALSE(r.hung) << args;
    EXPECT_EQ(r.code, code) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(fragment), std::string::npos) << args << "\n" << r.out;
    EXPECT_EQ(r.out.find("unexpected error"), std::string::npos) << args << "\n" << r.out;
    if (!kSanitized) {  // ASan's quarantine inflates RSS
      EXPECT_LE(r.max_rss_kb, 2 * good_rss_kb_) << args;
    }
    return r;
  }

  static std::string fr() { return root_ + "/fr"; }
  // A small synthetic hand-eye set, rendered on first use (part of the protected fixture).
  static std::string cal_dir() {
    const std::string d = root_ + "/cal";
    if (!fs::exists(d)) {
      const CliRun r = cli("synth calib --mode eye-in-hand --views 6 --out " + d);
      EXPECT_EQ(r.code, 0) << r.out;
    }
    return d;
  }
  // A scratch directory for one row's own files (not part of the protected fixture).
  static std::string scratch(const std::string& name) {
    const std::string d = root_ + "/scratch/" + name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }
  static std::string handeye(const std::string& poses, const std::string& extra = "", std::string board = "") {
    if (board.empty()) board = cal_dir() + "/board.yaml";
    return "calibrate handeye --images " + cal_dir() + "/images --poses " + poses + " --board " + board +
           " --intrinsics " + cal_dir() + "/intrinsics.yaml --mode eye-in-hand " + extra;
  }
  // The calibration poses with row `row` (1-based, after the header) replaced.
  static std::string posesWithRow(const std::string& name, int row, const std::string& replacement) {
    std::istringstream in(readBytes(cal_dir() + "/poses.csv"));
    std::string out, line;
    for (int n = 0; std::getline(in, line); ++n) out += (n == row ? replacement : line) + "\n";
    const std::string path = scratch(name) + "/poses.csv";
    writeBytes(path, out);
    return path;
  }
  // A copy of the sample frame directory with one file replaced.
  static std::string frameWith(const std::string& name, const std::string& file, const std::string& bytes) {
    const std::string d = scratch(name) + "/fr";
    fs::copy(fr(), d, fs::copy_options::recursive);
    writeBytes(d + "/" + file, bytes);
    return d;
  }
  static std::string pcdHeader(const std::string& fields, const std::string& size, const std::string& type,
                               const std::string& wh, const std::string& data) {
    std::string count;
    std::istringstream names(fields);
    for (std::string f; names >> f;) count += count.empty() ? "1" : " 1";
    return "VERSION 0.7\nFIELDS " + fields + "\nSIZE " + size + "\nTYPE " + type + "\nCOUNT " + count + "\n" + wh +
           "\nVIEWPOINT 0 0 0 1 0 0 0\nDATA " + data + "\n";
  }

  static std::string root_;
  static long good_rss_kb_;
  std::map<std::string, std::string> snapshot_;
};
std::string BadInput::root_;
long BadInput::good_rss_kb_ = 0;

// A PNG signature and IHDR declaring w x h (no image data follows).
std::string pngHeader(std::uint32_t w, std::uint32_t h) {
  std::string s("\x89PNG\r\n\x1a\n", 8);
  s += std::string("\0\0\0\x0dIHDR", 8);
  for (std::uint32_t v : {w, h})
    for (int k = 3; k >= 0; --k) s += static_cast<char>((v >> (8 * k)) & 0xff);
  s += std::string("\x08\x02\0\0\0\0\0\0\0", 9);
  return s;
}

}  // namespace

// ---- no data loss -------------------------------------------------------------------------

TEST_F(BadInput, OutputOverAnInputIsRefused) {
  expect("analyze " + fr() + " --out " + fr() + "/color.png", 2, "refusing to overwrite an input");
  expect("analyze " + root_ + "/z.pcd --out " + root_ + "/z.pcd", 2, "refusing to overwrite an input");
  expect("analyze " + fr() + " --detections " + root_ + "/d.json --out " + root_ + "/d.json", 2, "--detections file");
  expect("analyze " + fr() + " --map-out " + fr() + "/depth.png", 2, "input depth image");
  expect("analyze " + fr() + " --out " + fr() + "/intrinsics.yaml", 2, "input intrinsics file");
  expect("detect " + root_ + "/in.png --out " + root_ + "/in.png", 2, "refusing to overwrite an input");
  expect("detect " + fr() + "/color.png --detector colour --out " + fr() + "/color.png", 2, "input image");
  expect(handeye(cal_dir() + "/poses.csv", "--out " + cal_dir() + "/poses.csv"), 2, "--poses file");
  expect(handeye(cal_dir() + "/poses.csv", "--out " + cal_dir() + "/board.yaml"), 2, "--board file");
  expect(
      handeye(cal_dir() + "/poses.csv", "--out " + cal_dir() + "/r.yaml --plot " + cal_dir() + "/images/view_00.png"),
      2, "input image");
  expect("calibrate camera --images " + cal_dir() + "/images --board " + cal_dir() + "/board.yaml --out " + cal_dir() +
             "/images/view_01.png",
         2, "input image");
}

TEST_F(BadInput, OutputThroughALinkToAnInputIsRefused) {
  const std::string d = scratch("links");
  fs::create_symlink(fr() + "/color.png", d + "/sym.png");
  fs::create_hard_link(root_ + "/d.json", d + "/hard.json");
  expect("analyze " + fr() + " --out " + d + "/sym.png", 2, "refusing to overwrite an input");
  expect("analyze " + fr() + " --detections " + root_ + "/d.json --out " + d + "/hard.json", 2,
         "refusing to overwrite an input");
  // Two outputs that are one file.
  expect("analyze " + fr() + " --out " + d + "/x.json --map-out " + d + "/x.json", 2, "are the same file");
}

TEST_F(BadInput, SynthRefusesANonEmptyDirectoryUnlessForced) {
  expect("synth --out " + fr(), 2, "directory is not empty");
  expect("synth calib --out " + fr(), 2, "directory is not empty");
  const std::string d = scratch("synth_force");
  writeBytes(d + "/keep.txt", "mine");
  expect("synth --seed 3 --out " + d, 2, "--force");
  EXPECT_EQ(readBytes(d + "/keep.txt"), "mine");
  const CliRun r = cli("synth --seed 3 --out " + d + " --force");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(d + "/truth.json"));
  EXPECT_EQ(readBytes(d + "/keep.txt"), "mine");  // --force replaces its own names only
  for (const auto& e : fs::directory_iterator(fs::path(d).parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".pomona-tmp"), std::string::npos) << e.path();
}

// ---- crashes and hangs ----------------------------------------------------------------------

TEST_F(BadInput, AbsurdPoseTranslations) {
  const std::string big = posesWithRow("p1e308", 2, "view_01.png,1e308,0,0,0,0,0,1");
  expect(handeye(big, "--out " + root_ + "/scratch/x.yaml"), 2, "beyond the limit");
  expect(handeye(big, "--objective reprojection --out " + root_ + "/scratch/x.yaml"), 2, "beyond the limit");
  expect(handeye(posesWithRow("p1e30", 3, "view_02.png,1e30,2,3,0,0,0,1"), "--out " + root_ + "/scratch/x.yaml"), 2,
         "poses.csv:4");
  // One row in millimetres among metres.
  std::istringstream in(readBytes(cal_dir() + "/poses.csv"));
  std::string header, row;
  std::getline(in, header), std::getline(in, row), std::getline(in, row);
  std::vector<std::string> f;
  std::stringstream ss(row);
  for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
  std::string mm = f[0];
  for (int k = 1; k <= 3; ++k) mm += "," + std::to_string(std::stod(f[static_cast<size_t>(k)]) * 1000);
  for (int k = 4; k <= 7; ++k) mm += "," + f[static_cast<size_t>(k)];
  expect(handeye(posesWithRow("pmm", 2, mm), "--out " + root_ + "/scratch/x.yaml"), 2, "millimetres");
}

TEST_F(BadInput, PcdHeadersThatLie) {
  const std::string d = scratch("pcd");
  // binary_compressed claiming 256 MB from a 100-byte payload: refused before PCL decompresses.
  std::string lzf =
      pcdHeader("x y z rgb", "4 4 4 4", "F F F U", "WIDTH 4000\nHEIGHT 4000\nPOINTS 16000000", "binary_compressed");
  const std::uint32_t sizes[2] = {100, 256000000};
  lzf += std::string(reinterpret_cast<const char*>(sizes), 8) + std::string(100, '\x01');
  writeBytes(d + "/lzf.pcd", lzf);
  expect("analyze " + d + "/lzf.pcd", 2, "cannot hold");
  // A header claiming 4 G points.
  writeBytes(d + "/huge.pcd", pcdHeader("x y z", "4 4 4", "F F F", "WIDTH 65536\nHEIGHT 65536", "binary_compressed") +
                                  std::string(16, '\0'));
  expect("analyze " + d + "/huge.pcd", 2, "exceeds the limit");
  // WIDTH x HEIGHT beyond 64 bits.
  writeBytes(d + "/ovf.pcd", pcdHeader("x y z", "4 4 4", "F F F", "WIDTH 9223372036854775807\nHEIGHT 3", "binary"));
  expect("analyze " + d + "/ovf.pcd", 2, "WIDTH");
  // x y z as double or uint8: PCL would read zeros.
  writeBytes(d + "/f8.pcd",
             pcdHeader("x y z", "8 8 8", "F F F", "WIDTH 2\nHEIGHT 2", "ascii") + "1 2 3\n1 2 3\n1 2 3\n1 2 3\n");
  expect("analyze " + d + "/f8.pcd", 2, "32-bit floats");
  writeBytes(d + "/u1.pcd",
             pcdHeader("x y z", "1 1 1", "U U U", "WIDTH 2\nHEIGHT 2", "ascii") + "1 2 3\n1 2 3\n1 2 3\n1 2 3\n");
  expect("analyze " + d + "/u1.pcd", 2, "32-bit floats");
  // Junk tokens in ASCII data.
  writeBytes(d + "/junk.pcd",
             pcdHeader("x y z", "4 4 4", "F F F", "WIDTH 2\nHEIGHT 2", "ascii") + "1 2 3\n1 x 3\n1 2 3\n1 2 3\n");
  expect("analyze " + d + "/junk.pcd", 2, "not a number");
}

TEST_F(BadInput, UnboundedAllocationsAreRefused) {
  const std::string d = scratch("alloc");
  writeBytes(d + "/board.yaml", "%YAML:1.0\n---\ntype: chessboard\ncols: 2000000000\nrows: 6\nsquare_m: 0.03\n");
  expect(handeye(cal_dir() + "/poses.csv", "--out " + d + "/x.yaml", d + "/board.yaml"), 2, "more than the limit");
  expect("calibrate camera --images " + cal_dir() + "/images --board " + d + "/board.yaml --out " + d + "/x.yaml", 2,
         "more than the limit");
  expect("detect " + root_ + "/in.png --detector onnx --model " +
             pomona::test::sourcePath("data/models/applenet.onnx") + " --input-size 100000",
         2, "exceeds 4096");
  writeBytes(d + "/big.png", pngHeader(100000, 100000));
  expect("detect " + d + "/big.png --detector colour", 2, "declares 100000x100000");
  expect("analyze " + frameWith("bigcolor", "color.png", pngHeader(100000, 100000)), 2, "declares 100000x100000");
  // A genuinely larger image than the configured limit: the limit is a flag.
  expect("detect " + root_ + "/in.png --detector colour --max-pixels 1000", 2, "--max-pixels");
}

TEST_F(BadInput, AbsurdDetectionsGetAStatus) {
  const std::string d = scratch("absurd") + "/d.json";
  writeBytes(d,
             "{\"detections\": [{\"box_xyxy_px\": [-1e300, -1e300, 1e300, 1e300]}, {\"box_xyxy_px\": [10, 10, 5, 5]},"
             " {\"box_xyxy_px\": [700, 500, 900, 900]}, {\"box_xyxy_px\": [100, 100, 100.0000001, 100.0000001]}]}");
  const CliRun r = expect("analyze " + fr() + " --detections " + d, 0, "invalid_box");
  EXPECT_NE(r.out.find("out_of_image"), std::string::npos) << r.out;
  writeBytes(d, "{\"detections\": [{\"box_xyxy_px\": [1, 2, 3]}]}");
  expect("analyze " + fr() + " --detections " + d, 2, "box_xyxy_px");
}

// ---- one error path -------------------------------------------------------------------------

TEST_F(BadInput, FilesystemFailuresNameThePath) {
  const std::string d = scratch("loops");
  fs::create_symlink(d + "/loop", d + "/loop");  // a link to itself
  expect("analyze " + d + "/loop", 2, d + "/loop");
  fs::create_symlink(d + "/a.pcd", d + "/b.pcd");
  fs::create_symlink(d + "/b.pcd", d + "/a.pcd");
  expect("analyze " + d + "/a.pcd", 2, d + "/a.pcd");
  const std::string f = scratch("loopintr") + "/fr";
  fs::copy(fr(), f, fs::copy_options::recursive);
  fs::remove(f + "/intrinsics.yaml");
  fs::create_symlink(f + "/intrinsics.yaml", f + "/intrinsics.yaml");
  expect("analyze " + f, 2, "intrinsics.yaml");
  expect("analyze " + fr() + " --detections " + d, 2, "not a regular file");
  writeBytes(d + "/e400.json", "{\"detections\": [{\"box_xyxy_px\": [1e400, 0, 10, 10]}]}");
  expect("analyze " + fr() + " --detections " + d + "/e400.json", 2, "invalid JSON");
}

TEST_F(BadInput, WrongBoardSizeFailsFast) {
  const std::string d = scratch("board7");
  writeBytes(d + "/board.yaml", "%YAML:1.0\n---\ntype: chessboard\ncols: 7\nrows: 5\nsquare_m: 0.03\n");
  expect(handeye(cal_dir() + "/poses.csv", "--out " + d + "/x.yaml", d + "/board.yaml"), 2,
         "not found in the first 3 images; is the inner-corner count right?");
}

TEST_F(BadInput, EmptyOrAbsurdDepthIsSaid) {
  pomona::DepthImage zero;
  zero.width = 640, zero.height = 480, zero.scale_m = 0.001;
  zero.raw.assign(640 * 480, 0);
  const std::string z = scratch("zerodepth") + "/fr";
  fs::copy(fr(), z, fs::copy_options::recursive);
  pomona::io::writeDepthPng(z + "/depth.png", zero);
  expect("analyze " + z + " --detector colour", 0, "warning: " + z + "/depth.png: only 0 of 307200 pixels have depth");
  std::string intr = readBytes(fr() + "/intrinsics.yaml");
  const std::string scaled = intr.substr(0, intr.find("depth_scale")) + "depth_scale: 1000.\n";
  expect("analyze " + frameWith("km", "intrinsics.yaml", scaled) + " --detector colour", 0, "is depth_scale");
  expect("analyze " + frameWith("wild", "intrinsics.yaml", intr + "distortion: [ -2.0, 0.0, 0.0, 0.0, 0.0 ]\n"), 2,
         "folds the image");
}

TEST_F(BadInput, NonFiniteAndOutOfRangeNumbers) {
  const std::string he = scratch("he") + "/he.yaml";
  writeBytes(he,
             "%YAML:1.0\n---\nmode: eye_in_hand\nT_gripper_camera: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
             "   data: [ 1., 0., 0., 0.05, 0., 1., 0., 0., 0., 0., 1., 0.1, 0., 0., 0., 1. ]\n");
  const std::string out = root_ + "/scratch/he/r.json";
  expect("analyze " + fr() + " --hand-eye " + he + " --gripper-pose 0 0 0 nan 0 0 1 --out " + out, 2,
         "--gripper-pose: value 4 is not finite");
  expect("analyze " + fr() + " --hand-eye " + he + " --gripper-pose nan 0 0 0 0 0 1 --out " + out, 2, "not finite");
  expect("analyze " + fr() + " --hand-eye " + he + " --gripper-pose 1e30 0 0 0 0 0 1 --out " + out, 2,
         "beyond the limit");
  EXPECT_FALSE(fs::exists(out));
  const std::string labels = scratch("labels");
  writeBytes(labels + "/color.txt", "0 0.5 0.5 0.1 0.1\n");
  expect("eval detect --images " + fr() + " --labels " + labels + " --detector colour --match-iou 0", 2, "--match-iou");
  // Flags: a NaN never falls through to a default, a typo never runs for hours.
  expect("analyze " + fr() + " --score nan", 2, "--score");
  expect("analyze " + fr() + " --detector colour --map-resolution 1e-9", 2,
         "--map-resolution: must be in [0.001, 0.5] metres");
  expect("analyze " + fr() + " --detector colour --min-radius nan", 2, "--min-radius");
  expect("synth calib --grey-noise nan --out " + scratch("greynan") + "/set", 2, "--grey-noise");
  expect("--max-pixels -5 detect " + root_ + "/in.png", 2, "max_image_pixels");
}
