#include "pomona/io/pcl_adapter.hpp"

#include <limits>

namespace pomona::io {

pcl::PointCloud<pcl::PointXYZRGB> toPcl(const OrganizedCloud& cloud) {
  pcl::PointCloud<pcl::PointXYZRGB> pc(static_cast<std::uint32_t>(cloud.width),
                                       static_cast<std::uint32_t>(cloud.height));
  pc.is_dense = true;
  for (size_t i = 0; i < cloud.xyz.size(); ++i) {
    auto& p = pc[i];
    p.getVector3fMap() = cloud.xyz[i];
    if (!cloud.valid(i)) {
      const float nan = std::numeric_limits<float>::quiet_NaN();
      p.x = p.y = p.z = nan;
      pc.is_dense = false;
    }
    const auto& c = cloud.bgr[i];
    p.b = c[0];
    p.g = c[1];
    p.r = c[2];
    p.a = 255;
  }
  return pc;
}

OrganizedCloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGB>& pc) {
  OrganizedCloud out;
  out.width = static_cast<int>(pc.width);
  out.height = static_cast<int>(pc.height);
  out.xyz.resize(pc.size());
  out.bgr.resize(pc.size());
  for (size_t i = 0; i < pc.size(); ++i) {
    out.xyz[i] = pc[i].getVector3fMap();
    out.bgr[i] = {pc[i].b, pc[i].g, pc[i].r};
  }
  return out;
}

}  // namespace pomona::io
