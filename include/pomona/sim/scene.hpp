#pragma once
// Synthetic orchard scenes with ground truth: apples (spheres), leaves (oriented ellipses),
// a trunk and branches (cylinders) and a far background, in the camera frame.
#include <cstdint>
#include <string>
#include <vector>

#include "pomona/sim/camera_model.hpp"
#include "pomona/types.hpp"

namespace pomona::sim {

enum class Variety { red, green, bicolour };
enum class Background { sky_ground, hedge, none };  // none = no depth and dark colour

struct SimApple {
  std::string id;
  Eigen::Vector3d center_m;
  double radius_m = 0.04;                            // equatorial radius (what a caliper's largest diameter gives)
  double polar_ratio = 1.0;                          // polar / equatorial radius: < 1 is an oblate fruit
  Eigen::Vector3d axis = -Eigen::Vector3d::UnitY();  // stem-calyx axis (unit; y down, so stem up)
  Variety variety = Variety::red;
  Eigen::Vector3d blush_dir = Eigen::Vector3d::UnitX();  // bicolour: red side faces this way
};

struct SimLeaf {
  Eigen::Vector3d center_m, axis_u, axis_v;  // unit in-plane axes
  double semi_u_m = 0.04, semi_v_m = 0.02;
  Eigen::Vector3d bgr = {50, 130, 60};
};

struct SimCylinder {
  std::string kind;  // "trunk", "branch", "wire" or "post": all rigid (a gripper must not pass)
  Eigen::Vector3d p0_m, p1_m;
  double radius_m = 0.02;
  bool green = false;  // moss-covered wood or green-coated wire: leaf-coloured, still rigid
};

// What real RGB-D frames of apples show and a clean simulator does not (issue 12, measured on
// Azure Kinect frames of Fuji apples); each is off by default, realWorldArtefacts() turns all on.
struct Artefacts {
  // Scene
  int canopy_leaves_per_apple = 0;  // leaves pressed against the fruit's rim, at its depth
  double max_flattening = 0;        // apples oblate: polar_ratio drawn from [1 - this, 1]
  // Colour vs depth and the boxes drawn on colour
  Eigen::Vector2d colour_shift_px = Eigen::Vector2d::Zero();  // colour content moved by this vs depth
  double colour_scale = 1.0;              // colour magnified by this about the image centre vs depth
  double box_grow_x = 0, box_grow_y = 0;  // annotated boxes wider / taller than the fruit (total share)
  double box_jitter_px = 0;               // 1-sigma jitter of each box edge
  // Depth
  int silhouette_invalid_px = 0;    // band of no depth either side of a depth edge
  int silhouette_mixed_px = 0;      // then this many px of foreground mixed with background
  double correlated_fraction = -1;  // replaces the camera's share of smooth noise (>= 0)
  int correlation_px = 8;           // grid cell of the smooth noise
  double sunlit_dropout = 0;        // chance that fruit skin facing the light has no depth
  double dropout_prob = -1;         // replaces the camera's random dropout (>= 0)
  bool any() const;
  bool IsValid(std::string* why) const;
};
// Every artefact at the size measured on real frames.
Artefacts realWorldArtefacts();
// One artefact alone (names: canopy, misregistration, loose_boxes, silhouette_bands,
// correlated_noise, sunlit_dropouts, oblate, sparse_depth) or "all"; "none" = no artefact.
Artefacts artefactsByName(const std::string& name);
std::vector<std::string> artefactNames();
// Several names together (each as artefactsByName); throws on an unknown name.
Artefacts artefactsByNames(const std::vector<std::string>& names);

struct Scene {
  std::vector<SimApple> apples;
  std::vector<SimLeaf> leaves;
  std::vector<SimCylinder> branches;
  Background background = Background::sky_ground;
  double ground_y_m = 1.2;  // ground plane y = ground_y_m (camera frame, y down)
  double hedge_z_m = 3.5;   // hedge background plane z = hedge_z_m
  Eigen::Vector3d light_dir = Eigen::Vector3d(-0.3, -0.8, -0.5).normalized();  // towards the light
  std::uint64_t seed = 1;
  Artefacts artefacts;  // applied by render() (the scene-level ones are already in the geometry)
};

struct SceneOptions {
  std::uint64_t seed = 1;
  int n_apples = 12;            // 1..200
  double min_distance_m = 0.5;  // apple centre depth range
  double max_distance_m = 1.2;
  double max_occlusion = 0.5;     // leaf cover per apple drawn from [0, max_occlusion], 0..0.9
  double leaves_per_apple = 3.0;  // extra leaves scattered over the canopy
  double min_radius_m = 0.030, max_radius_m = 0.045;
  int n_branches = 5;
  // Issue 13: what a colour classifier gets wrong. Trellis wires (horizontal, 1.5 mm radius, at
  // canopy depth) and posts (vertical, 4 cm), and a share of branches painted moss green
  // (and of wires coated green). Drawn from their own random stream, so scenes without them
  // are unchanged.
  int n_wires = 0, n_posts = 0;
  double green_wood_fraction = 0;
  Background background = Background::sky_ground;
  Artefacts artefacts;
  bool IsValid(std::string* why) const;
};

// Deterministic: the same options and camera give the same scene.
Scene generateScene(const SceneOptions& options, const CameraModel& camera);

Background parseBackground(const std::string& name);  // "sky", "hedge", "none"
std::string toString(Background b);
std::string toString(Variety v);

}  // namespace pomona::sim
