#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "pomona/error.hpp"
#include "pomona/io/json.hpp"
#include "test_util.hpp"

using namespace pomona;

namespace {
std::string errorOf(const std::string& path) {
  try {
    io::readDetectionsJson(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(DetectionsJson, RoundTrip) {
  const std::string dir = test::scratch("json_det");
  std::vector<Detection2D> d(2);
  d[0].box_px = {10, 20, 60.5, 80};
  d[0].score = 0.93;
  d[0].id = "a7";
  d[1].box_px = {100, 120, 140, 170};
  d[1].score = 0.5;
  io::writeDetectionsJson(dir + "/d.json", d);
  const auto r = io::readDetectionsJson(dir + "/d.json");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].id, "a7");
  EXPECT_DOUBLE_EQ(r[0].box_px.x1, 60.5);
  EXPECT_DOUBLE_EQ(r[1].score, 0.5);
  EXPECT_EQ(r[1].class_name, "apple");
}

TEST(DetectionsJson, AcceptsContractMinimum) {
  const std::string dir = test::scratch("json_min");
  test::writeBytes(dir + "/d.json", R"({"detections": [{"box_xyxy_px": [1, 2, 3, 4]}]})");
  const auto r = io::readDetectionsJson(dir + "/d.json");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_DOUBLE_EQ(r[0].score, 1.0);
  EXPECT_TRUE(r[0].id.empty());
}

TEST(DetectionsJson, WrongShapesNameThePath) {
  const std::string dir = test::scratch("json_bad");
  const std::string p = dir + "/d.json";
  test::writeBytes(p, "{\"detections\": [");
  EXPECT_NE(errorOf(p).find("invalid JSON"), std::string::npos);
  test::writeBytes(p, R"({"boxes": []})");
  EXPECT_NE(errorOf(p).find("detections"), std::string::npos);
  test::writeBytes(p, R"({"detections": {"a": 1}})");
  EXPECT_NE(errorOf(p).find("$.detections"), std::string::npos);
  test::writeBytes(p, R"({"detections": [{"box_xyxy_px": [1, 2, 3, 4]}, {"box_xyxy_px": [1, 2, 3]}]})");
  EXPECT_NE(errorOf(p).find("$.detections[1].box_xyxy_px"), std::string::npos) << errorOf(p);
  test::writeBytes(p, R"({"detections": [{"box_xyxy_px": [1, "2", 3, 4]}]})");
  EXPECT_NE(errorOf(p).find("box_xyxy_px[1]"), std::string::npos);
  test::writeBytes(p, R"({"detections": [{"box_xyxy_px": [1, 2, 3, 4], "score": "high"}]})");
  EXPECT_NE(errorOf(p).find("score"), std::string::npos);
  test::writeBytes(p, R"({"detections": [{"score": 0.3}]})");
  EXPECT_NE(errorOf(p).find("missing 'box_xyxy_px'"), std::string::npos);
  EXPECT_NE(errorOf(dir + "/none.json").find("not found"), std::string::npos);
}

TEST(ResultsJson, RoundTripKeepsContractFields) {
  const std::string dir = test::scratch("json_res");
  io::FrameResult fr;
  fr.source = "scene";
  fr.camera.fx = 600, fr.camera.width = 640, fr.camera.height = 480;
  Fruit ok;
  ok.id = "a0";
  ok.detection.box_px = {1, 2, 30, 40};
  ok.status = FruitStatus::ok;
  ok.center_m = Eigen::Vector3d(0.1, -0.2, 0.9);
  ok.radius_m = 0.036;
  ok.center_sigma_m = {0.001, 0.001, 0.002};
  ok.n_points = 812;
  ok.cluster = 0;
  ok.pick_rank = 1;
  ok.approach_clear = true;
  ok.approach_dir_m = Eigen::Vector3d(0.1, -0.2, 0.9).normalized();
  ok.approach_cost = 12;
  ok.blocked_by = "none";
  // Issue 13: a fitted fruit that was not clustered, not planned and not checked still
  // carries every planning field: -1 and null.
  Fruit noise = ok;
  noise.id = "a2";
  noise.cluster = -1, noise.pick_rank = -1, noise.approach_clear.reset(), noise.approach_dir_m.reset(),
  noise.blocked_by.clear();
  Fruit bad;
  bad.id = "a1";
  bad.status = FruitStatus::too_few_points;
  fr.fruits = {ok, bad, noise};
  fr.clusters = {{0, {"a0"}}};
  fr.pick_order = {"a0"};
  io::writeResultsJson(dir + "/r.json", {fr});
  const std::string text = test::readBytes(dir + "/r.json");
  EXPECT_NE(text.find("\"diameter_mm\": 72.0"), std::string::npos);
  const auto back = io::readResultsJson(dir + "/r.json");
  ASSERT_EQ(back.size(), 1u);
  ASSERT_EQ(back[0].fruits.size(), 3u);
  EXPECT_TRUE(back[0].fruits[0].center_m->isApprox(*ok.center_m));
  EXPECT_EQ(back[0].fruits[0].blocked_by, "none");
  EXPECT_DOUBLE_EQ(back[0].fruits[0].approach_cost, 12);
  ASSERT_TRUE(back[0].fruits[0].approach_dir_m.has_value());
  EXPECT_TRUE(back[0].fruits[0].approach_dir_m->isApprox(*ok.approach_dir_m));
  const auto j = nlohmann::json::parse(text);
  const auto& jn = j["frames"][0]["fruits"][2];
  for (const char* key : {"cluster", "pick_rank", "approach_clear", "blocked_by"}) EXPECT_TRUE(jn.contains(key)) << key;
  EXPECT_EQ(jn["cluster"], -1);
  EXPECT_EQ(jn["pick_rank"], -1);
  EXPECT_TRUE(jn["approach_clear"].is_null());
  EXPECT_EQ(back[0].fruits[2].cluster, -1);
  EXPECT_FALSE(back[0].fruits[2].approach_clear.has_value());
  EXPECT_FALSE(j["frames"][0]["fruits"][1].contains("cluster"));  // not fitted: nothing to plan
  EXPECT_FALSE(back[0].fruits[1].center_m.has_value());
  EXPECT_EQ(toString(back[0].fruits[1].status), "too_few_points");
  EXPECT_EQ(back[0].pick_order, std::vector<std::string>{"a0"});
  EXPECT_EQ(back[0].clusters[0].fruit_ids, std::vector<std::string>{"a0"});
  // A status the library does not know is refused, naming the field.
  std::string edited = text;
  edited.replace(edited.find("\"too_few_points\""), 16, "\"squashed\"");
  test::writeBytes(dir + "/bad_status.json", edited);
  try {
    io::readResultsJson(dir + "/bad_status.json");
    ADD_FAILURE() << "unknown status accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fruits[1].status"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("squashed"), std::string::npos) << e.what();
  }
}

namespace {

// fr written to dir/r.json and read back; then the same text with `good` (a piece of it) replaced
// by `bad`, and the error reading that gives.
struct RoundTrip {
  std::string text;
  nlohmann::json json;
  std::vector<io::FrameResult> back;
  std::string why;  // reading the edited text
};
RoundTrip roundTripThenBreak(const std::string& dir, const io::FrameResult& fr, const std::string& good,
                             const std::string& bad) {
  RoundTrip rt;
  io::writeResultsJson(dir + "/r.json", {fr});
  rt.text = test::readBytes(dir + "/r.json");
  rt.json = nlohmann::json::parse(rt.text);
  rt.back = io::readResultsJson(dir + "/r.json");
  std::string edited = rt.text;
  const size_t at = edited.find(good);
  if (at == std::string::npos) {
    ADD_FAILURE() << "no '" << good << "' in " << rt.text;
    return rt;
  }
  edited.replace(at, good.size(), bad);
  test::writeBytes(dir + "/bad.json", edited);
  rt.why = test::errorOf([&] { io::readResultsJson(dir + "/bad.json"); });
  return rt;
}

// A 640x480 frame's result, and an ok fruit of it at depth z (the fields the round trips vary
// are set by each test).
io::FrameResult vgaResult() {
  io::FrameResult fr;
  fr.camera.fx = 600, fr.camera.width = 640, fr.camera.height = 480;
  return fr;
}
Fruit okFruit(const std::string& id, double z) {
  Fruit f;
  f.id = id;
  f.status = FruitStatus::ok;
  f.center_m = Eigen::Vector3d(0, 0, z);
  return f;
}

}  // namespace

TEST(ResultsJson, ASpheroidsShapeRoundTripsAndABadOneIsNamed) {
  // The opt-in spheroid's shape (fit/spheroid_fit.hpp) is written for the fruits it refined
  // (polar ratio, its sigma and the height) and read back; a sphere carries none of it.
  const std::string dir = test::scratch("json_shape");
  io::FrameResult fr = vgaResult();
  Fruit flat = okFruit("a0", 0.8);
  flat.radius_m = 0.04;
  flat.polar_ratio = 0.9, flat.polar_ratio_sigma = 0.012;
  Fruit round = flat;
  round.id = "a1", round.polar_ratio = 1, round.polar_ratio_sigma = 0;
  fr.fruits = {flat, round};
  const RoundTrip rt = roundTripThenBreak(dir, fr, "\"polar_ratio\": 0.9", "\"polar_ratio\": -1.0");
  EXPECT_DOUBLE_EQ(rt.json["frames"][0]["fruits"][0]["height_mm"].get<double>(), 72.0);
  EXPECT_FALSE(rt.json["frames"][0]["fruits"][1].contains("polar_ratio"));
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[0].polar_ratio, 0.9);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[0].polar_ratio_sigma, 0.012);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[1].polar_ratio, 1.0);
  EXPECT_NE(rt.why.find("fruits[0].polar_ratio"), std::string::npos) << rt.why;
}

