#include "pomona/io/json.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "util/input_file.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

using nlohmann::json;

namespace pomona::io {
namespace {

json parseFile(const std::string& path) {
  util::requireInputFile(path, "JSON file");
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open JSON file");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {  // syntax, and numbers out of range such as 1e400
    throw Error(path + ": invalid JSON (" + std::string(e.what()) + ")");
  }
}

// A NaN or infinity would be written as null and read back as a type error (or, by other
// tools, as 0): refuse it, naming where it is.
void requireFinite(const std::string& path, const json& j, const std::string& where) {
  if (j.is_number_float() && !std::isfinite(j.get<double>()))
    throw Error(path + ": refusing to write a non-finite number at " + where);
  if (j.is_array())
    for (size_t i = 0; i < j.size(); ++i) requireFinite(path, j[i], where + "[" + std::to_string(i) + "]");
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) requireFinite(path, it.value(), where + "." + it.key());
}

void writeFile(const std::string& path, const json& j) {
  requireFinite(path, j, "$");
  writeFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp);
    if (!out) throw Error(path + ": cannot open for writing");
    out << j.dump(2) << "\n";
    out.close();
    if (!out) throw Error(path + ": write failed (disk full?)");
  });
}

// Field access that names the JSON path on failure.
struct Ctx {
  const std::string& file;
  std::string where;
  [[noreturn]] void fail(const std::string& what) const { throw Error(file + ": " + where + ": " + what); }
};

