#include "pomona/report/ply_export.hpp"

#include <cmath>

#include "pomona/error.hpp"
#include "pomona/io/ply_mesh.hpp"
#include "pomona/report/annotate.hpp"

namespace pomona::report {

namespace {

// A UV sphere: a pole, rings of `seg` vertices, the other pole; triangles between them, wound
// counter-clockwise seen from outside (normals point out).
void addSphere(const Eigen::Vector3d& c, double r, int seg, const std::array<std::uint8_t, 3>& bgr, int frame,
               std::vector<io::PlyVertex>& v, std::vector<std::array<std::int32_t, 3>>& f) {
  const int rings = seg / 2;
  const auto base = static_cast<std::int32_t>(v.size());
  auto add = [&](const Eigen::Vector3d& p) {
    v.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), bgr[2], bgr[1],
                 bgr[0], frame});
  };
  add(c + Eigen::Vector3d(0, 0, r));
  for (int i = 1; i < rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j < seg; ++j) {
      const double ph = 2 * M_PI * j / seg;
      add(c + r * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
    }
  }
  add(c - Eigen::Vector3d(0, 0, r));
  const std::int32_t south = static_cast<std::int32_t>(v.size()) - 1;
  auto ring = [&](int i, int j) { return base + 1 + (i - 1) * seg + (j % seg); };
  for (int j = 0; j < seg; ++j) f.push_back({base, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < seg; ++j) {
      f.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
      f.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
    }
  for (int j = 0; j < seg; ++j) f.push_back({south, ring(rings - 1, j + 1), ring(rings - 1, j)});
}

}  // namespace

bool PlyOptions::IsValid(std::string* why) const {
  if (sphere_segments >= 4 && sphere_segments <= 128 && cloud_stride >= 1 && cloud_stride <= 64) return true;
  if (why) *why = "PLY options: sphere segments must be in [4, 128] and the cloud stride in [1, 64]";
  return false;
}

void writeApplesPly(const std::string& path, const std::vector<io::FrameResult>& frames, const OrganizedCloud* cloud,
                    const PlyOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw Error(path + ": " + why);
  if (cloud && o.frame == PlyFrame::kBase)
    throw Error(path + ": a cloud is in its camera frame; it cannot go into a PLY of base-frame apples");
  io::PlyMesh mesh;
  mesh.comment = std::string("pomona fitted apples, metres, ") +
                 (o.frame == PlyFrame::kBase ? "arm base frame" : "camera optical frame (x right, y down, z forward)");
  std::vector<io::PlyVertex>& v = mesh.vertices;
  if (cloud)
    for (int y = 0; y < cloud->height; y += o.cloud_stride)
      for (int x = 0; x < cloud->width; x += o.cloud_stride) {
        const size_t i = cloud->index(x, y);
        if (!cloud->valid(i)) continue;
        const Eigen::Vector3f& p = cloud->xyz[i];
        v.push_back({p.x(), p.y(), p.z(), cloud->bgr[i][2], cloud->bgr[i][1], cloud->bgr[i][0], 0});
      }
  for (size_t k = 0; k < frames.size(); ++k)
    for (const Fruit& f : frames[k].fruits) {
      if (f.status != FruitStatus::ok || !f.center_m || !(f.radius_m > 0)) continue;
      const std::optional<Eigen::Vector3d>& c = o.frame == PlyFrame::kBase ? f.center_base_m : f.center_m;
      if (!c || !c->allFinite()) continue;
      if (v.size() > static_cast<size_t>(INT32_MAX) - 20000) throw Error(path + ": too many vertices for one PLY file");
      addSphere(*c, f.radius_m, o.sphere_segments, clusterColour(f.cluster), static_cast<int>(k), v, mesh.faces);
    }
  io::writePly(path, mesh);
}

}  // namespace pomona::report
