#include "pomona/pipeline.hpp"

#include <chrono>
#include <cmath>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "pomona/cloud/noise_estimate.hpp"
#include "pomona/cloud/organized_cloud.hpp"
#include "pomona/detect/detector_config.hpp"
#include "pomona/error.hpp"
#include "pomona/fusion/fruit_tracker.hpp"
#include "pomona/geometry.hpp"
#include "pomona/harvest.hpp"
#include "pomona/io/calib_io.hpp"
#include "pomona/localize.hpp"
#include "pomona/pose.hpp"

namespace pomona {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Sizes agree, the intrinsics are usable and there is depth to lift from.
void checkFrame(const Frame& f) {
  std::string why;
  if (!f.intrinsics.IsValid(&why)) throw Error("frame.intrinsics: " + why);
  const int w = f.intrinsics.width, h = f.intrinsics.height;
  auto size = [](int a, int b) { return std::to_string(a) + "x" + std::to_string(b); };
  if (!f.cloud && f.depth.empty()) throw Error("frame: empty (neither an organized cloud nor a depth image)");
  if (f.cloud) {
    if (f.cloud->width != w || f.cloud->height != h)
      throw Error("frame.cloud: is " + size(f.cloud->width, f.cloud->height) + " but the intrinsics are " + size(w, h));
    if (f.cloud->xyz.size() != static_cast<size_t>(w) * h)
      throw Error("frame.cloud: holds " + std::to_string(f.cloud->xyz.size()) + " points for a " + size(w, h) +
                  " grid");
    if (!f.cloud->bgr.empty() && f.cloud->bgr.size() != f.cloud->xyz.size())
      throw Error("frame.cloud: holds " + std::to_string(f.cloud->bgr.size()) + " colours for " +
                  std::to_string(f.cloud->xyz.size()) + " points (none, or one per point)");
  }
  if (!f.depth.empty() &&
      (f.depth.width != w || f.depth.height != h || f.depth.raw.size() != static_cast<size_t>(w) * h))
    throw Error("frame.depth: is " + size(f.depth.width, f.depth.height) + " but the intrinsics are " + size(w, h));
  if (!f.color.empty() &&
      (f.color.width != w || f.color.height != h || f.color.bgr.size() != 3 * static_cast<size_t>(w) * h))
    throw Error("frame.color: is " + size(f.color.width, f.color.height) + " but the intrinsics are " + size(w, h));
  if (f.color.empty() && !f.cloud) throw Error("frame.color: empty (a depth frame needs its colour image)");
}

// localizeFruit per detection; with threads >= 2 on OpenCV's pool, one task per detection (fits
// differ in cost by 10x). Each fit is independent and seeded by the options, so the result does
// not depend on the thread count.
std::vector<Fruit> localizeParallel(const OrganizedCloud& cloud, const Intrinsics& K, std::vector<Detection2D> dets,
                                    const LocalizeOptions& o, int threads, BoxAlignment* alignment_out) {
  for (size_t i = 0; i < dets.size(); ++i)
    if (dets[i].id.empty()) dets[i].id = "d" + std::to_string(i);
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(dets.size())));
  if (n == 1) return localizeFruits(cloud, K, dets, o, alignment_out);
  // The checks localizeFruits makes, once, before any thread starts.
  localizeFruits(cloud, K, {}, o);
  auto pass = [&](const LocalizeOptions& lo, const std::vector<Fruit>* previous) {
    std::vector<Fruit> out(dets.size());
    std::vector<std::exception_ptr> errors(dets.size());
    cv::parallel_for_(
        cv::Range(0, static_cast<int>(dets.size())),
        [&](const cv::Range& r) {
          for (int i = r.start; i < r.end; ++i) {
            try {
              const std::optional<Sphere> hint =
                  previous ? depthSphere((*previous)[static_cast<size_t>(i)]) : std::nullopt;
              out[static_cast<size_t>(i)] =
                  localizeFruit(cloud, K, dets[static_cast<size_t>(i)], lo, nullptr, nullptr, hint ? &*hint : nullptr);
            } catch (...) {
              errors[static_cast<size_t>(i)] = std::current_exception();
            }
          }
        },
        static_cast<double>(dets.size()));
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
    return out;
  };
  return localizeAligned(cloud, K, dets, o, pass, alignment_out);
}