double number(const Ctx& c, const json& j) {
  if (!j.is_number()) c.fail("expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) c.fail("expected a finite number");
  return v;
}

Detection2D parseDetection(const Ctx& c, const json& j) {
  if (!j.is_object()) c.fail("expected an object");
  Detection2D d;
  auto box = j.find("box_xyxy_px");
  if (box == j.end()) c.fail("missing 'box_xyxy_px' ([x0, y0, x1, y1] in pixels)");
  if (!box->is_array() || box->size() != 4) Ctx{c.file, c.where + ".box_xyxy_px"}.fail("expected [x0, y0, x1, y1]");
  double v[4];
  for (int i = 0; i < 4; ++i)
    v[i] = number(Ctx{c.file, c.where + ".box_xyxy_px[" + std::to_string(i) + "]"}, (*box)[i]);
  d.box_px = {v[0], v[1], v[2], v[3]};
  if (auto s = j.find("score"); s != j.end()) d.score = number(Ctx{c.file, c.where + ".score"}, *s);
  if (auto s = j.find("id"); s != j.end()) {
    if (s->is_string())
      d.id = s->get<std::string>();
    else if (s->is_number_integer())
      d.id = std::to_string(s->get<long long>());
    else
      Ctx{c.file, c.where + ".id"}.fail("expected a string");
  }
  if (auto s = j.find("class"); s != j.end()) {
    if (!s->is_string()) Ctx{c.file, c.where + ".class"}.fail("expected a string");
    d.class_name = s->get<std::string>();
  }
  if (auto s = j.find("class_id"); s != j.end()) {
    const Ctx k{c.file, c.where + ".class_id"};
    if (!s->is_number_integer()) k.fail("expected an integer");
    const double v = s->get<double>();
    if (v < -1 || v > 1e6) k.fail("expected a class index in [-1, 1000000]");
    d.class_id = static_cast<int>(v);
  }
  return d;
}

json detectionJson(const Detection2D& d) {
  json j = {{"box_xyxy_px", {d.box_px.x0, d.box_px.y0, d.box_px.x1, d.box_px.y1}},
            {"score", d.score},
            {"class", d.class_name},
            {"class_id", d.class_id}};
  if (!d.id.empty()) j["id"] = d.id;
  return j;
}

json vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

json fruitJson(const Fruit& f) {
  json j = {
      {"id", f.id},
      {"box_xyxy_px", {f.detection.box_px.x0, f.detection.box_px.y0, f.detection.box_px.x1, f.detection.box_px.y1}},
      {"score", f.detection.score},
      {"status", toString(f.status)},
      {"visible_fraction", f.visible_fraction},
      {"n_points", f.n_points}};
  if (f.center_m) {
    j["center_m"] = vec3(*f.center_m);
    j["radius_m"] = f.radius_m;
    j["diameter_mm"] = 2000.0 * f.radius_m;
    j["center_sigma_m"] = vec3(f.center_sigma_m);
    j["radius_sigma_m"] = f.radius_sigma_m;
    if (f.box_radius_sigma_m > 0 || f.size_prior_sigma_m > 0) j["depth_radius_m"] = f.depth_radius_m;
    if (f.box_radius_sigma_m > 0) {  // the box's angular size joined the radius (localize.hpp)
      j["box_radius_m"] = f.box_radius_m;
      j["box_radius_sigma_m"] = f.box_radius_sigma_m;
    }
    if (f.size_prior_sigma_m > 0) {  // the frame's size prior joined it (size_prior.hpp)
      j["measured_radius_m"] = f.measured_radius_m;
      j["measured_radius_sigma_m"] = f.measured_radius_sigma_m;
      j["size_prior_m"] = f.size_prior_m;
      j["size_prior_sigma_m"] = f.size_prior_sigma_m;
    }
    if (f.polar_ratio_sigma > 0) {  // the spheroid refinement's shape (fit/spheroid_fit.hpp)
      j["polar_ratio"] = f.polar_ratio;
      j["polar_ratio_sigma"] = f.polar_ratio_sigma;
      j["polar_axis"] = vec3(f.polar_axis);
      j["height_mm"] = 2000.0 * f.radius_m * f.polar_ratio;
    }
  }
  if (f.center_base_m) j["center_base_m"] = vec3(*f.center_base_m);
  // A fitted fruit carries every planning field (issue 13), so consumers never meet a missing
  // one: cluster -1 (noise), pick_rank -1 (skipped), null when planning did not run.
  if (f.center_m || f.cluster >= 0) j["cluster"] = f.cluster;
  if (f.center_m || f.pick_rank >= 0) j["pick_rank"] = f.pick_rank;
  if (f.approach_clear)
    j["approach_clear"] = *f.approach_clear;
  else if (f.center_m)
    j["approach_clear"] = nullptr;
  if (!f.blocked_by.empty())
    j["blocked_by"] = f.blocked_by;
  else if (f.center_m)
    j["blocked_by"] = nullptr;
  if (f.approach_dir_m) j["approach_dir_m"] = vec3(*f.approach_dir_m), j["approach_cost"] = f.approach_cost;
  if (f.approach_dir_base) j["approach_dir_base"] = vec3(*f.approach_dir_base);
  return j;
}

json frameJson(const FrameResult& fr) {
  if (!fr.error.empty()) return {{"source", fr.source}, {"error", fr.error}};
  json jf = {{"source", fr.source},
             {"camera",
              {{"fx", fr.camera.fx},
               {"fy", fr.camera.fy},
               {"cx", fr.camera.cx},
               {"cy", fr.camera.cy},
               {"width", fr.camera.width},
               {"height", fr.camera.height}}},
             {"fruits", json::array()},
             {"clusters", json::array()},
             {"pick_order", fr.pick_order}};
  for (const auto& f : fr.fruits) jf["fruits"].push_back(fruitJson(f));
  for (const auto& c : fr.clusters) jf["clusters"].push_back({{"id", c.id}, {"fruit_ids", c.fruit_ids}});
  if (!fr.annotated_png.empty()) jf["annotated_png"] = fr.annotated_png;
  return jf;
}

json shardJson(const ShardInfo& shard) {
  return {{"index", shard.index}, {"count", shard.count}, {"inputs_total", shard.inputs_total}};
}

json resultsJson(const std::vector<FrameResult>& frames, const ShardInfo& shard) {
  json out = {{"frames", json::array()}};
  if (shard.index > 0) out["shard"] = shardJson(shard);
  for (const auto& fr : frames) out["frames"].push_back(frameJson(fr));
  return out;
}

// j.dump(2) with every line after the first indented by `by` more spaces: how a value nested
// at that depth appears in its parent's dump(2).
std::string indentedDump(const json& j, size_t by) {
  const std::string text = j.dump(2), pad(by, ' ');
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (char c : text) {
    out += c;
    if (c == '\n') out += pad;
  }
  return out;
}

std::optional<Eigen::Vector3d> optVec3(const Ctx& c, const json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end()) return std::nullopt;
  Ctx k{c.file, c.where + "." + key};
  if (!it->is_array() || it->size() != 3) k.fail("expected [x, y, z]");
  return Eigen::Vector3d(number(k, (*it)[0]), number(k, (*it)[1]), number(k, (*it)[2]));
}

}  // namespace

std::vector<FrameResult> parseResults(const std::string& path, const json& j);
ShardInfo parseShardInfo(const std::string& path, const json& j);

