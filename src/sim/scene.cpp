#include "pomona/sim/scene.hpp"

#include <algorithm>
#include <cmath>

#include "pomona/error.hpp"
#include "util/rng.hpp"

namespace pomona::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

// Area of intersection of two circles (radii r1, r2, centre distance d) over pi*r1^2.
double coveredFraction(double r1, double r2, double d) {
  if (d >= r1 + r2) return 0.0;
  if (d <= std::abs(r1 - r2)) return r2 >= r1 ? 1.0 : (r2 * r2) / (r1 * r1);
  const double a1 = std::acos(std::clamp((d * d + r1 * r1 - r2 * r2) / (2 * d * r1), -1.0, 1.0));
  const double a2 = std::acos(std::clamp((d * d + r2 * r2 - r1 * r1) / (2 * d * r2), -1.0, 1.0));
  const double area = r1 * r1 * (a1 - std::sin(2 * a1) / 2) + r2 * r2 * (a2 - std::sin(2 * a2) / 2);
  return area / (kPi * r1 * r1);
}

// Orthonormal pair spanning the plane with normal n, rotated by angle.
void planeAxes(const Eigen::Vector3d& n, double angle, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d helper = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d a = n.cross(helper).normalized(), b = n.cross(a);
  *u = std::cos(angle) * a + std::sin(angle) * b;
  *v = n.cross(*u);
}

Eigen::Vector3d leafColour(Rng& rng) { return {rng.uniform(25, 70), rng.uniform(100, 165), rng.uniform(35, 90)}; }

// A leaf disc, facing the camera within tilt_max, at centre c.
SimLeaf makeLeaf(Rng& rng, const Eigen::Vector3d& c, double semi_u, double semi_v, double tilt_max) {
  SimLeaf leaf;
  leaf.center_m = c;
  const Eigen::Vector3d to_cam = -c.normalized();
  const double tilt = rng.uniform(0, tilt_max), az = rng.uniform(0, 2 * kPi);
  Eigen::Vector3d a, b;
  planeAxes(to_cam, 0, &a, &b);
  const Eigen::Vector3d n =
      (std::cos(tilt) * to_cam + std::sin(tilt) * (std::cos(az) * a + std::sin(az) * b)).normalized();
  planeAxes(n, rng.uniform(0, kPi), &leaf.axis_u, &leaf.axis_v);
  leaf.semi_u_m = semi_u;
  leaf.semi_v_m = semi_v;
  leaf.bgr = leafColour(rng);
  return leaf;
}

}  // namespace

bool Artefacts::any() const {
  return canopy_leaves_per_apple > 0 || max_flattening > 0 || colour_shift_px.norm() > 0 || colour_scale != 1.0 ||
         box_grow_x != 0 || box_grow_y != 0 || box_jitter_px > 0 || silhouette_invalid_px > 0 ||
         silhouette_mixed_px > 0 || correlated_fraction >= 0 || correlation_px != 8 || sunlit_dropout > 0 ||
         dropout_prob >= 0;
}

bool Artefacts::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (canopy_leaves_per_apple < 0 || canopy_leaves_per_apple > 12)
    return fail("canopy leaves per apple must be in 0..12");
  if (!(max_flattening >= 0 && max_flattening <= 0.5)) return fail("max_flattening must be in 0..0.5");
  if (!colour_shift_px.allFinite() || colour_shift_px.norm() > 50)
    return fail("colour shift must be finite and under 50 px");
  if (!(colour_scale >= 0.8 && colour_scale <= 1.25)) return fail("colour scale must be in 0.8..1.25");
  if (!(box_grow_x >= -0.5 && box_grow_x <= 1 && box_grow_y >= -0.5 && box_grow_y <= 1))
    return fail("box growth must be in -0.5..1");
  if (!(box_jitter_px >= 0 && box_jitter_px <= 20)) return fail("box jitter must be in 0..20 px");
  if (silhouette_invalid_px < 0 || silhouette_invalid_px > 20 || silhouette_mixed_px < 0 || silhouette_mixed_px > 5)
    return fail("silhouette bands: invalid 0..20 px, mixed 0..5 px");
  if (!(correlated_fraction <= 1)) return fail("correlated fraction must be <= 1 (< 0 = the camera's)");
  if (correlation_px < 2 || correlation_px > 64) return fail("correlation_px must be in 2..64");
  if (!(sunlit_dropout >= 0 && sunlit_dropout <= 1)) return fail("sunlit dropout must be in 0..1");
  if (!(dropout_prob <= 0.95)) return fail("dropout probability must be <= 0.95 (< 0 = the camera's)");
  return true;
}