TEST(ResultsJson, TheBoxsReadingOfTheRadiusRoundTripsAndABadOneIsNamed) {
  // Where the box's angular size joined the radius (LocalizeOptions::fuse_box_radius) the fruit
  // carries the depth's own radius and the box's reading; a fruit without one carries neither
  // and reads back with its radius as the depth's.
  const std::string dir = test::scratch("json_box_radius");
  io::FrameResult fr = vgaResult();
  Fruit fused = okFruit("a0", 1.4);
  fused.radius_m = 0.036, fused.depth_radius_m = 0.04, fused.box_radius_m = 0.034, fused.box_radius_sigma_m = 0.003;
  Fruit plain = fused;
  plain.id = "a1", plain.depth_radius_m = plain.radius_m, plain.box_radius_m = plain.box_radius_sigma_m = 0;
  fr.fruits = {fused, plain};
  const RoundTrip rt = roundTripThenBreak(dir, fr, "\"box_radius_sigma_m\": 0.003", "\"box_radius_sigma_m\": -0.003");
  EXPECT_DOUBLE_EQ(rt.json["frames"][0]["fruits"][0]["box_radius_m"].get<double>(), 0.034);
  EXPECT_FALSE(rt.json["frames"][0]["fruits"][1].contains("box_radius_m"));
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[0].depth_radius_m, 0.04);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[0].box_radius_sigma_m, 0.003);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[1].depth_radius_m, 0.036);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[1].box_radius_sigma_m, 0.0);
  EXPECT_NE(rt.why.find("fruits[0].box_radius_sigma_m"), std::string::npos) << rt.why;
}