std::vector<Detection2D> readDetectionsJson(const std::string& path, const InputLimits& limits) {
  const json j = parseFile(path);
  const Ctx root{path, "$"};
  const json* list = nullptr;
  if (j.is_object() && j.contains("detections"))
    list = &j["detections"];
  else if (j.is_array())
    list = &j;
  else
    root.fail("expected {\"detections\": [...]}");
  if (!list->is_array()) Ctx{path, "$.detections"}.fail("expected an array");
  if (list->size() > static_cast<size_t>(limits.max_detections))
    Ctx{path, "$.detections"}.fail(std::to_string(list->size()) + " detections, more than the limit of " +
                                   std::to_string(limits.max_detections));
  std::vector<Detection2D> out;
  for (size_t i = 0; i < list->size(); ++i)
    out.push_back(parseDetection(Ctx{path, "$.detections[" + std::to_string(i) + "]"}, (*list)[i]));
  return out;
}

void writeDetectionsJson(const std::string& path, const std::vector<Detection2D>& detections) {
  json j = {{"detections", json::array()}};
  for (const auto& d : detections) j["detections"].push_back(detectionJson(d));
  writeFile(path, j);
}

void writeDetectionsJson(const std::string& path, const std::vector<ImageDetections>& images) {
  json j = {{"images", json::array()}};
  for (const auto& im : images) {
    json ji = {{"file", im.file}, {"detections", json::array()}};
    for (const auto& d : im.detections) ji["detections"].push_back(detectionJson(d));
    j["images"].push_back(ji);
  }
  writeFile(path, j);
}

std::string resultsJsonString(const std::vector<FrameResult>& frames, const ShardInfo& shard) {
  return resultsJson(frames, shard).dump(2);
}

void writeResultsJson(const std::string& path, const std::vector<FrameResult>& frames, const ShardInfo& shard) {
  writeFile(path, resultsJson(frames, shard));
}

std::vector<FrameResult> readResultsJson(const std::string& path) { return readResultsFile(path).frames; }

// The same text as writeFile(path, resultsJson(frames, shard)): "{\n  \"frames\": [\n    {...},\n
// ...\n  ]" then the shard (keys in nlohmann's sorted order), one frame at a time.
ResultsJsonWriter::ResultsJsonWriter(const std::string& path) : file_(path, "the results JSON"), path_(path) {
  file_.write("{\n  \"frames\": [");
}

void ResultsJsonWriter::add(const FrameResult& frame) {
  const json j = frameJson(frame);
  requireFinite(path_, j, "$.frames[" + std::to_string(n_) + "]");
  file_.write(std::string(n_ == 0 ? "\n    " : ",\n    ") + indentedDump(j, 4));
  ++n_;
}

void ResultsJsonWriter::finish(const ShardInfo& shard) {
  file_.write(n_ == 0 ? "]" : "\n  ]");
  if (shard.index > 0) file_.write(",\n  \"shard\": " + indentedDump(shardJson(shard), 2));
  file_.write("\n}\n");
  file_.commit();
}

ResultsFile readResultsFile(const std::string& path) {
  try {
    const json j = parseFile(path);
    ResultsFile r;
    r.frames = parseResults(path, j);
    r.shard = parseShardInfo(path, j);
    return r;
  } catch (const json::exception& e) {
    throw Error(path + ": results JSON has a field of the wrong type (" + std::string(e.what()) + ")");
  }
}

