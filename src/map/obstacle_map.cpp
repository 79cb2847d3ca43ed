#include "pomona/map/obstacle_map.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <istream>
#include <ostream>
#include <array>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/Eigenvalues>
#include <opencv2/core/utility.hpp>
#include <octomap/OcTree.h>

#include "pomona/error.hpp"

namespace pomona::map {

struct ObstacleMap::Tree {
  explicit Tree(double res) : t(res) {}
  octomap::OcTree t;
  // Per voxel: pixels that voted soft and rigid, over every insertion.
  std::unordered_map<octomap::OcTreeKey, std::array<std::uint32_t, 2>, octomap::OcTreeKey::KeyHash> votes;

  VoxelKind kind(const octomap::OcTreeKey& k) const {
    const auto it = votes.find(k);
    return it != votes.end() && it->second[0] > it->second[1] ? VoxelKind::soft : VoxelKind::rigid;
  }
};

bool ObstacleMapOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  // OctoMap keys are 16 bits per axis: below a millimetre the map spans under 65 m and every
  // ray costs millions of voxels (a typo such as 1e-9 would run for hours).
  if (!(resolution_m >= 0.001 && resolution_m <= 1.0))
    return fail("resolution_m must be in [0.001, 1] metres (got " + std::to_string(resolution_m) + ")");
  if (!(max_range_m > resolution_m)) return fail("max_range_m must exceed the resolution");
  if (!(fruit_margin_m >= 0)) return fail("fruit_margin_m must be >= 0");
  if (std::string w; !depth_noise.IsValid(&w)) return fail(w);
  if (!(leaf_excess_green > -2 && leaf_excess_green < 2)) return fail("leaf_excess_green must be in (-2, 2)");
  if (threads < 1 || threads > 256) return fail("threads must be in 1..256");
  if (min_brightness < 0 || min_brightness > 765) return fail("min_brightness must be in [0, 765]");
  if (!(leaf_max_length_m > 0 && leaf_max_length_m < 10)) return fail("leaf_max_length_m must be in (0, 10) metres");
  return true;
}

ObstacleMap::ObstacleMap(const ObstacleMapOptions& o) : options_(o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("obstacle map options: " + why);
  tree_ = std::make_unique<Tree>(o.resolution_m);
}
ObstacleMap::~ObstacleMap() = default;
ObstacleMap::ObstacleMap(ObstacleMap&&) noexcept = default;
ObstacleMap& ObstacleMap::operator=(ObstacleMap&&) noexcept = default;

namespace {

using Clock = std::chrono::steady_clock;

// A fruit's carve reach: radius + margin + 3 sigma(z) at its depth (see ObstacleMapOptions).
double carveReach(const Sphere& f, const ObstacleMapOptions& o) {
  const double z = f.center.z();
  return f.radius + o.fruit_margin_m + 3 * o.depth_noise.sigma(z);
}

bool inFruit(const Eigen::Vector3d& p, const std::vector<Sphere>& fruits, const ObstacleMapOptions& o) {
  for (const auto& f : fruits) {
    const double reach = carveReach(f, o);
    if ((p - f.center).squaredNorm() < reach * reach) return true;
  }
  return false;
}

octomap::point3d toOcto(const Eigen::Vector3d& p) { return {float(p.x()), float(p.y()), float(p.z())}; }

// OctoMap's coordToKeyChecked for a tree of depth 16, the floor done inline: the library calls
// libm's floor for each axis, which was a third of the time of discretising a frame's points.
// The same keys (the scale is the library's 1 / resolution; floor of a value in int range).
class KeyOf {
 public:
  explicit KeyOf(const octomap::OcTree& t) : factor_(1. / t.getResolution()) {
    if (t.getTreeDepth() != 16) throw Error("obstacle map: the octree must be 16 levels deep");
  }
  bool operator()(const octomap::point3d& p, octomap::OcTreeKey& key) const {
    constexpr int kMaxVal = 32768;  // OctoMap's tree_max_val at depth 16
    for (unsigned a = 0; a < 3; ++a) {
      const double v = factor_ * p(a);
      if (!(v > -1e9 && v < 1e9)) return false;  // NaN or far out of the key range
      int i = static_cast<int>(v);
      i -= static_cast<double>(i) > v;  // floor
      const int scaled = i + kMaxVal;
      if (scaled < 0 || scaled >= 2 * kMaxVal) return false;
      key[a] = static_cast<octomap::key_type>(scaled);
    }
    return true;
  }