Artefacts realWorldArtefacts() {
  // Sizes measured on real Azure Kinect frames of Fuji apples at 1.0-1.6 m (issue 12).
  Artefacts a;
  a.canopy_leaves_per_apple = 4;             // 68 % of the ring 1.05-1.35 r has depth in the lift window
  a.max_flattening = 0.15;                   // Fuji: height / width ~ 0.85-1
  a.colour_shift_px = {0.0, -6.5};           // depth centre 6.5 px below the colour box centre
  a.colour_scale = 1.01;                     // horizontal offset varying with column (-8..+12 px)
  a.box_grow_x = 0.06, a.box_grow_y = 0.12;  // annotated boxes 6 % wider, 12 % taller
  a.box_jitter_px = 1.5;
  a.silhouette_invalid_px = 5, a.silhouette_mixed_px = 1;
  a.correlated_fraction = 0.9, a.correlation_px = 8;  // autocorrelation 0.94 / 0.70 / 0.39 at 1 / 4 / 8 px
  a.sunlit_dropout = 0.8;
  a.dropout_prob = 0.3;  // 27 % of pixels with valid depth (canopy, range, sun)
  return a;
}

std::vector<std::string> artefactNames() {
  return {"canopy", "misregistration", "loose_boxes", "silhouette_bands", "correlated_noise", "sunlit_dropouts",
          "oblate", "sparse_depth",    "all"};
}

namespace {

// Sets the fields of one named artefact (at its measured size) in *a; "none" sets nothing.
void applyArtefact(const std::string& name, Artefacts* a) {
  const Artefacts all = realWorldArtefacts();
  if (name == "none") return;
  if (name == "all")
    *a = all;
  else if (name == "canopy")
    a->canopy_leaves_per_apple = all.canopy_leaves_per_apple;
  else if (name == "misregistration")
    a->colour_shift_px = all.colour_shift_px, a->colour_scale = all.colour_scale;
  else if (name == "loose_boxes")
    a->box_grow_x = all.box_grow_x, a->box_grow_y = all.box_grow_y, a->box_jitter_px = all.box_jitter_px;
  else if (name == "silhouette_bands")
    a->silhouette_invalid_px = all.silhouette_invalid_px, a->silhouette_mixed_px = all.silhouette_mixed_px;
  else if (name == "correlated_noise")
    a->correlated_fraction = all.correlated_fraction, a->correlation_px = all.correlation_px;
  else if (name == "sunlit_dropouts")
    a->sunlit_dropout = all.sunlit_dropout;
  else if (name == "oblate")
    a->max_flattening = all.max_flattening;
  else if (name == "sparse_depth")
    a->dropout_prob = all.dropout_prob;
  else {
    std::string known = "none";
    for (const auto& n : artefactNames()) known += ", " + n;
    throw Error("unknown artefact '" + name + "' (known: " + known + ")");
  }
}

}  // namespace

Artefacts artefactsByName(const std::string& name) {
  Artefacts a;
  applyArtefact(name, &a);
  return a;
}

Artefacts artefactsByNames(const std::vector<std::string>& names) {
  Artefacts out;
  for (const auto& n : names) applyArtefact(n, &out);
  return out;
}