TEST(ResultsJson, TheSizePriorRoundTripsAndABadOneIsNamed) {
  // Where the frame's size prior joined the radius (size_prior.hpp) the fruit carries the radius
  // before it, its sigma and the prior, and its depth radius even without the box's reading (the
  // centre moved along its ray by the difference); a fruit without one reads back with its
  // radius as measured.
  const std::string dir = test::scratch("json_size_prior");
  io::FrameResult fr = vgaResult();
  Fruit shrunk = okFruit("a0", 1.4);
  shrunk.radius_m = 0.038, shrunk.radius_sigma_m = 0.002, shrunk.depth_radius_m = 0.046;
  shrunk.measured_radius_m = 0.046, shrunk.measured_radius_sigma_m = 0.009;
  shrunk.size_prior_m = 0.037, shrunk.size_prior_sigma_m = 0.0021;
  Fruit plain = shrunk;
  plain.id = "a1", plain.depth_radius_m = plain.measured_radius_m = plain.radius_m;
  plain.measured_radius_sigma_m = plain.radius_sigma_m, plain.size_prior_m = plain.size_prior_sigma_m = 0;
  fr.fruits = {shrunk, plain};
  const RoundTrip rt = roundTripThenBreak(dir, fr, "\"size_prior_sigma_m\": 0.0021", "\"size_prior_sigma_m\": -1");
  EXPECT_DOUBLE_EQ(rt.json["frames"][0]["fruits"][0]["depth_radius_m"].get<double>(), 0.046);
  EXPECT_FALSE(rt.json["frames"][0]["fruits"][1].contains("measured_radius_m"));
  const Fruit& back = rt.back[0].fruits[0];
  EXPECT_DOUBLE_EQ(back.measured_radius_m, 0.046);
  EXPECT_DOUBLE_EQ(back.measured_radius_sigma_m, 0.009);
  EXPECT_DOUBLE_EQ(back.size_prior_m, 0.037);
  EXPECT_DOUBLE_EQ(back.size_prior_sigma_m, 0.0021);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[1].measured_radius_m, 0.038);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[1].measured_radius_sigma_m, 0.002);
  EXPECT_DOUBLE_EQ(rt.back[0].fruits[1].size_prior_sigma_m, 0.0);
  EXPECT_NE(rt.why.find("fruits[0].size_prior_sigma_m"), std::string::npos) << rt.why;
}

