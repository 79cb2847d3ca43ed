// Python bindings: `import pomona` (built into build/python). The controller's API from
// Python: PipelineConfig, Pipeline.process on numpy arrays, results as plain Python objects
// (dicts, lists, floats; poses as 4x4 numpy arrays). Images are copied once into the
// library's own image types (which own their pixels); nothing else is copied twice.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/error.hpp"
#include "pomona/io/arm_io.hpp"
#include "pomona/io/frame_input.hpp"
#include "pomona/io/pipeline_config_yaml.hpp"
#include "pomona/pipeline.hpp"
#include "pomona/pose.hpp"

namespace py = pybind11;
using namespace pomona;

namespace {

using U8 = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

py::array_t<double> poseArray(const Pose& T) {
  py::array_t<double> a({4, 4});
  auto m = a.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = T.matrix()(r, c);
  return a;
}

py::object vec(const std::optional<Eigen::Vector3d>& v) {
  if (!v) return py::none();
  return py::make_tuple(v->x(), v->y(), v->z());
}

// A 4x4 matrix, or 7 numbers tx ty tz qx qy qz qw, as a pose; field names it in errors.
Pose poseFrom(const py::object& o, const std::string& field) {
  const py::array_t<double, py::array::c_style | py::array::forcecast> a = py::array_t<double>::ensure(o);
  if (!a) throw Error(field + ": expected a 4x4 matrix or 7 numbers tx ty tz qx qy qz qw");
  if (a.ndim() == 2 && a.shape(0) == 4 && a.shape(1) == 4) {
    Pose T;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = a.at(r, c);
    checkPose(T, field);
    return T;
  }
  if (a.ndim() == 1 && a.shape(0) == 7)
    return poseFromXyzQuaternion(std::vector<double>(a.data(), a.data() + 7), field);
  throw Error(field + ": expected a 4x4 matrix or 7 numbers tx ty tz qx qy qz qw");
}

Intrinsics intrinsicsFrom(const py::object& K_obj, int width, int height) {
  Intrinsics K;
  K.width = width, K.height = height;
  if (py::isinstance<py::dict>(K_obj)) {
    const py::dict d = K_obj.cast<py::dict>();
    for (const char* key : {"fx", "fy", "cx", "cy"})
      if (!d.contains(key)) throw Error(std::string("K: the dict needs fx, fy, cx, cy (missing ") + key + ")");
    K.fx = d["fx"].cast<double>(), K.fy = d["fy"].cast<double>(), K.cx = d["cx"].cast<double>(),
    K.cy = d["cy"].cast<double>();
    if (d.contains("distortion")) {
      const auto dist = d["distortion"].cast<std::vector<double>>();
      if (dist.size() != 5) throw Error("K: distortion must be 5 numbers k1 k2 p1 p2 k3");
      std::copy(dist.begin(), dist.end(), K.distortion.begin());
    }
  } else {
    const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(K_obj);
    if (!a || a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
      throw Error("K: expected a 3x3 camera matrix or a dict");
    K.fx = a.at(0, 0), K.fy = a.at(1, 1), K.cx = a.at(0, 2), K.cy = a.at(1, 2);
  }
  std::string why;
  if (!K.IsValid(&why)) throw Error("K: " + why);
  return K;
}

// color: HxWx3 uint8 BGR; depth: HxW uint16 (times depth_scale metres) or float (metres, 0 or NaN = none).
Frame frameFrom(const U8& color, const py::array& depth, const py::object& K, double depth_scale) {
  if (color.ndim() != 3 || color.shape(2) != 3) throw Error("color: expected an HxWx3 uint8 BGR array");
  const int h = static_cast<int>(color.shape(0)), w = static_cast<int>(color.shape(1));
  Frame f;
  f.source = "numpy";
  f.color.width = w, f.color.height = h;
  f.color.bgr.assign(color.data(), color.data() + color.size());
  if (depth.ndim() != 2 || depth.shape(0) != h || depth.shape(1) != w)
    throw Error("depth: expected an HxW array of the colour image's size (" + std::to_string(w) + "x" +
                std::to_string(h) + ")");
  if (!(std::isfinite(depth_scale) && depth_scale > 0)) throw Error("depth_scale: must be > 0 metres per unit");
  f.depth.width = w, f.depth.height = h, f.depth.scale_m = depth_scale;
  if (py::isinstance<py::array_t<std::uint16_t>>(depth)) {
    const auto d = py::array_t<std::uint16_t, py::array::c_style | py::array::forcecast>::ensure(depth);
    f.depth.raw.assign(d.data(), d.data() + d.size());
  } else {
    const auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(depth);
    if (!d) throw Error("depth: expected uint16 or float values");
    f.depth.raw.resize(static_cast<size_t>(d.size()));
    for (py::ssize_t i = 0; i < d.size(); ++i) {
      const double m = d.data()[i];
      const double raw = std::isfinite(m) && m > 0 ? std::round(m / depth_scale) : 0;
      f.depth.raw[static_cast<size_t>(i)] = static_cast<std::uint16_t>(std::min(raw, 65535.0));
    }
  }
  f.intrinsics = intrinsicsFrom(K, w, h);
  return f;
}

py::dict fruitDict(const Fruit& f, int fused_id) {
  py::dict d;
  d["id"] = f.id;
  d["status"] = toString(f.status);
  d["fruit_id"] = fused_id;
  d["box_xyxy_px"] =
      py::make_tuple(f.detection.box_px.x0, f.detection.box_px.y0, f.detection.box_px.x1, f.detection.box_px.y1);
  d["score"] = f.detection.score;
  d["center_m"] = vec(f.center_m);
  d["center_base_m"] = vec(f.center_base_m);
  d["radius_m"] = f.radius_m;
  d["center_sigma_m"] = py::make_tuple(f.center_sigma_m.x(), f.center_sigma_m.y(), f.center_sigma_m.z());
  d["radius_sigma_m"] = f.radius_sigma_m;
  d["depth_radius_m"] = f.depth_radius_m;  // the depth fit's own radius; the box's reading (0: none)
  d["box_radius_m"] = f.box_radius_m;
  d["box_radius_sigma_m"] = f.box_radius_sigma_m;
  d["measured_radius_m"] = f.measured_radius_m;  // before the frame's size prior; its mean and sigma (0: none)
  d["measured_radius_sigma_m"] = f.measured_radius_sigma_m;
  d["size_prior_m"] = f.size_prior_m;
  d["size_prior_sigma_m"] = f.size_prior_sigma_m;
  d["polar_ratio"] = f.polar_ratio;
  d["polar_ratio_sigma"] = f.polar_ratio_sigma;
  d["visible_fraction"] = f.visible_fraction;
  d["cluster"] = f.cluster;
  d["pick_rank"] = f.pick_rank;
  d["approach_clear"] = f.approach_clear ? py::cast(*f.approach_clear) : py::none();
  d["blocked_by"] = f.blocked_by;
  return d;
}

py::dict sceneDict(const Scene& s) {
  py::dict d;
  d["frame"] = s.frame;
  d["world_frame"] = s.world_frame;
  d["T_world_camera"] = poseArray(s.T_world_camera);
  py::dict align;  // how the boxes were moved onto the depth image (box_alignment.hpp)
  align["offset_px"] = py::make_tuple(s.box_alignment.offset_px.x(), s.box_alignment.offset_px.y());
  align["width_ratio"] = s.box_alignment.width_ratio;
  align["height_ratio"] = s.box_alignment.height_ratio;
  align["n_fits"] = s.box_alignment.n_fits;
  d["box_alignment"] = align;
  py::list fruits, known, targets, clusters, skipped;
  for (size_t i = 0; i < s.fruits.size(); ++i) fruits.append(fruitDict(s.fruits[i], s.fruit_ids[i]));
  for (const KnownFruit& k : s.known) {
    py::dict kd;
    kd["id"] = k.id;
    kd["center_m"] = vec(k.center_m);
    kd["center_sigma_m"] = vec(k.center_sigma_m);
    kd["radius_m"] = k.radius_m;
    kd["radius_sigma_m"] = k.radius_sigma_m;
    kd["n_views"] = k.n_views;
    kd["seen_now"] = k.seen_now;
    kd["cluster"] = k.cluster;
    kd["pick_rank"] = k.pick_rank;
    known.append(kd);
  }
  for (const GripperTarget& t : s.targets) {
    py::dict td;
    td["fruit_id"] = t.fruit_id;
    td["position_m"] = vec(Eigen::Vector3d(t.T_world_target.translation()));
    td["approach_dir"] = vec(Eigen::Vector3d(t.T_world_target.linear().col(2)));
    td["T_world_target"] = poseArray(t.T_world_target);
    td["T_world_pregrasp"] = poseArray(t.T_world_pregrasp);
    td["radius_m"] = t.radius_m;
    td["clear"] = t.clear;
    td["blocked_by"] = t.blocked_by;
    targets.append(td);
  }
  for (const auto& c : s.clusters) clusters.append(py::cast(c));
  for (const auto& k : s.skipped) skipped.append(py::make_tuple(k.id, k.reason));
  d["fruits"] = fruits;
  d["known"] = known;
  d["targets"] = targets;
  d["clusters"] = clusters;
  d["skipped"] = skipped;
  py::dict t;
  t["detect"] = s.times_ms.detect, t["localize"] = s.times_ms.localize, t["fusion"] = s.times_ms.fusion;
  t["map"] = s.times_ms.map, t["plan"] = s.times_ms.plan, t["total"] = s.times_ms.total;
  d["times_ms"] = t;
  return d;
}

std::optional<Pose> optionalPose(const py::object& o) {
  if (o.is_none()) return std::nullopt;
  return poseFrom(o, "pose (T_base_gripper)");
}

std::vector<Detection2D> detectionsFrom(const py::object& o) {
  std::vector<Detection2D> out;
  for (const py::handle& h : o) {
    const auto v = h.cast<std::vector<double>>();
    if (v.size() != 4 && v.size() != 5) throw Error("detections: each is x0, y0, x1, y1[, score] in pixels");
    Detection2D d;
    d.box_px = {v[0], v[1], v[2], v[3]};
    if (v.size() == 5) d.score = v[4];
    out.push_back(d);
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(pomona, m) {
  m.doc() = "Pomona: apple perception for harvesting robots (metres, radians; poses T_target_source)";
  py::register_exception<Error>(m, "Error", PyExc_ValueError);

  py::class_<PipelineConfig>(m, "PipelineConfig", "The one configuration of a Pipeline (see `pomona config --dump`)")
      .def(py::init<>())
      .def_static("load", &io::readPipelineConfig, py::arg("path"))
      .def(
          "save", [](const PipelineConfig& c, const std::string& p) { io::writePipelineConfig(p, c); }, py::arg("path"))
      .def("dump", &io::pipelineConfigYaml)
      .def("is_valid",
           [](const PipelineConfig& c) {
             std::string why;
             const bool ok = c.IsValid(&why);
             return py::make_tuple(ok, why);
           })
      .def_property(
          "sensor", [](const PipelineConfig& c) { return c.sensor; }, &PipelineConfig::setSensor,
          "depth sensor preset; setting it sets the depth noise model")
      .def_property(
          "depth_noise",
          [](const PipelineConfig& c) {
            return py::make_tuple(c.depth_noise.sigma0_m, c.depth_noise.per_m, c.depth_noise.per_m2);
          },
          [](PipelineConfig& c, const std::tuple<double, double, double>& n) {
            c.depth_noise = {std::get<0>(n), std::get<1>(n), std::get<2>(n)};
            c.sensor = "custom";
          },
          "(sigma0_m, per_m, per_m2): sigma(z) = sigma0_m + per_m z + per_m2 z^2")
      .def_readwrite("estimate_noise", &PipelineConfig::estimate_noise)
      .def_readwrite("align_boxes", &PipelineConfig::align_boxes)
      .def_readwrite("real_frame_defences", &PipelineConfig::real_frame_defences)
      .def_readwrite("box_radius", &PipelineConfig::box_radius)
      .def_readwrite("size_prior", &PipelineConfig::size_prior)
      .def_readwrite("fruit_flattening_rms", &PipelineConfig::fruit_flattening_rms)
      .def_readwrite("fruit_spheroid", &PipelineConfig::fruit_spheroid)
      .def_property(
          "radius_min_m", [](const PipelineConfig& c) { return c.radius.min_m; },
          [](PipelineConfig& c, double v) { c.radius.min_m = v; })
      .def_property(
          "radius_max_m", [](const PipelineConfig& c) { return c.radius.max_m; },
          [](PipelineConfig& c, double v) { c.radius.max_m = v; })
      .def_property(
          "detector", [](const PipelineConfig& c) { return c.detector.kind; },
          [](PipelineConfig& c, const std::string& v) { c.detector.kind = v; }, "builtin, colour or onnx")
      .def_property(
          "model", [](const PipelineConfig& c) { return c.detector.model; },
          [](PipelineConfig& c, const std::string& v) { c.detector.model = v; })
      .def_property(
          "score", [](const PipelineConfig& c) { return c.detector.score; },
          [](PipelineConfig& c, double v) { c.detector.score = v; })
      .def_readwrite("map_resolution_m", &PipelineConfig::map_resolution_m)
      .def_readwrite("gripper_radius_m", &PipelineConfig::gripper_radius_m)
      .def_readwrite("standoff_m", &PipelineConfig::standoff_m)
      .def_readwrite("hand_eye_file", &PipelineConfig::hand_eye_file)
      .def_readwrite("threads", &PipelineConfig::threads)
      .def_property(
          "fusion", [](const PipelineConfig& c) { return c.fusion.enabled; },
          [](PipelineConfig& c, bool v) { c.fusion.enabled = v; }, "fuse fruits over frames");

  py::class_<Pipeline>(m, "Pipeline", "Frames in, fruits and gripper targets out (one instance per thread)")
      .def(py::init<const PipelineConfig&>(), py::arg("config") = PipelineConfig{})
      .def(
          "process",
          [](Pipeline& p, const U8& color, const py::array& depth, const py::object& K, const py::object& pose,
             double depth_scale, const py::object& detections) {
            const Frame f = frameFrom(color, depth, K, depth_scale);
            const std::optional<Pose> T = optionalPose(pose);
            Scene s;
            if (detections.is_none()) {
              py::gil_scoped_release release;
              s = p.process(f, T);
            } else {
              const auto dets = detectionsFrom(detections);
              py::gil_scoped_release release;
              s = p.process(f, dets, T);
            }
            return sceneDict(s);
          },
          py::arg("color"), py::arg("depth"), py::arg("K"), py::arg("pose") = py::none(),
          py::arg("depth_scale") = 0.001, py::arg("detections") = py::none(),
          "color HxWx3 uint8 BGR, depth HxW uint16 (x depth_scale m) or float metres, K 3x3 or dict; pose "
          "T_base_gripper (4x4 or tx ty tz qx qy qz qw) for an eye-in-hand camera")
      .def(
          "process_path",
          [](Pipeline& p, const std::string& path, const py::object& pose) {
            const Frame f = io::readFrameInput(path);
            const std::optional<Pose> T = optionalPose(pose);
            Scene s;
            {
              py::gil_scoped_release release;
              s = p.process(f, T);
            }
            return sceneDict(s);
          },
          py::arg("path"), py::arg("pose") = py::none(), "a frame directory or organized PCD")
      .def("mark_picked", &Pipeline::markPicked, py::arg("fruit_id"))
      .def("reset", &Pipeline::reset)
      .def_property_readonly("calibrated", &Pipeline::calibrated)
      .def(
          "set_hand_eye",
          [](Pipeline& p, const std::string& mode, const py::object& T) {
            p.setHandEye(calib::parseHandEyeMode(mode), poseFrom(T, "hand-eye transform"));
          },
          py::arg("mode"), py::arg("T"), "eye-in-hand: T_gripper_camera; eye-to-hand: T_base_camera");

  py::class_<plan::CartesianArm>(m, "CartesianArm", "Per-axis steps = k * position + offset (calib/arm_axes_*.yaml)")
      .def_static("load", &io::readCartesianArmYaml, py::arg("path"))
      .def(
          "to_steps",
          [](const plan::CartesianArm& a, const std::vector<double>& p) {
            if (p.size() != 3) throw Error("to_steps: expected x, y, z in metres");
            return a.toSteps({p[0], p[1], p[2]});
          },
          py::arg("position_m"));

  m.def(
      "read_frame",
      [](const std::string& path) {
        const Frame f = io::readFrameInput(path);
        py::dict d;
        py::array_t<std::uint8_t> color({f.color.height, f.color.width, 3});
        std::copy(f.color.bgr.begin(), f.color.bgr.end(), color.mutable_data());
        d["color"] = color;
        const DepthImage depth = f.depth.empty() ? cloud::depthFromCloud(*f.cloud) : f.depth;
        py::array_t<std::uint16_t> dep({depth.height, depth.width});
        std::copy(depth.raw.begin(), depth.raw.end(), dep.mutable_data());
        d["depth"] = dep;
        d["depth_scale"] = depth.scale_m;
        const Intrinsics& K = f.intrinsics;
        d["K"] = py::dict(py::arg("fx") = K.fx, py::arg("fy") = K.fy, py::arg("cx") = K.cx, py::arg("cy") = K.cy,
                          py::arg("distortion") = std::vector<double>(K.distortion.begin(), K.distortion.end()));
        return d;
      },
      py::arg("path"), "a frame directory or organized PCD as {color, depth, depth_scale, K}");
  m.def(
      "pose_from_xyz_quaternion",
      [](const std::vector<double>& v) { return poseArray(poseFromXyzQuaternion(v, "pose")); }, py::arg("values"),
      "tx ty tz qx qy qz qw (metres; quaternion x y z w) as a 4x4 matrix");
}