 private:
  double factor_;
};

// Leaf-sized segments (ObstacleMapOptions::geometry_cue): the image split into depth-continuous
// segments (4-neighbours joined when their depths differ by less than 3 sigma(z) times sqrt 2
// plus three pixel footprints, so a surface tilted up to about 70 degrees stays whole); a
// segment whose 3D length (sqrt(12 lambda_1) of its points: the length of a uniform strip) is
// above leaf_max_length_m is longer than any leaf. Returns per pixel: may it be a leaf?
std::vector<bool> leafSizedSegments(const OrganizedCloud& c, const Intrinsics& K, const std::vector<bool>& skip,
                                    const ObstacleMapOptions& o) {
  const size_t n = c.xyz.size();
  std::vector<std::int32_t> parent(n);
  std::vector<std::uint8_t> usable(n);
  for (size_t i = 0; i < n; ++i) {
    parent[i] = static_cast<std::int32_t>(i);
    usable[i] = c.valid(i) && !skip[i];
  }
  auto find = [&](std::int32_t i) {
    while (parent[static_cast<size_t>(i)] != i)
      i = parent[static_cast<size_t>(i)] = parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    return i;
  };
  // Neighbours join when their depth step is within 3 sigma of the difference of two noisy
  // depths (3 sqrt(2) sigma(z)) plus three pixels' footprint of slope.
  // The step allowed grows with depth, so a pair's (at the larger of its depths) is the larger
  // of its pixels' (rounding is monotone too): each pixel's is computed once, a row at a time,
  // not once per pair (the division and the noise model were most of this pass's time).
  const double noise_k = 3 * std::sqrt(2.0);
  auto allowedStep = [&](double z) { return noise_k * o.depth_noise.sigma(z) + 3 * z / K.fx; };
  auto rowSteps = [&](int y, std::vector<double>& out) {
    for (int x = 0; x < c.width; ++x) {
      const size_t i = c.index(x, y);
      out[static_cast<size_t>(x)] = usable[i] ? allowedStep(c.xyz[i].z()) : 0.0;
    }
  };
  auto join = [&](size_t i, size_t j, double step) {
    if (!usable[j] || std::abs(double(c.xyz[i].z()) - double(c.xyz[j].z())) > step) return;
    const std::int32_t a = find(static_cast<std::int32_t>(i)), b = find(static_cast<std::int32_t>(j));
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  };
  std::vector<double> steps(static_cast<size_t>(c.width)), steps_below(static_cast<size_t>(c.width));
  if (c.height > 0) rowSteps(0, steps);
  for (int y = 0; y < c.height; ++y) {
    const bool below = y + 1 < c.height;
    if (below) rowSteps(y + 1, steps_below);
    for (int x = 0; x < c.width; ++x) {
      const size_t i = c.index(x, y), ux = static_cast<size_t>(x);
      if (!usable[i]) continue;
      if (x + 1 < c.width) join(i, i + 1, std::max(steps[ux], steps[ux + 1]));
      if (below) join(i, c.index(x, y + 1), std::max(steps[ux], steps_below[ux]));
    }
    steps.swap(steps_below);
  }
  // Segment ids by pixel (compact, counted first so the moments are allocated once), then each
  // segment's moments: count, sum and the six distinct sums of products.
  std::vector<std::int32_t> id(n, -1), root_id(n, -1);
  std::int32_t n_seg = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!usable[i]) continue;
    const auto r = static_cast<size_t>(find(static_cast<std::int32_t>(i)));
    if (root_id[r] < 0) root_id[r] = n_seg++;
    id[i] = root_id[r];
  }
  std::vector<double> count(static_cast<size_t>(n_seg), 0.0), sums(9 * static_cast<size_t>(n_seg), 0.0);
  // A run of pixels of one segment (most of a row) is summed in registers, then stored: the
  // same additions in the same order as summing into memory pixel by pixel, without each
  // waiting on the last one's store.
  std::int32_t run_id = -1;
  double run_count = 0, m[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  auto store = [&] {
    if (run_id < 0) return;
    count[static_cast<size_t>(run_id)] = run_count;
    std::copy(m, m + 9, &sums[9 * static_cast<size_t>(run_id)]);
  };
  for (size_t i = 0; i < n; ++i) {
    if (id[i] < 0) continue;
    if (id[i] != run_id) {
      store();
      run_id = id[i];
      run_count = count[static_cast<size_t>(run_id)];
      std::copy(&sums[9 * static_cast<size_t>(run_id)], &sums[9 * static_cast<size_t>(run_id)] + 9, m);
    }
    const double x = c.xyz[i].x(), y = c.xyz[i].y(), z = c.xyz[i].z();
    run_count += 1;
    m[0] += x, m[1] += y, m[2] += z;
    m[3] += x * x, m[4] += x * y, m[5] += x * z, m[6] += y * y, m[7] += y * z, m[8] += z * z;
  }
  store();
  std::vector<bool> leaf_sized(static_cast<size_t>(n_seg), true);  // a lone pixel has no extent
  for (size_t k = 0; k < leaf_sized.size(); ++k) {
    if (count[k] < 2) continue;
    const double* m = &sums[9 * k];
    const double w = count[k];
    const Eigen::Vector3d mean = Eigen::Vector3d(m[0], m[1], m[2]) / w;
    Eigen::Matrix3d ss;
    ss << m[3], m[4], m[5], m[4], m[6], m[7], m[5], m[7], m[8];
    const Eigen::Matrix3d C = ss / w - mean * mean.transpose();
    // The longest extent of a uniform segment of variance lambda is sqrt(12 lambda).
    const double lambda1 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C, Eigen::EigenvaluesOnly).eigenvalues()[2];
    leaf_sized[k] = std::sqrt(12 * std::max(0.0, lambda1)) <= o.leaf_max_length_m;
  }
  std::vector<bool> out(n, false);
  for (size_t i = 0; i < n; ++i)
    if (id[i] >= 0) out[i] = leaf_sized[static_cast<size_t>(id[i])];
  return out;
}