TEST(ResultsJson, StreamedWriterWritesTheSameBytes) {
  // A batch streams its results frame by frame (ResultsJsonWriter); the file must be the one
  // writeResultsJson writes from all the frames at once, with and without a shard, empty too.
  const std::string dir = test::scratch("json_stream");
  io::FrameResult a;
  a.source = "f1";
  a.camera.fx = 600, a.camera.width = 640, a.camera.height = 480;
  Fruit ok;
  ok.id = "a0";
  ok.status = FruitStatus::ok;
  ok.center_m = Eigen::Vector3d(0.1, -0.2, 0.9);
  ok.radius_m = 0.036;
  ok.cluster = 0;
  ok.pick_rank = 0;
  a.fruits = {ok, ok};
  a.clusters = {{0, {"a0"}}};
  a.pick_order = {"a0"};
  a.annotated_png = "img/f1.png";
  io::FrameResult failed;
  failed.source = "bad \"quoted\".pcd";
  failed.error = "truncated\nfile";
  const std::vector<std::vector<io::FrameResult>> cases = {{}, {a}, {a, failed, a}};
  for (const io::ShardInfo& shard : {io::ShardInfo{}, io::ShardInfo{2, 3, 7}})
    for (const auto& frames : cases) {
      io::writeResultsJson(dir + "/whole.json", frames, shard);
      {
        io::ResultsJsonWriter w(dir + "/streamed.json");
        for (const auto& f : frames) w.add(f);
        w.finish(shard);
      }
      EXPECT_EQ(test::readBytes(dir + "/whole.json"), test::readBytes(dir + "/streamed.json"))
          << frames.size() << " frames, shard " << shard.index;
      const io::ResultsFile back = io::readResultsFile(dir + "/streamed.json");
      EXPECT_EQ(back.frames.size(), frames.size());
      EXPECT_EQ(back.shard.index, shard.index);
      EXPECT_EQ(back.shard.inputs_total, shard.inputs_total);
    }
  // Unfinished (an error mid-batch): the old file stays, no temporary is left.
  test::writeBytes(dir + "/keep.json", "old");
  {
    io::ResultsJsonWriter w(dir + "/keep.json");
    w.add(a);
  }
  EXPECT_EQ(test::readBytes(dir + "/keep.json"), "old");
  size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 3u);
  // A non-finite number is refused with its path.
  io::FrameResult nan = a;
  nan.fruits[1].radius_m = std::nan("");
  io::ResultsJsonWriter w(dir + "/nan.json");
  try {
    w.add(nan);
    FAIL() << "a NaN radius was written";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("$.frames[0]"), std::string::npos) << e.what();
  }
}