// The frame's own readings (before the frame's size prior, which each view would count again).
fusion::FruitObservation observationOf(const Fruit& f, const Pose& T_world_camera) {
  fusion::FruitObservation o;
  const bool prior = f.size_prior_sigma_m > 0 && f.measured_radius_m > 0;
  const Eigen::Vector3d measured =
      prior ? withFrontKept({*f.center_m, f.radius_m}, f.measured_radius_m).center : *f.center_m;
  o.center_m = T_world_camera * measured;
  const Eigen::Matrix3d R = T_world_camera.linear();
  const Eigen::Vector3d var = f.center_sigma_m.cwiseProduct(f.center_sigma_m).cwiseMax(1e-12);
  o.covariance_m2 = R * var.asDiagonal() * R.transpose();
  o.covariance_m2 = (o.covariance_m2 + o.covariance_m2.transpose()) / 2;
  o.radius_m = prior ? f.measured_radius_m : f.radius_m;
  o.radius_sigma_m = prior ? f.measured_radius_sigma_m : f.radius_sigma_m;
  return o;
}

// z along the approach; x from the world axis least aligned with it.
GripperTarget targetOf(const Fruit& world_fruit, int id, double standoff_m) {
  GripperTarget t;
  t.fruit_id = id;
  t.radius_m = world_fruit.radius_m;
  const Eigen::Vector3d z = world_fruit.approach_dir_m.value_or(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Index axis = 0;
  z.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d x = Eigen::Vector3d::Unit(axis).cross(z).normalized();
  t.T_world_target.linear() << x, z.cross(x), z;
  t.T_world_target.translation() = *world_fruit.center_m;
  t.T_world_pregrasp = t.T_world_target;
  t.T_world_pregrasp.translation() -= (world_fruit.radius_m + standoff_m) * z;
  t.clear = world_fruit.approach_clear.value_or(false);
  t.blocked_by = world_fruit.blocked_by;
  return t;
}

}  // namespace

Pipeline::Pipeline(const PipelineConfig& config) : config_(config) {
  std::string why;
  if (!config_.IsValid(&why)) throw Error("pipeline config: " + why);
  detector_ = detect::makeDetector(config_.detector, "detector.");
  tracker_ = std::make_unique<fusion::FruitTracker>(config_.fusion);
  map_ = std::make_unique<map::ObstacleMap>(config_.harvestOptions().map);
  if (!config_.hand_eye_file.empty()) {
    const io::HandEyeFile he = io::readHandEyeYaml(config_.hand_eye_file);
    hand_eye_ = HandEye{he.mode, he.T};
  }
}

Pipeline::~Pipeline() = default;
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;

void Pipeline::setHandEye(calib::HandEyeMode mode, const Pose& T) {
  checkPose(T, "hand-eye transform");
  hand_eye_ = HandEye{mode, T};
  reset();
}

bool Pipeline::markPicked(int fruit_id) { return tracker_->markPicked(fruit_id); }

void Pipeline::reset() {
  tracker_->clear();
  *map_ = map::ObstacleMap(config_.harvestOptions().map);
}

Pose Pipeline::cameraPose(const std::optional<Pose>& T_base_gripper) const {
  if (!hand_eye_) {
    if (T_base_gripper)
      throw Error("T_base_gripper: given, but the pipeline has no hand-eye calibration (set hand_eye_file)");
    return Pose::Identity();
  }
  const std::string name = config_.hand_eye_file.empty() ? "the hand-eye calibration" : config_.hand_eye_file;
  return cameraInBase(hand_eye_->mode, hand_eye_->T, T_base_gripper, name);
}

// What every stage needs of the frame besides the detections: its cloud (built from depth when
// the frame has none) and the depth noise measured in it.
struct Pipeline::Prepared {
  std::optional<OrganizedCloud> built;
  const OrganizedCloud* cloud = nullptr;
  DepthNoise noise;
  double ms = 0;
};

void Pipeline::prepare(const Frame& frame, Prepared& p) const {
  const Clock::time_point t0 = Clock::now();
  if (!frame.cloud) p.built = cloud::cloudFromDepth(frame.depth, frame.color, frame.intrinsics);
  p.cloud = frame.cloud ? &*frame.cloud : &*p.built;
  p.noise =
      config_.estimate_noise ? cloud::estimateDepthNoise(*p.cloud, config_.depth_noise).noise : config_.depth_noise;
  p.ms = msSince(t0);
}

Scene Pipeline::process(const Frame& frame, const std::optional<Pose>& T_base_gripper) {
  checkFrame(frame);
  const Pose T_world_camera = cameraPose(T_base_gripper);
  const Clock::time_point t0 = Clock::now();
  // With two threads or more the cloud and noise estimate are made while the detector runs.
  Prepared prep;
  std::exception_ptr prepare_error;
  std::thread preparing;
  if (config_.threads >= 2)
    preparing = std::thread([&] {
      try {
        prepare(frame, prep);
      } catch (...) {
        prepare_error = std::current_exception();
      }
    });
  std::vector<Detection2D> dets;
  try {
    // A cloud-only frame: its points' colours (black where it has none: nothing to detect).
    ColorImage color;
    if (frame.color.empty()) {
      color = cloud::colorFromCloud(*frame.cloud);
      color.bgr.resize(3 * static_cast<size_t>(color.width) * color.height, 0);
    }
    dets = detector_->detect(frame.color.empty() ? color : frame.color, frame.depth.empty() ? nullptr : &frame.depth,
                             &frame.intrinsics);
  } catch (...) {
    if (preparing.joinable()) preparing.join();
    throw;
  }
  const double detect_ms = msSince(t0);
  if (preparing.joinable())
    preparing.join();
  else
    prepare(frame, prep);
  if (prepare_error) std::rethrow_exception(prepare_error);
  for (size_t i = 0; i < dets.size(); ++i) dets[i].id = "a" + std::to_string(i);
  Scene s = run(frame, prep, dets, T_world_camera);
  s.times_ms.detect = detect_ms;
  s.times_ms.total = msSince(t0);
  return s;
}