// Does this pixel's colour say leaf? (ObstacleMap's header: excess green of the chromatic
// coordinates, dark pixels undecided and so rigid.)
bool leafColour(const std::array<std::uint8_t, 3>& bgr, const ObstacleMapOptions& o) {
  const int sum = bgr[0] + bgr[1] + bgr[2];
  if (sum < o.min_brightness || sum == 0) return false;
  const double exg = (2.0 * bgr[1] - bgr[2] - bgr[0]) / sum;
  return exg > o.leaf_excess_green;
}

void checkCloud(const OrganizedCloud& c) {
  if (c.empty() || c.xyz.size() != static_cast<size_t>(c.width) * c.height)
    throw Error("obstacle map: the cloud is empty or its point count does not match " + std::to_string(c.width) + "x" +
                std::to_string(c.height));
}

// Fruit voxels are targets: clear them (after the obstacles, so they win).
void carveFruits(octomap::OcTree& t, const std::vector<Sphere>& fruits, const Pose& T, double res, InsertStats* s) {
  for (const auto& f : fruits) {
    if (!f.center.allFinite() || !(f.radius > 0)) continue;
    const Eigen::Vector3d c = T * f.center;
    const int n = static_cast<int>(std::ceil(f.radius / res));
    for (int i = -n; i <= n; ++i)
      for (int j = -n; j <= n; ++j)
        for (int k = -n; k <= n; ++k) {
          const Eigen::Vector3d p = c + res * Eigen::Vector3d(i, j, k);
          if ((p - c).norm() > f.radius) continue;
          if (octomap::OcTreeNode* node = t.search(toOcto(p)); node && t.isNodeOccupied(node)) {
            t.updateNode(toOcto(p), false, true);
            ++s->free_updates;
          }
        }
  }
}

}  // namespace

