// The `pomona` program end to end: exit codes, one-line reasons, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <sys/wait.h>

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
  for (const char* sub : {"synth", "analyze"}) {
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
}