bool SceneOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (n_apples < 0 || n_apples > 200) return fail("apples must be in 0..200");
  if (!(min_distance_m >= 0.2 && max_distance_m > min_distance_m && max_distance_m <= 5.0))
    return fail("distance range must satisfy 0.2 <= min < max <= 5 m");
  if (!(max_occlusion >= 0 && max_occlusion <= 0.9)) return fail("occlusion must be in 0..0.9");
  if (!(min_radius_m > 0.005 && max_radius_m >= min_radius_m && max_radius_m < 0.2))
    return fail("radius range must satisfy 0.005 < min <= max < 0.2 m");
  if (!(leaves_per_apple >= 0 && leaves_per_apple <= 50)) return fail("leaves per apple must be in 0..50");
  if (n_branches < 0 || n_branches > 50) return fail("branches must be in 0..50");
  if (n_wires < 0 || n_wires > 20 || n_posts < 0 || n_posts > 10)
    return fail("wires must be in 0..20 and posts in 0..10");
  if (!(green_wood_fraction >= 0 && green_wood_fraction <= 1)) return fail("green_wood_fraction must be in 0..1");
  std::string w;
  if (!artefacts.IsValid(&w)) return fail("artefacts: " + w);
  return true;
}

namespace {

// Trunk behind the canopy, vertical, from above the image to the ground; branches from the
// trunk outwards into the canopy.
void addTrunkAndBranches(const SceneOptions& o, const Intrinsics& K, double zmid, Rng& rng, Scene* scene) {
  Scene& s = *scene;
  const double trunk_z = o.max_distance_m + rng.uniform(0.12, 0.25);
  const double trunk_x = rng.uniform(-0.25, 0.25) * trunk_z * K.width / K.fx;
  s.branches.push_back({"trunk", {trunk_x, -2.0, trunk_z}, {trunk_x, s.ground_y_m, trunk_z}, rng.uniform(0.05, 0.08)});
  for (int i = 0; i < o.n_branches; ++i) {
    const double y0 = rng.uniform(-0.6, 0.5) * zmid;
    const Eigen::Vector3d p0(trunk_x, y0, trunk_z);
    const double side = rng.chance(0.5) ? -1 : 1;
    const Eigen::Vector3d p1(trunk_x + side * rng.uniform(0.3, 0.8), y0 + rng.uniform(-0.25, 0.1),
                             rng.uniform(o.min_distance_m, o.max_distance_m));
    s.branches.push_back({"branch", p0, p1, rng.uniform(0.008, 0.025)});
  }
}

// Apples: centre pixel inside the image with a margin, depth uniform in range, no overlap with
// each other or with the wood.
void placeApples(const SceneOptions& o, const Intrinsics& K, Rng& rng, Scene* scene) {
  Scene& s = *scene;
  const double margin = 0.06;
  int attempts = 0;
  while (static_cast<int>(s.apples.size()) < o.n_apples && attempts < 200 * (o.n_apples + 1)) {
    ++attempts;
    SimApple a;
    a.radius_m = rng.uniform(o.min_radius_m, o.max_radius_m);
    const double z = rng.uniform(o.min_distance_m, o.max_distance_m);
    const double u = rng.uniform(margin, 1 - margin) * K.width, v = rng.uniform(margin, 1 - margin) * K.height;
    a.center_m = K.unproject({u, v}, z);
    if (a.center_m.y() + a.radius_m > s.ground_y_m - 0.05) continue;
    bool clash = false;
    for (const auto& b : s.apples) clash |= (b.center_m - a.center_m).norm() < a.radius_m + b.radius_m + 0.004;
    for (const auto& c : s.branches)
      clash |= segmentDistance(a.center_m, c.p0_m, c.p1_m) < a.radius_m + c.radius_m + 0.005;
    if (clash) continue;
    const double pick = rng.uniform();
    a.variety = pick < 0.45 ? Variety::red : (pick < 0.7 ? Variety::green : Variety::bicolour);
    a.blush_dir = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal() - 1.0).normalized();
    a.id = "a" + std::to_string(s.apples.size());
    s.apples.push_back(a);
  }
}