namespace {

// Optional fields of a results file: the type and range are checked (a float that does not fit
// an int is an error, not undefined behaviour).
double optNumber(const Ctx& c, const json& j, const char* key, double fallback) {
  auto it = j.find(key);
  return it == j.end() ? fallback : number(Ctx{c.file, c.where + "." + key}, *it);
}

int optInt(const Ctx& c, const json& j, const char* key, int fallback, int lo, int hi) {
  auto it = j.find(key);
  if (it == j.end()) return fallback;
  const Ctx k{c.file, c.where + "." + key};
  const double v = number(k, *it);
  if (v != std::floor(v) || v < lo || v > hi)
    k.fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<int>(v);
}

// One fruit of a frame (cf names it: $.frames[i].fruits[k]): its detection, status and every
// optional field, each checked.
Fruit parseFruit(const Ctx& cf, const json& jf) {
  constexpr int kMaxInt = std::numeric_limits<int>::max();
  Fruit f;
  f.detection = parseDetection(cf, jf);
  f.id = jf.value("id", "");
  f.detection.id = f.id;
  if (jf.contains("status")) {  // absent: not_fitted
    const Ctx cs{cf.file, cf.where + ".status"};
    if (!jf["status"].is_string()) cs.fail("expected a string");
    try {
      f.status = parseFruitStatus(jf["status"].get<std::string>());
    } catch (const Error& e) {
      cs.fail(e.what());
    }
  }
  f.center_m = optVec3(cf, jf, "center_m");
  f.center_base_m = optVec3(cf, jf, "center_base_m");
  if (auto s = optVec3(cf, jf, "center_sigma_m")) f.center_sigma_m = *s;
  f.radius_m = optNumber(cf, jf, "radius_m", 0.0);
  f.radius_sigma_m = optNumber(cf, jf, "radius_sigma_m", 0.0);
  // The box's reading of the radius and the frame's size prior (absent: none joined it, the
  // radius is the depth's own).
  for (auto [key, field, fallback] :
       {std::tuple{"depth_radius_m", &f.depth_radius_m, f.radius_m}, std::tuple{"box_radius_m", &f.box_radius_m, 0.0},
        std::tuple{"box_radius_sigma_m", &f.box_radius_sigma_m, 0.0},
        std::tuple{"measured_radius_m", &f.measured_radius_m, f.radius_m},
        std::tuple{"measured_radius_sigma_m", &f.measured_radius_sigma_m, f.radius_sigma_m},
        std::tuple{"size_prior_m", &f.size_prior_m, 0.0},
        std::tuple{"size_prior_sigma_m", &f.size_prior_sigma_m, 0.0}}) {
    *field = optNumber(cf, jf, key, fallback);
    if (!(*field >= 0)) Ctx{cf.file, cf.where + "." + key}.fail("expected a number >= 0");
  }
  f.visible_fraction = optNumber(cf, jf, "visible_fraction", 0.0);
  f.polar_ratio = optNumber(cf, jf, "polar_ratio", 1.0);
  if (!(f.polar_ratio > 0 && f.polar_ratio <= 3)) Ctx{cf.file, cf.where + ".polar_ratio"}.fail("expected a number in (0, 3]");
  f.polar_ratio_sigma = optNumber(cf, jf, "polar_ratio_sigma", 0.0);
  if (!(f.polar_ratio_sigma >= 0)) Ctx{cf.file, cf.where + ".polar_ratio_sigma"}.fail("expected a number >= 0");
  if (auto u = optVec3(cf, jf, "polar_axis")) {
    if (!(std::abs(u->norm() - 1) < 1e-3)) Ctx{cf.file, cf.where + ".polar_axis"}.fail("expected a unit vector");
    f.polar_axis = u->normalized();
  }
  f.n_points = optInt(cf, jf, "n_points", 0, 0, kMaxInt);
  f.cluster = optInt(cf, jf, "cluster", -1, -1, kMaxInt);
  f.pick_rank = optInt(cf, jf, "pick_rank", -1, -1, kMaxInt);
  if (jf.contains("approach_clear") && !jf["approach_clear"].is_null()) {
    if (!jf["approach_clear"].is_boolean()) cf.fail("approach_clear: expected true, false or null");
    f.approach_clear = jf["approach_clear"].get<bool>();
  }
  if (jf.contains("blocked_by") && !jf["blocked_by"].is_null()) {
    const json& b = jf["blocked_by"];
    if (!b.is_string() || (b != "none" && b != "leaves" && b != "branch" && b != "fruit"))
      cf.fail("blocked_by: expected none, leaves, branch, fruit or null");
    f.blocked_by = b.get<std::string>();
  }
  f.approach_dir_m = optVec3(cf, jf, "approach_dir_m");
  f.approach_dir_base = optVec3(cf, jf, "approach_dir_base");
  f.approach_cost = optNumber(cf, jf, "approach_cost", 0.0);
  return f;
}

// One frame of a results file (c names it: $.frames[i]).
FrameResult parseFrameResult(const Ctx& c, const json& jf) {
  const std::string& path = c.file;
  constexpr int kMaxInt = std::numeric_limits<int>::max();
  if (!jf.is_object()) c.fail("expected an object");
  FrameResult fr;
  if (auto src = jf.find("source"); src != jf.end() && !src->is_string())
    Ctx{path, c.where + ".source"}.fail("expected a string");
  fr.source = jf.value("source", "");
  if (auto err = jf.find("error"); err != jf.end()) {
    if (!err->is_string()) Ctx{path, c.where + ".error"}.fail("expected a string");
    fr.error = err->get<std::string>();
  }
  if (auto cam = jf.find("camera"); cam != jf.end() && cam->is_object()) {
    const Ctx cc{path, c.where + ".camera"};
    fr.camera.fx = optNumber(cc, *cam, "fx", 0.0);
    fr.camera.fy = optNumber(cc, *cam, "fy", 0.0);
    fr.camera.cx = optNumber(cc, *cam, "cx", 0.0);
    fr.camera.cy = optNumber(cc, *cam, "cy", 0.0);
    fr.camera.width = optInt(cc, *cam, "width", 0, 0, kMaxInt);
    fr.camera.height = optInt(cc, *cam, "height", 0, 0, kMaxInt);
  }
  const json& fruits = jf.contains("fruits") ? jf["fruits"] : json::array();
  if (!fruits.is_array()) Ctx{path, c.where + ".fruits"}.fail("expected an array");
  for (size_t k = 0; k < fruits.size(); ++k)
    fr.fruits.push_back(parseFruit({path, c.where + ".fruits[" + std::to_string(k) + "]"}, fruits[k]));
  if (jf.contains("clusters")) {
    if (!jf["clusters"].is_array()) Ctx{path, c.where + ".clusters"}.fail("expected an array");
    for (size_t k = 0; k < jf["clusters"].size(); ++k) {
      const json& jc = jf["clusters"][k];
      const Ctx ck{path, c.where + ".clusters[" + std::to_string(k) + "]"};
      if (!jc.is_object()) ck.fail("expected an object");
      fr.clusters.push_back({optInt(ck, jc, "id", 0, -1, kMaxInt), jc.value("fruit_ids", std::vector<std::string>{})});
    }
  }
  if (jf.contains("pick_order")) fr.pick_order = jf["pick_order"].get<std::vector<std::string>>();
  if (auto png = jf.find("annotated_png"); png != jf.end()) {
    if (!png->is_string()) Ctx{path, c.where + ".annotated_png"}.fail("expected a string");
    fr.annotated_png = png->get<std::string>();
  }
  return fr;
}

}  // namespace

