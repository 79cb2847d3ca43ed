#include "pomona/io/scene_dir.hpp"

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "pomona/error.hpp"
#include "pomona/depth_noise.hpp"
#include "pomona/io/safe_output.hpp"
#include "pomona/io/json.hpp"
#include "pomona/io/pcd.hpp"
#include "pomona/io/rgbd_frame.hpp"

using nlohmann::json;

namespace pomona::io {
using sim::AppleTruth;
using sim::Surface;
using sim::Variety;

namespace {
json vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

const char* const kLabels[] = {"none", "apple", "leaf", "branch", "trunk", "wire", "post", "ground", "hedge"};

// Each pixel's label (kLabels' index) in all three channels.
ColorImage labelsImage(const sim::Scene& scene, const sim::Rendered& r) {
  ColorImage labels;
  labels.width = r.frame.intrinsics.width, labels.height = r.frame.intrinsics.height;
  labels.bgr.assign(static_cast<size_t>(labels.width) * labels.height * 3, 0);
  for (size_t i = 0; i < r.surface.size() && 3 * i + 2 < labels.bgr.size(); ++i) {
    std::uint8_t v = 0;
    switch (r.surface[i]) {
      case Surface::none: v = 0; break;
      case Surface::apple: v = 1; break;
      case Surface::leaf: v = 2; break;
      case Surface::branch: {
        const std::string& kind = scene.branches[static_cast<size_t>(r.object[i])].kind;
        v = kind == "trunk" ? 4 : kind == "wire" ? 5 : kind == "post" ? 6 : 3;
        break;
      }
      case Surface::ground: v = 7; break;
      case Surface::hedge: v = 8; break;
    }
    labels.bgr[3 * i] = labels.bgr[3 * i + 1] = labels.bgr[3 * i + 2] = v;
  }
  return labels;
}
}  // namespace

void writeSceneDir(const std::string& dir, const sim::Scene& scene, const sim::CameraModel& camera,
                   const sim::Rendered& r) {
  writeFrameDir(dir, r.frame, camera.name);
  const std::string pcd = (std::filesystem::path(dir) / "cloud.pcd").string();
  writeOrganizedPcd(pcd, *r.frame.cloud, PcdEncoding::binary_compressed,
                    findSensorPreset(camera.name) ? camera.name : "");

  json j;
  j["camera"] = camera.name;
  j["seed"] = scene.seed;
  j["background"] = sim::toString(scene.background);
  j["ground_y_m"] = scene.ground_y_m;
  j["frame"] = "camera (optical: x right, y down, z forward), metres";
  j["apples"] = json::array();
  for (size_t k = 0; k < r.truth.size(); ++k) {
    const AppleTruth& t = r.truth[k];
    json a = {{"id", t.id},
              {"center_m", vec3(t.center_m)},
              {"radius_m", t.radius_m},
              {"variety", sim::toString(t.variety)},
              {"visible_fraction", t.visible_fraction},
              {"visible_px", t.visible_px},
              {"silhouette_px", t.silhouette_px}};
    if (t.visible_px > 0)
      a["box_xyxy_px"] = {t.box_px.x0, t.box_px.y0, t.box_px.x1, t.box_px.y1};
    else
      a["box_xyxy_px"] = nullptr;
    if (k < scene.apples.size() && scene.apples[k].polar_ratio != 1.0) {  // oblate: radius_m is the equatorial one
      a["polar_ratio"] = scene.apples[k].polar_ratio;
      a["axis"] = vec3(scene.apples[k].axis);
    }
    j["apples"].push_back(a);
  }
  j["branches"] = json::array();  // every kind is rigid: a gripper must not pass through it
  for (const auto& c : scene.branches)
    j["branches"].push_back({{"kind", c.kind},
                             {"p0_m", vec3(c.p0_m)},
                             {"p1_m", vec3(c.p1_m)},
                             {"radius_m", c.radius_m},
                             {"green", c.green},
                             {"rigid", true}});
  // What each pixel shows (issue 13): labels.png, the label in every channel.
  j["labels"] = {{"file", "labels.png"}, {"values", json::object()}};
  for (int k = 0; k < 9; ++k) j["labels"]["values"][std::to_string(k)] = kLabels[k];
  writeColorImage((std::filesystem::path(dir) / "labels.png").string(), labelsImage(scene, r));
  j["leaves"] = json::array();
  for (const auto& l : scene.leaves)
    j["leaves"].push_back({{"center_m", vec3(l.center_m)},
                           {"axis_u", vec3(l.axis_u)},
                           {"axis_v", vec3(l.axis_v)},
                           {"semi_u_m", l.semi_u_m},
                           {"semi_v_m", l.semi_v_m}});
  // Truth boxes as detections (ids = truth ids): the input `pomona analyze` needs when the
  // detector is not under test.
  std::vector<Detection2D> dets;
  for (const auto& t : r.truth) {
    if (t.visible_px < 20) continue;
    Detection2D d;
    d.box_px = t.box_px;
    d.id = t.id;
    dets.push_back(d);
  }
  writeDetectionsJson((std::filesystem::path(dir) / "detections.json").string(), dets);

  const std::string path = (std::filesystem::path(dir) / "truth.json").string();
  writeTextFileAtomically(path, j.dump(1) + "\n", "truth file");
}

std::vector<AppleTruth> readTruthJson(const std::string& path) {
  if (!std::filesystem::exists(path)) throw Error(path + ": truth file not found");
  std::ifstream in(path);
  std::vector<AppleTruth> out;
  try {
    const json j = json::parse(in);
    for (const auto& a : j.at("apples")) {
      AppleTruth t;
      t.id = a.at("id").get<std::string>();
      const auto c = a.at("center_m").get<std::vector<double>>();
      if (c.size() != 3) throw Error(path + ": apple " + t.id + ": center_m must have 3 values");
      t.center_m = {c[0], c[1], c[2]};
      t.radius_m = a.at("radius_m").get<double>();
      t.visible_fraction = a.at("visible_fraction").get<double>();
      t.visible_px = a.value("visible_px", 0);
      t.silhouette_px = a.value("silhouette_px", 0);
      const std::string v = a.value("variety", "red");
      t.variety = v == "green" ? Variety::green : (v == "bicolour" ? Variety::bicolour : Variety::red);
      if (a.contains("box_xyxy_px") && a["box_xyxy_px"].is_array()) {
        const auto b = a["box_xyxy_px"].get<std::vector<double>>();
        if (b.size() != 4) throw Error(path + ": apple " + t.id + ": box_xyxy_px must have 4 values");
        t.box_px = {b[0], b[1], b[2], b[3]};
      }
      out.push_back(t);
    }
  } catch (const json::exception& e) {
    throw Error(path + ": not a Pomona truth.json (" + std::string(e.what()) + ")");
  }
  return out;
}

}  // namespace pomona::io