// Occluding leaves: in front of an apple, offset so they cover about the drawn fraction.
void addOccludingLeaves(const SceneOptions& o, Rng& rng, Scene* scene) {
  Scene& s = *scene;
  for (const auto& a : s.apples) {
    const double target = rng.uniform(0, o.max_occlusion);
    if (target < 0.03) continue;
    const double semi_u = a.radius_m * rng.uniform(1.0, 1.5), semi_v = semi_u * rng.uniform(0.5, 0.8);
    const double tilt = 0.5;
    const double gap = semi_u * std::sin(tilt) + rng.uniform(0.008, 0.05);
    const double dist = a.center_m.norm() - a.radius_m - gap;
    const Eigen::Vector3d dir = a.center_m.normalized();
    const Eigen::Vector3d on_ray = dir * dist;
    // Solve the image-plane offset (in the leaf's plane, metres at its depth) for the target cover,
    // treating the leaf as a disc of its mean radius and the apple as a disc scaled to that depth.
    const double r_apple = a.radius_m * dist / a.center_m.norm(), r_leaf = std::sqrt(semi_u * semi_v);
    double lo = 0, hi = r_apple + r_leaf;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      (coveredFraction(r_apple, r_leaf, mid) > target ? lo : hi) = mid;
    }
    Eigen::Vector3d e1, e2;
    planeAxes(dir, rng.uniform(0, 2 * kPi), &e1, &e2);
    s.leaves.push_back(makeLeaf(rng, on_ray + 0.5 * (lo + hi) * e1, semi_u, semi_v, tilt));
  }
}

// Scattered leaves through the canopy volume (some behind apples, some in front of wood).
void addScatteredLeaves(const SceneOptions& o, const Intrinsics& K, Rng& rng, Scene* scene) {
  Scene& s = *scene;
  const int n_extra = static_cast<int>(std::round(o.leaves_per_apple * std::max(o.n_apples, 4)));
  for (int i = 0; i < n_extra; ++i) {
    const double z = rng.uniform(o.min_distance_m - 0.05, o.max_distance_m + 0.15);
    const Eigen::Vector3d c = K.unproject({rng.uniform(-0.05, 1.05) * K.width, rng.uniform(-0.05, 1.05) * K.height}, z);
    const double semi_u = rng.uniform(0.03, 0.06), semi_v = semi_u * rng.uniform(0.35, 0.6);
    SimLeaf leaf = makeLeaf(rng, c, semi_u, semi_v, 1.2);
    bool clash = false;
    for (const auto& a : s.apples) clash |= (a.center_m - c).norm() < a.radius_m + semi_u + 0.003;
    if (!clash) s.leaves.push_back(leaf);
  }
}

// Artefacts draw from their own stream, so the scene without them is the same scene: oblate
// fruit, and canopy pressed against the fruit.
void applyFruitArtefacts(const SceneOptions& o, Scene* scene) {
  Scene& s = *scene;
  s.artefacts = o.artefacts;
  Rng art(o.seed * 0x9E3779B97F4A7C15ull + 0xA27);
  for (auto& a : s.apples) {
    if (o.artefacts.max_flattening > 0) {
      a.polar_ratio = 1 - art.uniform(0, o.artefacts.max_flattening);
      const double tilt = art.uniform(0, 0.45), az = art.uniform(0, 2 * kPi);  // stem up within ~25 degrees
      a.axis =
          Eigen::Vector3d(std::sin(tilt) * std::cos(az), -std::cos(tilt), std::sin(tilt) * std::sin(az)).normalized();
    }
    // Canopy pressed against the fruit: leaves beside its rim, at depths from a little in
    // front of its centre to a little behind, reaching into its outline.
    const Eigen::Vector3d dir = a.center_m.normalized();
    for (int k = 0; k < o.artefacts.canopy_leaves_per_apple; ++k) {
      Eigen::Vector3d e1, e2;
      planeAxes(dir, art.uniform(0, 2 * kPi), &e1, &e2);
      const double semi_u = a.radius_m * art.uniform(0.8, 1.3), semi_v = semi_u * art.uniform(0.45, 0.7);
      const Eigen::Vector3d c =
          a.center_m + e1 * (a.radius_m + semi_u * art.uniform(0.2, 0.7)) + dir * (a.radius_m * art.uniform(-0.5, 0.4));
      SimLeaf leaf = makeLeaf(art, c, semi_u, semi_v, 0.6);
      // Lying against the fruit: the blade's long axis runs around the rim (e2, in its plane).
      const Eigen::Vector3d n = leaf.axis_u.cross(leaf.axis_v).normalized();
      const Eigen::Vector3d u = e2 - e2.dot(n) * n;
      if (u.norm() > 1e-6) leaf.axis_u = u.normalized(), leaf.axis_v = n.cross(leaf.axis_u);
      s.leaves.push_back(leaf);
    }
  }
}

