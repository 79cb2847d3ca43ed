#include "pomona/io/pipeline_config_yaml.hpp"

#include <cstdio>
#include <cstdlib>
#include <set>
#include <sstream>
#include <variant>
#include <vector>

#include "io/yaml_file.hpp"
#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

namespace {

using Ref = std::variant<double*, int*, bool*, std::string*, std::vector<int>*>;

struct Field {
  std::string key;  // "section.name" or "name"
  Ref ref;
  std::string comment;  // what it is, with its unit
};

// The one list of keys: the reader, the writer and `config --dump` all walk it.
std::vector<Field> fieldsOf(PipelineConfig& c) {
  detect::DetectorConfig& d = c.detector;
  return {
      {"sensor", &c.sensor, "depth sensor preset: " + sensorPresetNames() + ", or custom (depth_noise as given)"},
      {"depth_noise.sigma0_m", &c.depth_noise.sigma0_m,
       "depth noise sigma(z) = sigma0_m + per_m z + per_m2 z^2 (1 sigma, metres)"},
      {"depth_noise.per_m", &c.depth_noise.per_m, "linear term (time of flight)"},
      {"depth_noise.per_m2", &c.depth_noise.per_m2, "quadratic term (stereo)"},
      {"estimate_noise", &c.estimate_noise, "tighten the model per frame by the noise measured in it (never widened)"},
      {"align_boxes", &c.align_boxes,
       "estimate the colour-depth offset and box looseness from each frame's fits, and refit with aligned boxes"},
      {"real_frame_defences", &c.real_frame_defences,
       "refit fits without their points of another colour than the fruit (leaves against its rim), and "
       "spheres grown past the box's outline: look past no-depth bands beside a box, fit the box outline, "
       "seed from the box's angular size (issue 12; off: the plain fit)"},
      {"box_radius", &c.box_radius,
       "combine each fit's radius with the box's angular size at the fit's range where the fruit's outline "
       "touches both box sides of an axis (with real_frame_defences; off: the depth's radius alone)"},
      {"size_prior", &c.size_prior,
       "combine each fit's radius with the mean and spread of the frame's other fruit whose box read their "
       "size (with box_radius; off: each fruit's own readings alone, e.g. for size grading)"},
      {"fruit_spheroid", &c.fruit_spheroid,
       "fit each apple as a spheroid about the up axis (the camera's -y; the base's +z with a hand-eye "
       "result) where its points show one: equatorial diameter and polar_ratio (opt-in; docs/benchmarks.md)"},
      {"fruit_flattening_rms", &c.fruit_flattening_rms,
       "rms flattening of the fruit (1 - polar / equatorial radius) the fits' sigmas allow for "
       "(0.087: apples 0.85-1; 0 = spheres)"},
      {"radius.min_m", &c.radius.min_m, "smallest plausible apple radius, metres (lift window, fit bounds)"},
      {"radius.max_m", &c.radius.max_m, "largest plausible apple radius, metres"},
      {"detector.kind", &d.kind, "builtin (the shipped model), colour (no weights) or onnx (detector.model)"},
      {"detector.model", &d.model, "YOLO ONNX file for kind onnx (YOLOv5/v8/11/YOLOX exports)"},
      {"detector.layout", &d.layout, "onnx output layout: auto, yolov5, yolov8, yolo11, yolox"},
      {"detector.nms", &d.nms, "hard, soft-linear or soft-gaussian; empty = the detector's own"},
      {"detector.input_size", &d.input_size, "network input side in pixels, a multiple of 32; 0 = the detector's own"},
      {"detector.tiling", &d.tiling,
       "images larger than the network's field: off, auto (one pass with the input grown to the tile scale "
       "when the model takes any size, else tiles) or on (overlapping tiles, one NMS)"},
      {"detector.tile_size", &d.tile_size,
       "tile side in image pixels; 0 = the detector's own (builtin 640, onnx its input side)"},
      {"detector.score", &d.score, "score threshold in [0, 1]; negative = the detector's own"},
      {"detector.iou", &d.iou, "NMS IoU threshold (onnx)"},
      {"detector.classes", &d.classes, "class ids kept (e.g. [ 47 ] for COCO apple); empty = all"},
      {"detector.max_detections", &d.max_detections, "most detections per frame"},
      {"map_resolution_m", &c.map_resolution_m, "obstacle octree voxel edge, metres"},
      {"map_max_range_m", &c.map_max_range_m, "points farther from the camera are not mapped, metres"},
      {"classify_leaves", &c.classify_leaves,
       "leaf voxels are soft (a gripper may push through a few); false = all rigid"},
      {"gripper_radius_m", &c.gripper_radius_m, "approach corridor radius, metres"},
      {"standoff_m", &c.standoff_m, "pre-grasp distance before the fruit surface, metres"},
      {"leaf_budget_voxels", &c.leaf_budget_voxels, "leaf voxels a corridor may pass through (0 = leaves block)"},
      {"arm_speed_m_s", &c.arm_speed_m_s, "arm speed for reported path times, m/s"},
      {"fusion.enabled", &c.fusion.enabled, "fuse each apple's fits over frames into one fruit with a stable id"},
      {"fusion.gate_chi2", &c.fusion.gate_chi2,
       "Mahalanobis distance^2 (3 dof) beyond which a view is down-weighted; 16.27 = 99.9 %"},
      {"fusion.distinct_radii", &c.fusion.distinct_radii,
       "centres at least this many (smaller) radii apart are different apples"},
      {"fusion.drop_after_misses", &c.fusion.drop_after_misses,
       "a fruit missed this often, and more often than seen, is dropped (0 = never)"},
      {"fusion.pose_sigma_m", &c.fusion.pose_sigma_m,
       "per-view error the fit sigmas do not hold (arm + hand-eye), metres"},
      {"hand_eye_file", &c.hand_eye_file, "hand-eye result YAML; empty = uncalibrated (targets in the camera frame)"},
      {"threads", &c.threads, "fruits fitted in parallel per frame"},
  };
}

std::string sectionOf(const std::string& key) {
  const size_t dot = key.find('.');
  return dot == std::string::npos ? "" : key.substr(0, dot);
}

std::string leafOf(const std::string& key) {
  const size_t dot = key.find('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

std::string typeName(const cv::FileNode& n) {
  if (n.isInt()) return "an integer";
  if (n.isReal()) return "a number";
  if (n.isString()) return "a string";
  if (n.isSeq()) return "a list";
  if (n.isMap()) return "a section";
  return "nothing";
}

// The shortest text that reads back as the same double; always with a '.' or an exponent,
// so that OpenCV reads a real, not an integer.
std::string number(double v) {
  char buf[64];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::string s = buf;
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

struct Reader {
  const std::string& path;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw Error(path + ": key '" + key + "': " + what);
  }
  void read(const cv::FileNode& n, const std::string& key, const Ref& ref) const {
    const std::string got = ", got " + typeName(n);
    if (auto* d = std::get_if<double*>(&ref)) {
      if (!n.isReal() && !n.isInt()) fail(key, "expected a number" + got);
      **d = static_cast<double>(n);
    } else if (auto* i = std::get_if<int*>(&ref)) {
      if (!n.isInt()) fail(key, "expected an integer" + got);
      **i = static_cast<int>(n);
    } else if (auto* b = std::get_if<bool*>(&ref)) {
      if (n.isInt() && (static_cast<int>(n) == 0 || static_cast<int>(n) == 1))
        **b = static_cast<int>(n) == 1;
      else if (n.isString() && (n.string() == "true" || n.string() == "false"))
        **b = n.string() == "true";
      else
        fail(key, "expected true or false" + got);
    } else if (auto* s = std::get_if<std::string*>(&ref)) {
      if (!n.isString()) fail(key, "expected a string" + got);
      **s = n.string();
    } else if (auto* v = std::get_if<std::vector<int>*>(&ref)) {
      if (!n.isSeq()) fail(key, "expected a list of integers" + got);
      (*v)->clear();
      for (const cv::FileNode& e : n) {
        if (!e.isInt()) fail(key, "expected a list of integers, got " + typeName(e) + " in it");
        (*v)->push_back(static_cast<int>(e));
      }
    }
  }
};

}  // namespace

PipelineConfig readPipelineConfig(const std::string& path) {
  cv::FileStorage fs = detail::openYamlForReading(path, "pipeline config");
  PipelineConfig c;
  std::vector<Field> fields = fieldsOf(c);
  auto find = [&](const std::string& key) -> const Field* {
    for (const Field& f : fields)
      if (f.key == key) return &f;
    return nullptr;
  };
  std::set<std::string> sections;
  for (const Field& f : fields)
    if (!sectionOf(f.key).empty()) sections.insert(sectionOf(f.key));
  // Flatten to key -> node, refusing unknown keys and misplaced sections.
  std::vector<std::pair<std::string, cv::FileNode>> given;
  const Reader reader{path};
  for (const cv::FileNode& top : fs.root()) {
    const std::string name = top.name();
    if (sections.count(name)) {
      if (!top.isMap()) reader.fail(name, "expected a section of keys, got " + typeName(top));
      for (const cv::FileNode& leaf : top) given.emplace_back(name + "." + leaf.name(), leaf);
    } else {
      given.emplace_back(name, top);
    }
  }
  bool noise_given = false;
  for (const auto& [key, node] : given) {
    if (!find(key)) reader.fail(key, "unknown key (`pomona config --dump` lists every key)");
    noise_given |= sectionOf(key) == "depth_noise";
  }
  // The sensor first: it sets the noise model, which explicit depth_noise keys then override.
  for (const auto& [key, node] : given)
    if (key == "sensor") {
      reader.read(node, key, find(key)->ref);
      if (c.sensor != "custom") {
        if (!findSensorPreset(c.sensor))
          reader.fail(key, "'" + c.sensor + "' is not one of " + sensorPresetNames() + ", custom");
        if (!noise_given) c.setSensor(c.sensor);
      }
    }
  bool sensor_given = false;
  for (const auto& [key, node] : given) {
    sensor_given |= key == "sensor";
    if (key != "sensor") reader.read(node, key, find(key)->ref);
  }
  if (noise_given && !sensor_given) c.sensor = "custom";
  std::string why;
  if (!c.IsValid(&why)) throw Error(path + ": " + why);
  return c;
}

std::string pipelineConfigYaml(const PipelineConfig& config) {
  PipelineConfig c = config;
  const PipelineConfig defaults;
  PipelineConfig d = defaults;
  const std::vector<Field> fields = fieldsOf(c), default_fields = fieldsOf(d);
  std::ostringstream out;
  out << "%YAML:1.0\n---\n"
         "# Pomona pipeline configuration (PipelineConfig, include/pomona/pipeline_config.hpp).\n"
         "# Units: metres, seconds, radians. Keys left out keep their defaults.\n";
  std::string section;
  for (size_t k = 0; k < fields.size(); ++k) {
    const Field& f = fields[k];
    const std::string s = sectionOf(f.key);
    if (s != section) {
      section = s;
      if (!s.empty()) out << s << ":\n";
    }
    const std::string indent = s.empty() ? "" : "   ";
    std::string value, def;
    auto show = [](const Ref& r) {
      if (auto* d = std::get_if<double*>(&r)) return number(**d);
      if (auto* i = std::get_if<int*>(&r)) return std::to_string(**i);
      if (auto* b = std::get_if<bool*>(&r)) return std::string(**b ? "true" : "false");
      if (auto* s = std::get_if<std::string*>(&r)) {
        for (char ch : **s)
          if (ch == '"' || ch == '\\' || ch == '\n' || ch == '\r')
            throw Error(
                "pipeline config: a string value holds a quote, backslash or line break, which YAML here cannot store");
        return "\"" + **s + "\"";
      }
      std::string l = "[";
      const auto& v = **std::get_if<std::vector<int>*>(&r);
      for (size_t i = 0; i < v.size(); ++i) l += (i ? ", " : " ") + std::to_string(v[i]);
      return l + (v.empty() ? "]" : " ]");
    };
    value = show(f.ref);
    def = show(default_fields[k].ref);
    out << indent << "# " << f.comment << " (default " << def << ")\n"
        << indent << leafOf(f.key) << ": " << value << "\n";
  }
  return out.str();
}

void writePipelineConfig(const std::string& path, const PipelineConfig& config) {
  std::string why;
  if (!config.IsValid(&why)) throw Error("pipeline config for " + path + ": " + why);
  const std::string text = pipelineConfigYaml(config);
  writeTextFileAtomically(path, text, "the pipeline config");
}

}  // namespace pomona::io