int ObstacleMap::pixelStride(const Intrinsics& K) const {
  const double f = std::min(K.fx, K.fy);
  return std::max(1, static_cast<int>(std::floor(options_.resolution_m * f / (2 * options_.max_range_m))));
}

InsertStats ObstacleMap::insert(const OrganizedCloud& full_cloud, const Intrinsics& full_K, const Pose& T,
                                const std::vector<Sphere>& fruits) {
  checkCloud(full_cloud);
  if (full_K.width != full_cloud.width || full_K.height != full_cloud.height || !(full_K.fx > 0 && full_K.fy > 0))
    throw Error("obstacle map: intrinsics " + std::to_string(full_K.width) + "x" + std::to_string(full_K.height) +
                " do not match the " + std::to_string(full_cloud.width) + "x" + std::to_string(full_cloud.height) +
                " cloud");
  const auto t0 = Clock::now();
  // A frame finer than the map needs is read on a pixel grid of stride k: pixel (x, y) of the
  // grid is pixel (k x, k y) of the frame, so the grid's intrinsics are f / k and c / k.
  const int k = pixelStride(full_K);
  std::optional<OrganizedCloud> strided;
  Intrinsics grid_K = full_K;
  if (k > 1) {
    strided.emplace();
    strided->width = (full_cloud.width + k - 1) / k, strided->height = (full_cloud.height + k - 1) / k;
    for (int y = 0; y < full_cloud.height; y += k)
      for (int x = 0; x < full_cloud.width; x += k) {
        strided->xyz.push_back(full_cloud.xyz[full_cloud.index(x, y)]);
        if (full_cloud.bgr.size() == full_cloud.xyz.size())
          strided->bgr.push_back(full_cloud.bgr[full_cloud.index(x, y)]);
      }
    grid_K.width = strided->width, grid_K.height = strided->height;
    grid_K.fx /= k, grid_K.fy /= k, grid_K.cx /= k, grid_K.cy /= k;
  }
  const OrganizedCloud& cloud = k > 1 ? *strided : full_cloud;
  const Intrinsics& K = grid_K;
  InsertStats s;
  octomap::OcTree& t = tree_->t;
  const double res = options_.resolution_m, range2 = options_.max_range_m * options_.max_range_m;
  // Endpoints: every valid pixel, discretised to voxel keys; runs of pixels in one voxel
  // (most of a row at 1 cm) cost one comparison.
  // Fruit points to carve, found through each fruit's image box (not every pixel x fruit).
  std::vector<bool> carve(cloud.xyz.size(), false);
  for (const auto& f : fruits) {
    if (!f.center.allFinite() || !(f.radius > 0)) continue;
    const double reach = carveReach(f, options_);
    const Box b = projectedBox(K, {f.center, reach});
    if (b.area() <= 0) continue;
    const double r2 = reach * reach;
    for (int y = std::max(0, static_cast<int>(b.y0) - 1); y < std::min(cloud.height, static_cast<int>(b.y1) + 2); ++y)
      for (int x = std::max(0, static_cast<int>(b.x0) - 1); x < std::min(cloud.width, static_cast<int>(b.x1) + 2);
           ++x) {
        const size_t i = cloud.index(x, y);
        if (cloud.valid(i) && (cloud.xyz[i].cast<double>() - f.center).squaredNorm() < r2) carve[i] = true;
      }
  }
  const bool colour = options_.classify_leaves && cloud.bgr.size() == cloud.xyz.size();
  // The geometry cue's leaf-sized segments, and the points discretised to voxel keys with free
  // space cast: two independent passes over the frame.
  std::vector<bool> leaf_sized;
  const bool segments = options_.classify_leaves && options_.geometry_cue;
  auto segment = [&] {
    if (segments) leaf_sized = leafSizedSegments(cloud, K, carve, options_);
  };
  std::vector<std::uint32_t> used;
  struct Run {
    octomap::OcTreeKey key;
    std::uint32_t begin, end;  // into used
  };
  std::vector<Run> runs;
  std::unordered_set<octomap::OcTreeKey, octomap::OcTreeKey::KeyHash> occupied;
  std::vector<octomap::OcTreeKey> misses;
  const KeyOf key_of(t);
  auto discretise = [&] {
    // Runs of consecutive used pixels of a row in one voxel: the voxel is inserted once, and the
    // kind votes of its pixels are counted once the segments are known.
    occupied.reserve(1 << 16);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (int y = 0; y < cloud.height; ++y) {
      bool have_last = false;
      for (int x = 0; x < cloud.width; ++x) {
        const size_t i = cloud.index(x, y);
        if (!cloud.valid(i)) continue;
        const Eigen::Vector3d pc = cloud.xyz[i].cast<double>();
        if (pc.squaredNorm() > range2 || carve[i]) continue;
        ++s.points_used;
        const Eigen::Vector3d pm = T * pc;
        octomap::OcTreeKey key;
        if (!key_of(toOcto(pm), key)) continue;
        used.push_back(static_cast<std::uint32_t>(i));
        if (have_last && key == runs.back().key) {
          runs.back().end = static_cast<std::uint32_t>(used.size());
          continue;
        }
        runs.push_back({key, static_cast<std::uint32_t>(used.size() - 1), static_cast<std::uint32_t>(used.size())});
        have_last = true;
        occupied.insert(key);
        lo = lo.cwiseMin(pm), hi = hi.cwiseMax(pm);
      }
    }
    // Free space by projective ray casting: a mapped occupied voxel inside this view whose
    // pixel shows a surface clearly behind it lies on a ray that passed through it: a miss.
    // (Unknown space stays unknown: the corridor check needs the occupied voxels only.)
    const Pose T_camera_map = T.inverse();
    lo = lo.cwiseMin(T.translation()), hi = hi.cwiseMax(T.translation());
    octomap::OcTreeKey klo, khi;  // a camera off the key range: the walk would have no tree (see occupiedIn)
    if (t.size() > 0 && (lo.array() <= hi.array()).all() && t.coordToKeyChecked(toOcto(lo), klo) &&
        t.coordToKeyChecked(toOcto(hi), khi)) {
      for (auto it = t.begin_leafs_bbx(klo, khi), end = t.end_leafs_bbx(); it != end; ++it) {
        if (!t.isNodeOccupied(*it) || it.getDepth() != t.getTreeDepth()) continue;
        const Eigen::Vector3d pc = T_camera_map * Eigen::Vector3d(it.getX(), it.getY(), it.getZ());
        if (pc.z() <= 0 || pc.squaredNorm() > range2) continue;
        const int u = static_cast<int>(std::lround(K.fx * pc.x() / pc.z() + K.cx));
        const int v = static_cast<int>(std::lround(K.fy * pc.y() / pc.z() + K.cy));
        if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
        const size_t i = cloud.index(u, v);
        if (!cloud.valid(i)) continue;
        if (cloud.xyz[i].z() > pc.z() + 1.5 * res + 0.01 * pc.z()) misses.push_back(it.getKey());
      }
    }
  };
  // The two are independent (the segments need only the cloud and the carve mask; the votes
  // wait for both): with two threads, two tasks on OpenCV's pool.
  // An exception must not leave a pool thread: each task keeps its own, rethrown here.
  std::exception_ptr errors[2];
  auto run = [&](int task) {
    try {
      task == 0 ? segment() : discretise();
    } catch (...) {
      errors[task] = std::current_exception();
    }
  };
  if (options_.threads >= 2) {
    cv::parallel_for_(
        cv::Range(0, 2),
        [&](const cv::Range& r) {
          for (int task = r.start; task < r.end; ++task) run(task);
        },
        2);
  } else {
    run(0);
    run(1);
  }
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  // A pixel votes soft when its colour says leaf (or the frame has none and geometry is on) and,
  // with the geometry cue, its segment is no longer than a leaf.
  auto soft = [&](size_t i) {
    if (!options_.classify_leaves) return false;
    const bool by_colour = colour ? leafColour(cloud.bgr[i], options_) : options_.geometry_cue;
    return by_colour && (leaf_sized.empty() || leaf_sized[i]);
  };
  auto& votes = tree_->votes;
  for (const Run& r : runs) {
    std::uint32_t n_soft = 0;
    for (std::uint32_t k = r.begin; k < r.end; ++k) n_soft += soft(used[k]);
    auto& v = votes[r.key];
    v[0] += n_soft, v[1] += (r.end - r.begin) - n_soft;
  }
  for (const auto& k : misses)
    if (!occupied.count(k)) t.updateNode(k, false, true), ++s.free_updates;
  for (const auto& k : occupied) t.updateNode(k, true, true);
  s.occupied_updates = occupied.size();
  carveFruits(t, fruits, T, res, &s);
  t.updateInnerOccupancy();
  s.ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return s;
}