std::vector<FrameResult> parseResults(const std::string& path, const json& j) {
  if (!j.is_object() || !j.contains("frames") || !j["frames"].is_array())
    Ctx{path, "$"}.fail("expected {\"frames\": [...]}");
  std::vector<FrameResult> out;
  for (size_t i = 0; i < j["frames"].size(); ++i)
    out.push_back(parseFrameResult({path, "$.frames[" + std::to_string(i) + "]"}, j["frames"][i]));
  return out;
}

ShardInfo parseShardInfo(const std::string& path, const json& j) {
  ShardInfo s;
  auto it = j.find("shard");
  if (it == j.end()) return s;
  const Ctx c{path, "$.shard"};
  if (!it->is_object()) c.fail("expected {\"index\", \"count\", \"inputs_total\"}");
  constexpr int kMaxShards = 1000000;
  s.count = optInt(c, *it, "count", 0, 1, kMaxShards);
  s.index = optInt(c, *it, "index", 0, 1, kMaxShards);
  if (s.count == 0 || s.index == 0 || s.index > s.count) c.fail("expected 1 <= index <= count");
  const double total = optNumber(c, *it, "inputs_total", -1.0);
  if (total < 0 || total != std::floor(total) || total > 1e15)
    Ctx{path, "$.shard.inputs_total"}.fail("expected a count");
  s.inputs_total = static_cast<size_t>(total);
  return s;
}

FrameResult frameResult(const std::string& source, const Intrinsics& camera, std::vector<Fruit> fruits,
                        const std::vector<std::vector<std::string>>& clusters, const std::vector<int>& pick_order) {
  FrameResult fr;
  fr.source = source;
  fr.camera = camera;
  for (size_t c = 0; c < clusters.size(); ++c) fr.clusters.push_back({static_cast<int>(c), clusters[c]});
  for (int i : pick_order) {
    if (i < 0 || static_cast<size_t>(i) >= fruits.size())
      throw Error("frame result: pick order index " + std::to_string(i) + " is outside the " +
                  std::to_string(fruits.size()) + " fruits");
    fr.pick_order.push_back(fruits[static_cast<size_t>(i)].id);
  }
  fr.fruits = std::move(fruits);
  return fr;
}

}  // namespace pomona::io
