// The `pomona` program end to end: exit codes, one-line reasons, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <sys/wait.h>

#include "pomona/io/arm_io.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/sim/merged_cloud.hpp"
#include "test_util.hpp"

namespace {

struct CliRun {
  int code;
  std::string out;  // stdout and stderr together
};

CliRun cli(const std::string& args) {
  const std::string cmd = std::string(POMONA_CLI) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace

TEST(Cli, HelpForEverySubcommand) {
  EXPECT_EQ(cli("--help").code, 0);
  for (const char* sub :
       {"synth", "synth calib", "analyze", "detect", "eval detect", "calibrate handeye", "calibrate camera",
        "calibrate plan", "calibrate check", "calibrate arm", "config", "report merge"}) {
    const CliRun r = cli(std::string(sub) + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_NE(r.out.find("--"), std::string::npos) << sub;
  }
}

TEST(Cli, SynthIsDeterministic) {
  const std::string a = pomona::test::scratch("cli_a"), b = pomona::test::scratch("cli_b");
  ASSERT_EQ(cli("synth --seed 1 --camera realsense-d415 --out " + a).code, 0);
  ASSERT_EQ(cli("synth --seed 1 --camera realsense-d415 --out " + b).code, 0);
  for (const char* f : {"color.png", "depth.png", "cloud.pcd", "truth.json"})
    EXPECT_EQ(pomona::test::readBytes(a + "/" + f), pomona::test::readBytes(b + "/" + f)) << f;
}

TEST(Cli, BadInputGivesNonZeroExitAndOneLineReason) {
  CliRun r = cli("synth --camera nosuchcam --out " + pomona::test::scratch("cli_bad"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("unknown camera model 'nosuchcam'"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  r = cli("synth --occlusion 3 --out " + pomona::test::scratch("cli_bad2"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("occlusion"), std::string::npos) << r.out;
  r = cli("analyze /nonexistent/frame --detections " +
          pomona::test::sourcePath("data/samples/d415_orchard/detections.json"));
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("/nonexistent/frame"), std::string::npos) << r.out;
  r = cli("frobnicate");
  EXPECT_NE(r.code, 0);
}

TEST(Cli, AnalyzeReadsBundledSamples) {
  const std::string d415 = pomona::test::sourcePath("data/samples/d415_orchard");
  const CliRun r = cli("analyze " + d415 + " --detections " + d415 + "/detections.json");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("apples located"), std::string::npos) << r.out;
  const std::string zed = pomona::test::sourcePath("data/samples/zed2_orchard");
  const CliRun p = cli("analyze " + zed + ".pcd --detections " + zed + ".detections.json");
  EXPECT_EQ(p.code, 0) << p.out;
  // The depth model: the input's own sensor, then --sensor, never both --sensor and --depth-noise.
  EXPECT_NE(r.out.find("depth model: realsense-d415 (named by the input)"), std::string::npos) << r.out;
  EXPECT_NE(p.out.find("depth model: zed2-vga (named by the input)"), std::string::npos) << p.out;
  const CliRun k = cli("analyze " + d415 + " --detections " + d415 + "/detections.json --sensor azure-kinect");
  EXPECT_EQ(k.code, 0) << k.out;
  EXPECT_NE(k.out.find("depth model: azure-kinect (--sensor)"), std::string::npos) << k.out;
  const CliRun bad = cli("analyze " + d415 + " --detections " + d415 + "/detections.json --sensor kinect-v1");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("azure-kinect"), std::string::npos) << bad.out;
  const CliRun both =
      cli("analyze " + d415 + " --detections " + d415 + "/detections.json --sensor zed2 --depth-noise 0.001 0.002");
  EXPECT_EQ(both.code, 2) << both.out;
}

TEST(Cli, DetectWithTheColourFallbackAndATinyOnnxModel) {
  const std::string dir = pomona::test::scratch("cli_detect");
  const std::string img = pomona::test::sourcePath("data/samples/d415_orchard/color.png");
  CliRun r = cli("detect " + img + " --detector colour --out " + dir + "/d.json");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(pomona::test::readBytes(dir + "/d.json").find("box_xyxy_px"), std::string::npos);
  r = cli("detect " + img + " --detector onnx --model " +
          pomona::test::sourcePath("tests/data/models/yolov8_tiny.onnx") + " --input-size 64 --out " + dir + "/t.json");
  EXPECT_EQ(r.code, 0) << r.out;
  r = cli("detect " + img + " --detector onnx --model " +
          pomona::test::sourcePath("tests/data/models/not_a_model.onnx"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("not_a_model.onnx"), std::string::npos) << r.out;
  r = cli("detect /nonexistent.png --detector colour");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("/nonexistent.png"), std::string::npos) << r.out;
  r = cli("detect " + img + " --detector onnx");
  EXPECT_NE(r.out.find("--model"), std::string::npos) << r.out;
}

TEST(Cli, SynthCalibThenCalibrateHandEye) {
  const std::string dir = pomona::test::scratch("cli_calib");
  CliRun r = cli("synth calib --mode eye-to-hand --views 8 --out " + dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string args = "calibrate handeye --images " + dir + "/images --poses " + dir + "/poses.csv --board " +
                           dir + "/board.yaml --intrinsics " + dir + "/intrinsics.yaml --mode eye-to-hand --out " +
                           dir + "/he.yaml --plot " + dir + "/residuals.png";
  r = cli(args);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("T_base_camera"), std::string::npos) << r.out;
  EXPECT_NE(pomona::test::readBytes(dir + "/he.yaml").find("quaternion_xyzw"), std::string::npos);
  EXPECT_EQ(pomona::test::readBytes(dir + "/residuals.png").substr(1, 3), "PNG");
  // A row naming a missing image: the row is named.
  pomona::test::writeBytes(
      dir + "/poses_bad.csv", "image,tx,ty,tz,qx,qy,qz,qw\n" + [] {
        std::string rows;
        for (int i = 0; i < 7; ++i)
          rows += "view_0" + std::to_string(i) + ".png,0," + std::to_string(i) + ",0,0,0,0,1\n";
        return rows + "missing.png,1,1,1,0,0,0,1\n";
      }());
  r = cli("calibrate handeye --images " + dir + "/images --poses " + dir + "/poses_bad.csv --board " + dir +
          "/board.yaml --intrinsics " + dir + "/intrinsics.yaml --mode eye-to-hand --out " + dir + "/x.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("poses_bad.csv:9"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("missing.png"), std::string::npos) << r.out;
  // Issue 14: the next poses to add, as rows for the poses CSV.
  r = cli(args + " --suggest 2");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("next_01.png,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("next_02.png,"), std::string::npos) << r.out;
  // Issue 14: calibrate check holds for the calibration, and reports drift of a knocked mount.
  const std::string check_args = "calibrate check --images " + dir + "/images --poses " + dir + "/poses.csv --board " +
                                 dir + "/board.yaml --intrinsics " + dir + "/intrinsics.yaml --calibration ";
  r = cli(check_args + dir + "/he.yaml");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("OK: the stored calibration holds"), std::string::npos) << r.out;
  {
    const pomona::io::HandEyeFile f = pomona::io::readHandEyeYaml(dir + "/he.yaml");
    ASSERT_TRUE(f.has_board);
    pomona::calib::HandEyeResult knocked;
    knocked.mode = f.mode;
    knocked.X = f.T;
    knocked.X.linear() = knocked.X.linear() * pomona::calib::rotationFromVector({0, 0.04, 0});
    knocked.Y = f.T_board;
    knocked.rms_reprojection_px = f.rms_reprojection_px;
    pomona::io::writeHandEyeYaml(dir + "/knocked.yaml", knocked);
  }
  r = cli(check_args + dir + "/knocked.yaml --board-unmoved");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("DRIFT"), std::string::npos) << r.out;
  // Issue 14: a plan for a new installation, readable as a poses file.
  r = cli("calibrate plan --board " + dir + "/board.yaml --intrinsics " + dir +
          "/intrinsics.yaml --mode eye-to-hand --camera-guess 1.2,0,0.45,0,1.5708,0 --board-guess 0,0,0.08 "
          "--workspace=-0.5,-1,-0.5,2.5,1,1.5 --views 8 --out " +
          dir + "/plan.csv");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(pomona::io::readPosesCsv(dir + "/plan.csv").size(), 8u);
  r = cli("calibrate plan --board " + dir + "/board.yaml --intrinsics " + dir +
          "/intrinsics.yaml --mode eye-to-hand --camera-guess 1.2,0 --board-guess 0,0,0.08 "
          "--workspace=-0.5,-1,-0.5,2.5,1,1.5 --out " +
          dir + "/plan2.csv");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--camera-guess: expected 3 or 6 numbers"), std::string::npos) << r.out;
  // Issue 14: the installer's mistakes stop the run, name the mistake and write nothing.
  const std::string base = "calibrate handeye --images " + dir + "/images --board " + dir +
                           "/board.yaml --intrinsics " + dir + "/intrinsics.yaml ";
  r = cli(base + "--poses " + dir + "/poses.csv --mode eye-in-hand --out " + dir + "/wrong_mode.yaml");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("rerun with --mode eye-to-hand"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/wrong_mode.yaml"));
  {  // the same poses as T_gripper_base
    std::string csv = "image,tx,ty,tz,qx,qy,qz,qw\n";
    for (const auto& p : pomona::io::readPosesCsv(dir + "/poses.csv")) {
      const pomona::Pose inv = p.T_base_gripper.inverse();
      const Eigen::Quaterniond q(inv.linear());
      char row[256];
      std::snprintf(row, sizeof row, "%s,%.10f,%.10f,%.10f,%.10f,%.10f,%.10f,%.10f\n", p.image.c_str(),
                    inv.translation().x(), inv.translation().y(), inv.translation().z(), q.x(), q.y(), q.z(), q.w());
      csv += row;
    }
    pomona::test::writeBytes(dir + "/poses_inverted.csv", csv);
  }
  r = cli(base + "--poses " + dir + "/poses_inverted.csv --mode eye-to-hand --out " + dir + "/inverted.yaml");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("poses look inverted"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rerun with --poses-inverted"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/inverted.yaml"));
  r = cli(base + "--poses " + dir + "/poses_inverted.csv --poses-inverted --mode eye-to-hand --out " + dir +
          "/inverted.yaml");
  EXPECT_EQ(r.code, 0) << r.out;
  r = cli(base + "--poses " + dir + "/poses_inverted.csv --force --mode eye-to-hand --out " + dir + "/forced.yaml");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("written anyway: --force"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir + "/forced.yaml"));
  // A wrong board size: never found.
  pomona::test::writeBytes(dir + "/board7.yaml",
                           "%YAML:1.0\n---\ntype: chessboard\ncols: 7\nrows: 5\nsquare_m: 0.03\n");
  r = cli("calibrate handeye --images " + dir + "/images --poses " + dir + "/poses.csv --board " + dir +
          "/board7.yaml --intrinsics " + dir + "/intrinsics.yaml --mode eye-to-hand --out " + dir + "/x.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("not found in the first 3 images; is the inner-corner count right?"), std::string::npos)
      << r.out;
}

TEST(Cli, AnalyzeFillsClustersAndPickOrder) {
  const std::string d415 = pomona::test::sourcePath("data/samples/d415_orchard");
  const std::string out = pomona::test::scratch("cli_analyze") + "/r.json";
  const CliRun r = cli("analyze " + d415 + " --detections " + d415 + "/detections.json --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string j = pomona::test::readBytes(out);
  for (const char* key : {"\"pick_order\"", "\"pick_rank\"", "\"cluster\"", "\"approach_clear\"", "\"center_sigma_m\""})
    EXPECT_NE(j.find(key), std::string::npos) << key;
}

namespace {

// The d415 sample analysed with its detections twice, with extra flags a and then b; each run's
// one frame of fruits read back from its results JSON (empty where a run failed: the caller's
// size check fails). dir: the scratch directory holding a.json and b.json.
struct TwoRuns {
  std::string dir, args;  // args: the analyze command line without flags or --out
  std::vector<pomona::Fruit> a, b;
};
TwoRuns analyzeSampleTwice(const std::string& name, const std::string& flags_a, const std::string& flags_b) {
  TwoRuns t;
  const std::string d415 = pomona::test::sourcePath("data/samples/d415_orchard");
  t.dir = pomona::test::scratch(name);
  t.args = "analyze " + d415 + " --detections " + d415 + "/detections.json";
  for (int k = 0; k < 2; ++k) {
    const std::string out = t.dir + (k ? "/b.json" : "/a.json");
    const CliRun r = cli(t.args + " " + (k ? flags_b : flags_a) + " --out " + out);
    EXPECT_EQ(r.code, 0) << r.out;
    if (r.code != 0) continue;
    const auto frames = pomona::io::readResultsJson(out);
    EXPECT_EQ(frames.size(), 1u);
    if (frames.size() == 1) (k ? t.b : t.a) = frames[0].fruits;
  }
  return t;
}

}  // namespace

TEST(Cli, AnalyzeSpheroidIsOptInAndItsResultsReadBack) {
  // --spheroid (fit/spheroid_fit.hpp): the same fruits, fitted; a spheroid's shape fields, where
  // a fruit's points showed one, read back; without the flag no fruit carries them.
  const TwoRuns t = analyzeSampleTwice("cli_spheroid", "", "--spheroid");
  EXPECT_EQ(pomona::test::readBytes(t.dir + "/a.json").find("polar_ratio"), std::string::npos);
  ASSERT_FALSE(t.a.empty());
  ASSERT_EQ(t.a.size(), t.b.size());
  for (size_t i = 0; i < t.a.size(); ++i) {
    EXPECT_EQ(t.a[i].status, t.b[i].status) << i;
    EXPECT_GT(t.b[i].polar_ratio, 0.59) << i;
    EXPECT_LT(t.b[i].polar_ratio, 1.41) << i;
  }
}

TEST(Cli, AnalyzeFlatteningRmsWidensOnlyTheSigmas) {
  // --flattening-rms (SphereFitOptions::flattening_rms): the sigmas' allowance for fruit that
  // are not spheres; 0 (spheres) gives the same centres and radii with sigmas no wider.
  const TwoRuns t = analyzeSampleTwice("cli_flattening", "", "--flattening-rms 0");
  ASSERT_FALSE(t.a.empty());
  ASSERT_EQ(t.a.size(), t.b.size());
  int wider = 0;
  for (size_t i = 0; i < t.a.size(); ++i) {
    const pomona::Fruit &fa = t.a[i], &fb = t.b[i];
    EXPECT_EQ(fa.status, fb.status) << i;
    if (!fa.center_m || !fb.center_m) continue;
    EXPECT_LT((*fa.center_m - *fb.center_m).norm(), 1e-9) << i;
    EXPECT_NEAR(fa.radius_m, fb.radius_m, 1e-9) << i;
    EXPECT_GE(fa.radius_sigma_m, fb.radius_sigma_m - 1e-6) << i;
    wider +=
        fa.center_sigma_m.z() > fb.center_sigma_m.z() + 1e-6 || fa.center_sigma_m.y() > fb.center_sigma_m.y() + 1e-6;
  }
  EXPECT_GT(wider, 0);
  const CliRun bad = cli(t.args + " --flattening-rms 0.7 --out " + t.dir + "/bad.json");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("--flattening-rms"), std::string::npos) << bad.out;
}

TEST(Cli, AnalyzeManyInputsKeepsGoingPastABadOneAndIsTheSameOnTwoJobs) {
  // Issue 11: many inputs in one call; a corrupt file in the middle becomes an error entry
  // naming it, the others complete, the exit code is non-zero; 1 and 2 jobs agree byte for byte.
  const std::string d = pomona::test::scratch("cli_batch");
  const std::string d415 = pomona::test::sourcePath("data/samples/d415_orchard");
  const std::string zed = pomona::test::sourcePath("data/samples/zed2_orchard.pcd");
  pomona::test::writeBytes(d + "/bad.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\n");
  pomona::test::writeBytes(d + "/list.txt", "# inputs\n" + d + "/bad.pcd\n\n" + zed + "\n");
  const std::string args = "analyze " + d415 + " --list " + d + "/list.txt --detector colour";
  const CliRun one = cli(args + " --out " + d + "/r1.json --csv " + d + "/f1.csv --jobs 1");
  EXPECT_EQ(one.code, 1) << one.out;
  EXPECT_NE(one.out.find("3 inputs, 2 analysed, 1 failed"), std::string::npos) << one.out;
  EXPECT_NE(one.out.find(d + "/bad.pcd: ERROR"), std::string::npos) << one.out;
  const CliRun two = cli(args + " --out " + d + "/r2.json --csv " + d + "/f2.csv --jobs 2 --quiet");
  EXPECT_EQ(two.code, 1) << two.out;
  EXPECT_EQ(two.out.find("ERROR"), std::string::npos) << two.out;  // --quiet: the summary line only
  EXPECT_EQ(pomona::test::readBytes(d + "/r1.json"), pomona::test::readBytes(d + "/r2.json"));
  EXPECT_EQ(pomona::test::readBytes(d + "/f1.csv"), pomona::test::readBytes(d + "/f2.csv"));
  // Sorted by path: the scratch directory (under build/) before data/samples.
  const auto frames = pomona::io::readResultsJson(d + "/r1.json");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_NE(frames[0].error.find("bad.pcd"), std::string::npos) << frames[0].error;
  EXPECT_EQ(frames[1].source, d415);
  EXPECT_TRUE(frames[1].error.empty());
  EXPECT_TRUE(frames[2].error.empty());
  EXPECT_FALSE(frames[2].fruits.empty());
  // The CSV: a header, a row per fruit, one row for the failed input.
  const std::string csv = pomona::test::readBytes(d + "/f1.csv");
  size_t rows = 0;
  for (char c : csv) rows += c == '\n';
  EXPECT_EQ(rows, 1 + 1 + frames[1].fruits.size() + frames[2].fruits.size());
  EXPECT_EQ(csv.rfind("frame,id,status,x_m,", 0), 0u);
  // One frame's boxes or map do not apply to many frames.
  EXPECT_EQ(cli("analyze " + d415 + " " + zed + " --detections " + d415 + "/detections.json").code, 2);
  EXPECT_EQ(cli("analyze " + d415 + " " + zed + " --map-out " + d + "/m.ot").code, 2);
  EXPECT_EQ(cli("analyze --list " + d + "/missing.txt").code, 2);
  // A detector that cannot be built is the command's error (exit 2), not each input's.
  const CliRun no_model = cli("analyze " + d415 + " " + zed + " --detector onnx --model " + d + "/none.onnx");
  EXPECT_EQ(no_model.code, 2) << no_model.out;
}

TEST(Cli, ConfigDumpCheckAndCalibrateArm) {
  const std::string d = pomona::test::scratch("cli_config");
  const CliRun dump = cli("config --dump --sensor zed2");
  EXPECT_EQ(dump.code, 0) << dump.out;
  EXPECT_NE(dump.out.find("sensor: \"zed2\""), std::string::npos) << dump.out;
  pomona::test::writeBytes(d + "/c.yaml", dump.out);
  EXPECT_EQ(cli("config --check " + d + "/c.yaml").code, 0);
  pomona::test::writeBytes(d + "/bad.yaml", "%YAML:1.0\n---\nstandof_m: 0.1\n");
  const CliRun bad = cli("config --check " + d + "/bad.yaml");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("key 'standof_m': unknown key"), std::string::npos) << bad.out;
  EXPECT_EQ(cli("config --out " + d + "/c.yaml --check " + d + "/c.yaml").code, 2);  // would replace its input
  const std::string pairs = pomona::test::sourcePath("calib/arm_pairs_example.csv");
  const CliRun arm = cli("calibrate arm --pairs " + pairs + " --out " + d + "/arm.yaml");
  EXPECT_EQ(arm.code, 0) << arm.out;
  EXPECT_NE(arm.out.find("z: 399.93 steps/mm"), std::string::npos) << arm.out;
  EXPECT_NE(arm.out.find("residual RMS"), std::string::npos) << arm.out;
  EXPECT_EQ(pomona::io::readCartesianArmYaml(d + "/arm.yaml").axes[2].n_samples, 9);
  EXPECT_EQ(cli("calibrate arm --pairs " + pairs + " --out " + d + "/a2.yaml --workspace 0 0 0 -1 1 1").code, 2);
}

namespace {

// Synthetic frames d/frames/f1..fn (frame directories with truth) and a corrupt PCD between
// them, for the batch tests.
std::string batchScenes(const std::string& name, int n) {
  const std::string d = pomona::test::scratch(name);
  for (int i = 1; i <= n; ++i) {
    const CliRun r = cli("synth --seed " + std::to_string(i) + " --out " + d + "/frames/f" + std::to_string(i));
    EXPECT_EQ(r.code, 0) << r.out;
  }
  pomona::test::writeBytes(d + "/frames/f15.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n");
  return d;
}

std::string withoutGeneratedLine(std::string html) {
  const size_t a = html.find("<p class=\"generated\">");
  if (a == std::string::npos) return html;
  return html.erase(a, html.find('\n', a) - a);
}

}  // namespace

TEST(Cli, AnalyzeBatchWritesAnnotatedImagesReportAndPly) {
  // Issue 11: a directory of frames expands to its frame directories and PCDs (sorted); the
  // annotated PNGs, the HTML report and the PLY come from the same results.
  const std::string d = batchScenes("cli_report", 2);
  const CliRun r = cli("analyze " + d + "/frames --jobs 2 --out " + d + "/r.json --images " + d + "/img --report " + d +
                       "/report.html --ply " + d + "/a.ply --size-classes 55,65,75");
  EXPECT_EQ(r.code, 1) << r.out;  // the corrupt PCD
  EXPECT_NE(r.out.find("3 inputs, 2 analysed, 1 failed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("report: " + d + "/report.html"), std::string::npos) << r.out;
  const auto frames = pomona::io::readResultsJson(d + "/r.json");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].source, d + "/frames/f1");
  EXPECT_EQ(frames[2].source, d + "/frames/f2");
  const std::string html = pomona::test::readBytes(d + "/report.html");
  for (int i : {0, 2}) {
    ASSERT_FALSE(frames[static_cast<size_t>(i)].annotated_png.empty());
    EXPECT_GT(pomona::test::readBytes(frames[static_cast<size_t>(i)].annotated_png).size(), 1000u);
    EXPECT_NE(html.find("href=\"img/" +
                        std::filesystem::path(frames[static_cast<size_t>(i)].annotated_png).filename().string()),
              std::string::npos);
  }
  EXPECT_NE(html.find("f15.pcd"), std::string::npos);
  EXPECT_NE(html.find("55&ndash;65 mm"), std::string::npos);
  EXPECT_NE(html.find("&ge; 75 mm"), std::string::npos);
  EXPECT_EQ(pomona::test::readBytes(d + "/a.ply").rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  // Bad report options are refused before any work.
  EXPECT_EQ(cli("analyze " + d + "/frames --size-classes 70,60 --report " + d + "/x.html").code, 2);
  EXPECT_EQ(cli("analyze '" + d + "/nothing*' --out " + d + "/x.json").code, 2);
}

TEST(Cli, ShardsMergeIntoWhatOneRunWrites) {
  // Issue 11: --shard K/N over the sorted inputs and `report merge` give the single run's JSON
  // and CSV byte for byte, and its HTML apart from the generated-at line.
  const std::string d = batchScenes("cli_shards", 3);
  const std::string in = "'" + d + "/frames/*' --detector colour --images " + d + "/img";
  const auto outs = [&](const std::string& tag) {
    return " --out " + d + "/" + tag + ".json --csv " + d + "/" + tag + ".csv --report " + d + "/" + tag + ".html";
  };
  ASSERT_EQ(cli("analyze " + in + outs("all")).code, 1);
  ASSERT_EQ(cli("analyze " + in + " --shard 1/2 --out " + d + "/s1.json").code, 1);  // f1, f15.pcd
  ASSERT_EQ(cli("analyze " + in + " --shard 2/2 --out " + d + "/s2.json").code, 0);  // f2, f3
  const CliRun m = cli("report merge " + d + "/s2.json " + d + "/s1.json" + outs("merged"));
  ASSERT_EQ(m.code, 0) << m.out;
  EXPECT_NE(m.out.find("2 shards merged: 4 inputs, 1 failed"), std::string::npos) << m.out;
  for (const char* ext : {".json", ".csv"})
    EXPECT_EQ(pomona::test::readBytes(d + "/all" + ext), pomona::test::readBytes(d + "/merged" + ext)) << ext;
  EXPECT_EQ(withoutGeneratedLine(pomona::test::readBytes(d + "/all.html")),
            withoutGeneratedLine(pomona::test::readBytes(d + "/merged.html")));
  // What a merge refuses: a missing shard, one given twice, a whole run's results.
  const CliRun missing = cli("report merge " + d + "/s1.json --out " + d + "/x.json");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.out.find("shard 2/2 is missing"), std::string::npos) << missing.out;
  EXPECT_NE(cli("report merge " + d + "/s1.json " + d + "/s1.json --out " + d + "/x.json").out.find("given twice"),
            std::string::npos);
  EXPECT_NE(cli("report merge " + d + "/all.json --out " + d + "/x.json").out.find("not a shard's results"),
            std::string::npos);
  EXPECT_EQ(cli("analyze " + in + " --shard 3/2 --out " + d + "/x.json").code, 2);
}

TEST(Cli, AnalyzeBatchLearnsTheBoxAlignmentOverItsFirstInputs) {
  // Issue 12: a batch of one camera's frames learns the colour-to-depth offset and the box
  // sizes over its first inputs (each frame from the last one's) and starts every input from
  // them. The simulated Kinect's colour sits 6.5 px above its depth (sim::realWorldArtefacts):
  // the fruit's image lies below the detector's boxes, which are 6 % and 12 % too large.
  const std::string d = pomona::test::scratch("cli_warmup");
  for (int i = 1; i <= 3; ++i) {
    const CliRun r = cli("synth --camera azure-kinect --artefacts all --distance 0.6 1.2 --seed " + std::to_string(i) +
                         " --out " + d + "/frames/f" + std::to_string(i));
    ASSERT_EQ(r.code, 0) << r.out;
  }
  const CliRun one = cli("analyze " + d + "/frames --align-warmup 8 --out " + d + "/r1.json");
  ASSERT_EQ(one.code, 0) << one.out;
  const std::string lead = "box alignment over the first 3 inputs (1280x720 ";
  const size_t at = one.out.find(lead);
  ASSERT_NE(at, std::string::npos) << one.out;
  const size_t off = one.out.find("offset ", at);
  ASSERT_NE(off, std::string::npos) << one.out;
  double dx = 0, dy = 0, w = 0, h = 0;
  ASSERT_EQ(std::sscanf(one.out.c_str() + off, "offset %lf %lf px, box size / fruit %lf x %lf", &dx, &dy, &w, &h), 4)
      << one.out;
  EXPECT_NEAR(dx, 0.0, 3.0);
  EXPECT_NEAR(dy, 6.5, 3.0);
  // Boxes are only ever shrunk, and some of their looseness is found (over three frames one
  // axis may not stand out of the scatter: the gcc and clang builds' frames differ there).
  EXPECT_GE(w, 1.0);
  EXPECT_GE(h, 1.0);
  EXPECT_GT(std::max(w, h), 1.03);
  EXPECT_LT(w, 1.2);
  EXPECT_LT(h, 1.25);
  // The same for any number of jobs; off, each input on its own (other fits).
  ASSERT_EQ(cli("analyze " + d + "/frames --align-warmup 8 --jobs 2 --quiet --out " + d + "/r2.json").code, 0);
  EXPECT_EQ(pomona::test::readBytes(d + "/r1.json"), pomona::test::readBytes(d + "/r2.json"));
  const CliRun off_run = cli("analyze " + d + "/frames --out " + d + "/r0.json");  // off by default
  ASSERT_EQ(off_run.code, 0) << off_run.out;
  EXPECT_EQ(off_run.out.find("box alignment over"), std::string::npos) << off_run.out;
  EXPECT_NE(pomona::test::readBytes(d + "/r0.json"), pomona::test::readBytes(d + "/r1.json"));
}

TEST(Cli, ShardsRunWithGnuParallelAndTheSlurmScript) {
  // docs/batch.md's recipes: GNU parallel runs the shards, or Slurm array tasks run
  // scripts/analyze-slurm.sbatch (run here with the variables Slurm sets); report merge
  // combines them into what one run writes.
  if (std::system("command -v parallel > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "GNU parallel is not installed (scripts/install-deps.sh installs it)";
  const std::string d = batchScenes("cli_parallel", 3);
  const std::string in = "'" + d + "/frames/*' --detector colour --quiet";
  ASSERT_EQ(cli("analyze " + in + " --out " + d + "/all.json --csv " + d + "/all.csv").code, 1);
  const std::string cmd = "parallel --will-cite -j 2 " + std::string(POMONA_CLI) + " analyze " + in +
                          " --shard {}/2 --out " + d + "/shard{}.json ::: 1 2 > " + d + "/parallel.log 2>&1";
  EXPECT_NE(std::system(cmd.c_str()), 0);  // shard 1 holds the corrupt file: parallel passes its exit 1 on
  ASSERT_EQ(cli("report merge " + d + "/shard1.json " + d + "/shard2.json --out " + d + "/merged.json --csv " + d +
                "/merged.csv")
                .code,
            0);
  EXPECT_EQ(pomona::test::readBytes(d + "/all.json"), pomona::test::readBytes(d + "/merged.json"));
  EXPECT_EQ(pomona::test::readBytes(d + "/all.csv"), pomona::test::readBytes(d + "/merged.csv"));
  // The Slurm array script: tasks 1 and 2 of 2 over a list file, then the merge.
  pomona::test::writeBytes(d + "/list.txt", d + "/frames\n");
  for (int k : {1, 2}) {
    const std::string task = "SLURM_ARRAY_TASK_ID=" + std::to_string(k) +
                             " SLURM_ARRAY_TASK_COUNT=2 POMONA=" + std::string(POMONA_CLI) + " " +
                             pomona::test::sourcePath("scripts/analyze-slurm.sbatch") + " " + d + "/list.txt " + d +
                             "/slurm --detector colour > " + d + "/slurm" + std::to_string(k) + ".log 2>&1";
    EXPECT_EQ(std::system(task.c_str()), 0) << pomona::test::readBytes(d + "/slurm" + std::to_string(k) + ".log");
  }
  ASSERT_EQ(cli("report merge " + d + "/slurm/shards/shard1.json " + d + "/slurm/shards/shard2.json --csv " + d +
                "/slurm.csv")
                .code,
            0);
  EXPECT_EQ(pomona::test::readBytes(d + "/all.csv"), pomona::test::readBytes(d + "/slurm.csv"));
}

TEST(Cli, AnalyzeAnUnorganizedCloudFindsApplesIn3d) {
  // Issue 11: a merged cloud with no image grid: apples found by geometry, then clusters,
  // picking order, report and PLY as for a camera frame.
  const std::string d = pomona::test::scratch("cli_unorganized");
  const pomona::sim::CameraModel cam = pomona::sim::cameraModel("realsense-d415");
  pomona::sim::SceneOptions so;
  so.seed = 5;
  const pomona::sim::Scene world = pomona::sim::generateScene(so, cam);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& a : world.apples) c += a.center_m / static_cast<double>(world.apples.size());
  const auto merged = pomona::sim::renderMergedCloud(world, cam, pomona::sim::aroundPoses(c, c.z(), 4), 7);
  pomona::OrganizedCloud row;
  row.width = static_cast<int>(merged.cloud.size());
  row.height = 1;
  row.xyz = merged.cloud.xyz;
  row.bgr = merged.cloud.bgr;
  pomona::io::writeOrganizedPcd(d + "/merged.pcd", row);
  const CliRun r =
      cli("analyze " + d + "/merged.pcd --out " + d + "/r.json --report " + d + "/r.html --ply " + d + "/a.ply");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("apples located in 3D"), std::string::npos) << r.out;
  const auto frames = pomona::io::readResultsJson(d + "/r.json");
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_GE(frames[0].fruits.size(), world.apples.size() / 2);
  EXPECT_FALSE(frames[0].pick_order.empty());
  for (const auto& f : frames[0].fruits) EXPECT_GE(f.cluster, -1);
  EXPECT_EQ(cli("analyze " + d + "/merged.pcd --detections " + d + "/r.json").code, 2);
}