Scene Pipeline::process(const Frame& frame, const std::vector<Detection2D>& dets,
                        const std::optional<Pose>& T_base_gripper) {
  checkFrame(frame);
  const Pose T_world_camera = cameraPose(T_base_gripper);
  const Clock::time_point t0 = Clock::now();
  Prepared prep;
  prepare(frame, prep);
  Scene s = run(frame, prep, dets, T_world_camera);
  s.times_ms.total = msSince(t0);
  return s;
}

Scene Pipeline::run(const Frame& frame, const Prepared& prep, const std::vector<Detection2D>& dets,
                    const Pose& T_world_camera) {
  Scene s;
  s.frame = frame_++;
  s.world_frame = hand_eye_ ? "base" : "camera";
  s.T_world_camera = T_world_camera;
  s.depth_noise = prep.noise;
  s.times_ms.prepare = prep.ms;
  Clock::time_point t = Clock::now();
  // Start from the last frame's alignment: the camera and detector did not change. (With
  // align_boxes off nothing is estimated, so it stays the identity.)
  LocalizeOptions lo = config_.localizeOptions(s.depth_noise);
  lo.box_alignment = box_alignment_;
  // A calibrated arm knows which way is up for this view: the base frame's +z (REP 103), which
  // a camera pitched on the arm does not see as its own -y (the spheroid's axis, opt-in).
  // The same up for the sphere's allowance for flattened fruit (SphereFitOptions::flattening_axis).
  if (hand_eye_) lo.shape.axis_camera = (T_world_camera.linear().transpose() * Eigen::Vector3d::UnitZ()).normalized();
  lo.fit.flattening_axis = lo.shape.axis_camera;
  s.fruits = localizeParallel(*prep.cloud, frame.intrinsics, dets, lo, config_.threads, &s.box_alignment);
  box_alignment_ = s.box_alignment;
  s.times_ms.localize = msSince(t);
  t = Clock::now();
  fuse(s, *prep.cloud, frame.intrinsics);
  s.times_ms.fusion = msSince(t);
  t = Clock::now();
  updateMap(s, *prep.cloud, frame.intrinsics);
  s.times_ms.map = msSince(t);
  t = Clock::now();
  plan(s);
  s.times_ms.plan = msSince(t);
  return s;
}

// This frame's fits into the world frame, fused with the fruits already known.
void Pipeline::fuse(Scene& s, const OrganizedCloud& cloud, const Intrinsics& K) {
  std::vector<fusion::FruitObservation> obs;
  std::vector<size_t> obs_fruit;
  for (size_t i = 0; i < s.fruits.size(); ++i) {
    Fruit& f = s.fruits[i];
    if (!f.center_m) continue;
    if (hand_eye_) f.center_base_m = s.T_world_camera * *f.center_m;
    obs.push_back(observationOf(f, s.T_world_camera));
    obs_fruit.push_back(i);
  }
  const std::vector<int> ids = tracker_->update(obs, s.frame);
  s.fruit_ids.assign(s.fruits.size(), -1);
  for (size_t k = 0; k < ids.size(); ++k) s.fruit_ids[obs_fruit[k]] = ids[k];
  // Known fruits this frame should have seen: in front of the camera, the centre inside the
  // image, and over at least half of the sampled pixels of its disc (the centre and eight around it at half its radius)
  // with valid depth, nothing in front of its surface there: a fruit hidden behind another apple or a leaf takes no
  // miss. (The centre pixel alone kept phantom fits whose centre lies behind a real apple they overlap.)
  const Pose T_camera_world = s.T_world_camera.inverse();
  const Eigen::Vector3d axis_z = T_camera_world.linear().row(2).transpose();
  const double sp = config_.fusion.pose_sigma_m;
  std::vector<int> missed;
  for (const fusion::TrackedFruit& k : tracker_->fruits()) {
    if (k.last_frame == s.frame) continue;
    const Eigen::Vector3d c = T_camera_world * k.center_m;
    if (c.z() <= k.radius_m) continue;
    const Eigen::Vector2d px = K.project(c);
    if (!(px.x() >= -0.5 && px.y() >= -0.5 && px.x() < K.width - 0.5 && px.y() < K.height - 0.5)) continue;
    const double r_px = K.fx * k.radius_m / c.z();
    const double sz2 = std::max(0.0, axis_z.dot(k.covariance_m2 * axis_z));
    int valid = 0, occluded = 0;
    for (int j = -1; j < 8; ++j) {
      const Eigen::Vector2d q =
          j < 0 ? px : px + 0.5 * r_px * Eigen::Vector2d(std::cos(j * M_PI / 4), std::sin(j * M_PI / 4));
      const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
      if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
      const size_t i = cloud.index(u, v);
      if (!cloud.valid(i)) continue;
      // Depth of the sphere's near surface along this pixel's ray (the centre's near side where
      // the ray misses it).
      const Eigen::Vector3d d = K.ray(q).normalized();
      const double b = d.dot(c), disc = b * b - (c.squaredNorm() - k.radius_m * k.radius_m);
      const double near_z = disc > 0 ? (b - std::sqrt(disc)) * d.z() : c.z() - k.radius_m;
      // Occluded: a surface in front of it by more than 3 sigma of the depth noise, the fruit's
      // own position and the pose error together.
      const double sd = s.depth_noise.sigma(near_z);
      ++valid;
      occluded += cloud.xyz[i].z() < near_z - 3 * std::sqrt(sd * sd + sp * sp + sz2);
    }
    if (valid > 0 && 2 * occluded <= valid) missed.push_back(k.id);
  }
  tracker_->miss(missed);
}