InsertStats ObstacleMap::insertPlain(const OrganizedCloud& cloud, const Pose& T, const std::vector<Sphere>& fruits) {
  checkCloud(cloud);
  const auto t0 = Clock::now();
  InsertStats s;
  octomap::Pointcloud pc;
  for (size_t i = 0; i < cloud.xyz.size(); ++i) {
    if (!cloud.valid(i)) continue;
    const Eigen::Vector3d p = cloud.xyz[i].cast<double>();
    if (inFruit(p, fruits, options_)) continue;
    pc.push_back(toOcto(T * p));
    ++s.points_used;
  }
  tree_->t.insertPointCloud(pc, toOcto(T.translation()), options_.max_range_m, false, false);
  carveFruits(tree_->t, fruits, T, options_.resolution_m, &s);
  tree_->t.updateInnerOccupancy();
  s.occupied_updates = s.points_used;
  s.ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return s;
}

VoxelKind ObstacleMap::kindAt(const Eigen::Vector3d& p) const {
  octomap::OcTreeKey key;
  if (!tree_->t.coordToKeyChecked(toOcto(p), key)) return VoxelKind::rigid;
  return tree_->kind(key);
}

bool ObstacleMap::isOccupied(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* n = tree_->t.search(toOcto(p));
  return n && tree_->t.isNodeOccupied(n);
}