// Trellis wires and posts, and green wood (own stream; kept clear of the fruit).
void addTrellisAndGreenWood(const SceneOptions& o, const Intrinsics& K, double zmid, Scene* scene) {
  Scene& s = *scene;
  Rng wood(o.seed * 7919 + 17);
  auto clear_of_apples = [&](const SimCylinder& c) {
    for (const auto& a : s.apples)
      if (segmentDistance(a.center_m, c.p0_m, c.p1_m) < a.radius_m + c.radius_m + 0.01) return false;
    return true;
  };
  const double half_w = 0.7 * o.max_distance_m * K.width / K.fx;
  for (int i = 0, tries = 0; i < o.n_wires && tries < 200; ++tries) {
    const double y = wood.uniform(-0.5, 0.5) * zmid, z = wood.uniform(o.min_distance_m, o.max_distance_m);
    SimCylinder w{"wire", {-half_w - 0.5, y, z}, {half_w + 0.5, y + wood.uniform(-0.03, 0.03), z}, 0.0015};
    w.green = wood.chance(o.green_wood_fraction);
    if (clear_of_apples(w)) s.branches.push_back(w), ++i;
  }
  for (int i = 0, tries = 0; i < o.n_posts && tries < 200; ++tries) {
    const double z = wood.uniform(o.min_distance_m, o.max_distance_m + 0.2);
    const double x = wood.uniform(-0.8, 0.8) * z * K.width / (2 * K.fx);  // inside the image at its depth
    SimCylinder p{"post", {x, -2.0, z}, {x, s.ground_y_m, z}, 0.04};
    if (clear_of_apples(p)) s.branches.push_back(p), ++i;
  }
  for (auto& c : s.branches)
    if (c.kind == "branch" || c.kind == "trunk") c.green = wood.chance(o.green_wood_fraction);
}

}  // namespace

Scene generateScene(const SceneOptions& o, const CameraModel& camera) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("scene options: " + why);
  Rng rng(o.seed);
  Scene s;
  s.seed = o.seed;
  s.background = o.background;
  s.ground_y_m = rng.uniform(1.0, 1.4);
  s.hedge_z_m = o.max_distance_m + rng.uniform(1.5, 2.5);
  const Intrinsics& K = camera.intrinsics;
  const double zmid = 0.5 * (o.min_distance_m + o.max_distance_m);
  addTrunkAndBranches(o, K, zmid, rng, &s);
  placeApples(o, K, rng, &s);
  addOccludingLeaves(o, rng, &s);
  addScatteredLeaves(o, K, rng, &s);
  applyFruitArtefacts(o, &s);
  if ((o.n_wires > 0 || o.n_posts > 0 || o.green_wood_fraction > 0)) addTrellisAndGreenWood(o, K, zmid, &s);
  return s;
}

Background parseBackground(const std::string& name) {
  if (name == "sky" || name == "sky_ground") return Background::sky_ground;
  if (name == "hedge") return Background::hedge;
  if (name == "none") return Background::none;
  throw Error("unknown background '" + name + "' (expected sky, hedge or none)");
}

std::string toString(Background b) {
  switch (b) {
    case Background::sky_ground: return "sky";
    case Background::hedge: return "hedge";
    case Background::none: return "none";
  }
  return "?";
}

std::string toString(Variety v) {
  switch (v) {
    case Variety::red: return "red";
    case Variety::green: return "green";
    case Variety::bicolour: return "bicolour";
  }
  return "?";
}

}  // namespace pomona::sim
