#pragma once
// The robot controller's one object: a Pipeline built from one PipelineConfig turns each
// RGB-D frame (or organized cloud) into a Scene, accumulating over frames the fruits (fused:
// one apple seen from several poses is one fruit with a stable id) and the obstacle map.
//
//   frame -> detect -> lift + fit (localize.hpp) -> to the world frame -> fuse
//         -> map update -> clusters + corridors + pick order (harvest.hpp) -> gripper targets
//
// The world frame is the arm base when a hand-eye result is configured (eye-in-hand: pass the
// gripper pose at capture, T_base_gripper; eye-to-hand: none), else the camera frame (frames
// are then fused as if the camera stood still).
// One instance per thread is safe; instances share no state.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pomona/calib/hand_eye.hpp"
#include "pomona/map/obstacle_map.hpp"
#include "pomona/pipeline_config.hpp"
#include "pomona/plan/pick_planner.hpp"
#include "pomona/types.hpp"

namespace pomona {

namespace detect {
class Detector;
}
namespace fusion {
class FruitTracker;
}

// A pick target for the arm, in the world frame. z axis = the approach (travel) direction of
// the chosen corridor; x is perpendicular to it (roll about z is free for a round fruit).
struct GripperTarget {
  int fruit_id = -1;
  Pose T_world_target = Pose::Identity();    // at the fruit centre
  Pose T_world_pregrasp = Pose::Identity();  // radius + standoff_m back along z
  double radius_m = 0;
  bool clear = true;       // the corridor is clear at pick time
  std::string blocked_by;  // "none", "leaves", "branch", "fruit"
};

// A fruit fused over frames, world frame.
struct KnownFruit {
  int id = -1;
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_sigma_m = Eigen::Vector3d::Zero();
  double radius_m = 0, radius_sigma_m = 0;
  int n_views = 0;
  bool seen_now = false;  // located in this frame
  int cluster = -1;       // -1 = noise
  int pick_rank = -1;     // -1 = not planned (skipped, or fusion off and not in this frame)
};

// Milliseconds, wall clock. prepare (the cloud from depth and the frame's noise estimate) runs
// while the detector does when the config has two threads or more; total is the whole call.
struct StageTimes {
  double detect = 0, prepare = 0, localize = 0, fusion = 0, map = 0, plan = 0, total = 0;
};

struct Scene {
  int frame = 0;                       // 0, 1, 2, ... per process() call
  std::string world_frame = "camera";  // "base" when calibrated
  Pose T_world_camera = Pose::Identity();
  DepthNoise depth_noise;                  // the model used for this frame
  BoxAlignment box_alignment;              // how the boxes were moved onto the depth (identity: as detected)
  std::vector<Fruit> fruits;               // this frame's detections, camera frame (+ base)
  std::vector<int> fruit_ids;              // per fruit: its fused fruit id (-1 = not located)
  std::vector<KnownFruit> known;           // every fruit not yet picked
  std::vector<std::vector<int>> clusters;  // known fruit ids per picking cluster
  std::vector<GripperTarget> targets;      // pick order, first to last
  std::vector<plan::Skipped> skipped;      // known fruits not planned, with why (id as "f<id>")
  double path_length_m = 0;
  std::string plan_method;
  StageTimes times_ms;
};

class Pipeline {
 public:
  // Throws pomona::Error when the config is invalid (naming the key), when its hand-eye file
  // cannot be read, or when the detector cannot be built.
  explicit Pipeline(const PipelineConfig& config);
  ~Pipeline();
  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;

  // Detects with the configured detector, then as below.
  Scene process(const Frame& frame, const std::optional<Pose>& T_base_gripper = std::nullopt);
  // With detections from elsewhere (boxes in the frame's pixels).
  Scene process(const Frame& frame, const std::vector<Detection2D>& detections,
                const std::optional<Pose>& T_base_gripper = std::nullopt);

  // The camera-to-arm calibration, instead of (or replacing) the config's hand_eye_file:
  // T_gripper_camera (eye-in-hand) or T_base_camera (eye-to-hand). Clears fruits and map.
  void setHandEye(calib::HandEyeMode mode, const Pose& T);
  bool calibrated() const { return hand_eye_.has_value(); }
  // Removes a picked fruit (its id in Scene::known); false when unknown.
  bool markPicked(int fruit_id);
  // Forgets every fruit and the map (a new tree).
  void reset();

  const PipelineConfig& config() const { return config_; }
  const map::ObstacleMap& map() const { return *map_; }

 private:
  struct HandEye {
    calib::HandEyeMode mode;
    Pose T;
  };
  struct Prepared;
  Pose cameraPose(const std::optional<Pose>& T_base_gripper) const;
  void prepare(const Frame& frame, Prepared& out) const;
  Scene run(const Frame& frame, const Prepared& prepared, const std::vector<Detection2D>& detections,
            const Pose& T_world_camera);
  void fuse(Scene& scene, const OrganizedCloud& cloud, const Intrinsics& K);
  void updateMap(const Scene& scene, const OrganizedCloud& cloud, const Intrinsics& K);
  void plan(Scene& scene) const;

  PipelineConfig config_;
  std::unique_ptr<detect::Detector> detector_;
  std::unique_ptr<fusion::FruitTracker> tracker_;
  std::unique_ptr<map::ObstacleMap> map_;
  std::optional<HandEye> hand_eye_;
  int frame_ = 0;
  BoxAlignment box_alignment_;  // the last frame's estimate, the next frame's start
};

}  // namespace pomona