// This frame's points into the world map, every known fruit in front of the camera carved out.
void Pipeline::updateMap(const Scene& s, const OrganizedCloud& cloud, const Intrinsics& K) {
  const Pose T_camera_world = s.T_world_camera.inverse();
  std::vector<Sphere> carve;
  for (const fusion::TrackedFruit& k : tracker_->fruits()) {
    const Eigen::Vector3d c = T_camera_world * k.center_m;
    if (c.z() > 0) carve.push_back({c, k.radius_m});
  }
  map_->insert(cloud, K, s.T_world_camera, carve);
}

// Clusters, corridors and order over the known fruits, from the camera's side; then what the
// plan says of each of this frame's fruits.
void Pipeline::plan(Scene& s) const {
  const std::vector<fusion::TrackedFruit>& known = tracker_->fruits();
  std::vector<Fruit> world;
  for (const fusion::TrackedFruit& k : known) {
    Fruit w;
    w.id = "f" + std::to_string(k.id);
    w.status = FruitStatus::ok;
    w.center_m = k.center_m;
    w.radius_m = k.radius_m;
    world.push_back(w);
  }
  HarvestOptions ho = config_.harvestOptions(s.depth_noise);
  ho.plan.start_m = s.T_world_camera.translation();
  const HarvestPlan hp = planOnMap(world, *map_, s.T_world_camera.translation(), ho);
  for (size_t i = 0; i < world.size(); ++i)
    s.known.push_back({known[i].id, known[i].center_m, known[i].centerSigma(), known[i].radius_m,
                       known[i].radius_sigma_m, known[i].n_views, known[i].last_frame == s.frame, world[i].cluster,
                       world[i].pick_rank});
  s.clusters.resize(hp.clusters.size());
  for (size_t c = 0; c < hp.clusters.size(); ++c)
    for (const std::string& name : hp.clusters[c]) s.clusters[c].push_back(std::stoi(name.substr(1)));
  for (int i : hp.plan.order)
    s.targets.push_back(targetOf(world[static_cast<size_t>(i)], known[static_cast<size_t>(i)].id, config_.standoff_m));
  s.skipped = hp.plan.skipped;
  s.path_length_m = hp.plan.path_length_m;
  s.plan_method = hp.plan.method;
  const Eigen::Matrix3d R_camera_world = s.T_world_camera.linear().transpose();
  for (size_t i = 0; i < s.fruits.size(); ++i) {
    if (s.fruit_ids[i] < 0) continue;
    for (size_t k = 0; k < world.size(); ++k) {
      if (known[k].id != s.fruit_ids[i]) continue;
      Fruit& f = s.fruits[i];
      f.cluster = world[k].cluster;
      f.pick_rank = world[k].pick_rank;
      f.approach_clear = world[k].approach_clear;
      f.approach_cost = world[k].approach_cost;
      f.blocked_by = world[k].blocked_by;
      if (world[k].approach_dir_m) {
        f.approach_dir_m = R_camera_world * *world[k].approach_dir_m;
        if (hand_eye_) f.approach_dir_base = *world[k].approach_dir_m;
      }
    }
  }
}

}  // namespace pomona