size_t ObstacleMap::numOccupied() const {
  size_t n = 0;
  for (auto it = tree_->t.begin_leafs(), end = tree_->t.end_leafs(); it != end; ++it)
    if (tree_->t.isNodeOccupied(*it)) n += static_cast<size_t>(std::pow(8.0, tree_->t.getTreeDepth() - it.getDepth()));
  return n;
}

namespace {

// A pruned inner leaf (centre c, edge size) as the voxel centres inside [lo, hi], appended to out.
void appendPrunedLeaf(const ObstacleMap& m, const Eigen::Vector3d& c, double size, const Eigen::Vector3d& lo,
                      const Eigen::Vector3d& hi, OccupiedVoxels* out) {
  const double r = m.resolution();
  const int n = static_cast<int>(std::round(size / r));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d p = c + r * (Eigen::Vector3d(i, j, k) - Eigen::Vector3d::Constant((n - 1) / 2.0));
        if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all())
          out->centers_m.push_back(p), out->kinds.push_back(m.kindAt(p));
      }
}

}  // namespace

OccupiedVoxels ObstacleMap::occupiedIn(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const {
  OccupiedVoxels out;
  out.resolution_m = resolution();
  const auto& t = tree_->t;
  // A box off the tree's key range (hundreds of metres out) holds nothing; OctoMap's bbx
  // iterator for it is not an end iterator but has no tree (dereferencing it crashes).
  octomap::OcTreeKey klo, khi;
  if (!t.coordToKeyChecked(toOcto(lo), klo) || !t.coordToKeyChecked(toOcto(hi), khi)) return out;
  for (auto it = t.begin_leafs_bbx(klo, khi), end = t.end_leafs_bbx(); it != end; ++it) {
    if (!t.isNodeOccupied(*it)) continue;
    if (it.getDepth() == t.getTreeDepth()) {
      out.centers_m.emplace_back(it.getX(), it.getY(), it.getZ());
      out.kinds.push_back(tree_->kind(it.getKey()));
      continue;
    }
    appendPrunedLeaf(*this, {it.getX(), it.getY(), it.getZ()}, it.getSize(), lo, hi, &out);
  }
  return out;
}

std::vector<OccupiedVoxels> ObstacleMap::occupiedInEach(
    const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& boxes) const {
  std::vector<OccupiedVoxels> out(boxes.size());
  const auto& t = tree_->t;
  // Each box's keys as begin_leafs_bbx computes them (a box off the key range yields nothing,
  // as there).
  struct KeyBox {
    octomap::OcTreeKey lo, hi;
    bool valid = false;
  };
  std::vector<KeyBox> kb(boxes.size());
  for (size_t b = 0; b < boxes.size(); ++b) {
    out[b].resolution_m = resolution();
    KeyBox& k = kb[b];
    k.valid = t.coordToKeyChecked(toOcto(boxes[b].first), k.lo) && t.coordToKeyChecked(toOcto(boxes[b].second), k.hi);
  }
  if (!t.getRoot()) return out;
  // The bbx walk keeps a node when its key extent [key - off, key + off] overlaps the box's
  // keys (OcTreeIterator.hxx); the same test per box keeps each box's own leaves.
  auto overlaps = [](const KeyBox& k, const octomap::OcTreeKey& key, int off) {
    for (int a = 0; a < 3; ++a)
      if (!(int(k.lo[a]) <= int(key[a]) + off && int(k.hi[a]) >= int(key[a]) - off)) return false;
    return true;
  };
  const unsigned depth = t.getTreeDepth();
  const int max_val = 1 << (depth - 1);  // the tree's centre key (tree_max_val)
  // Depth first, in the bbx iterator's order (children 0..7), so every box gets its leaves in
  // occupiedIn's order. Each node carries the set of boxes it overlaps (a bit mask over up to
  // 64 boxes at a time), so a child is tested against its parent's boxes only, and a leaf
  // against the few that hold it. A subtree whose node is not occupied is skipped: an inner
  // node holds its children's greatest occupancy (updateInnerOccupancy after every insert and
  // read), so nothing below it is occupied.
  struct Node {
    const octomap::OcTreeNode* node;
    octomap::OcTreeKey key;
    unsigned depth;
    std::uint64_t boxes;
  };
  std::vector<Node> stack;
  for (size_t first = 0; first < boxes.size(); first += 64) {
    const size_t n_here = std::min<size_t>(64, boxes.size() - first);
    std::uint64_t all = 0;
    for (size_t b = 0; b < n_here; ++b)
      if (kb[first + b].valid) all |= std::uint64_t(1) << b;
    if (!all) continue;
    auto each = [&](std::uint64_t mask, auto&& f) {
      for (; mask; mask &= mask - 1) f(first + static_cast<size_t>(__builtin_ctzll(mask)));
    };
    // Those of the boxes in mask that a node (key, half extent off) overlaps.
    auto overlapping = [&](std::uint64_t mask, const octomap::OcTreeKey& key, int off) {
      std::uint64_t in = 0;
      each(mask, [&](size_t b) { in |= overlaps(kb[b], key, off) ? std::uint64_t(1) << (b - first) : 0; });
      return in;
    };
    stack.assign(1, {t.getRoot(), octomap::OcTreeKey(max_val, max_val, max_val), 0, all});
    while (!stack.empty()) {
      const Node n = stack.back();
      stack.pop_back();
      if (n.depth < depth && t.nodeHasChildren(n.node)) {
        const int child_off = max_val >> (n.depth + 1);
        for (int i = 7; i >= 0; --i) {  // pushed in reverse, popped 0 first
          if (!t.nodeChildExists(n.node, static_cast<unsigned>(i))) continue;
          const octomap::OcTreeNode* child = t.getNodeChild(n.node, static_cast<unsigned>(i));
          if (!t.isNodeOccupied(child)) continue;
          octomap::OcTreeKey ck;
          octomap::computeChildKey(static_cast<unsigned>(i), static_cast<octomap::key_type>(child_off), n.key, ck);
          const std::uint64_t mask = overlapping(n.boxes, ck, child_off);
          if (mask) stack.push_back({child, ck, n.depth + 1, mask});
        }
        continue;
      }
      if (!t.isNodeOccupied(n.node)) continue;  // the root, when it is a leaf
      const octomap::OcTreeKey& key = n.key;
      // Every pushed node was tested against its boxes; the root (a leaf only in a tree of one
      // node) was not.
      const std::uint64_t mask = n.depth > 0 ? n.boxes : overlapping(n.boxes, key, max_val);
      if (!mask) continue;
      const Eigen::Vector3d c(t.keyToCoord(key[0], n.depth), t.keyToCoord(key[1], n.depth),
                              t.keyToCoord(key[2], n.depth));
      if (n.depth == depth) {
        const VoxelKind kind = tree_->kind(key);
        each(mask, [&](size_t b) { out[b].centers_m.push_back(c), out[b].kinds.push_back(kind); });
        continue;
      }
      // A pruned inner leaf: its voxel centres inside each box it overlaps (as occupiedIn).
      each(mask, [&](size_t b) {
        appendPrunedLeaf(*this, c, t.getNodeSize(n.depth), boxes[b].first, boxes[b].second, &out[b]);
      });
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> ObstacleMap::occupiedCenters() const {
  double x0, y0, z0, x1, y1, z1;
  tree_->t.getMetricMin(x0, y0, z0);
  tree_->t.getMetricMax(x1, y1, z1);
  return occupiedIn({x0, y0, z0}, {x1, y1, z1}).centers_m;
}

double ObstacleMap::resolution() const { return tree_->t.getResolution(); }

void ObstacleMap::write(std::ostream& out, const std::string& name) const {
  if (!tree_->t.write(out) || !out) throw Error(name + ": cannot write the octree");
}

ObstacleMap ObstacleMap::read(std::istream& in, const std::string& name) {
  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(in));
  auto* oc = dynamic_cast<octomap::OcTree*>(tree.get());
  if (!oc) throw Error(name + ": not an OctoMap OcTree (.ot) file");
  ObstacleMapOptions o;
  o.resolution_m = oc->getResolution();
  ObstacleMap m(o);
  m.tree_->t.swapContent(*oc);
  m.tree_->t.updateInnerOccupancy();  // occupiedInEach relies on inner nodes holding their children's maximum
  return m;
}

}  // namespace pomona::map
