#pragma once
// Conversions between Pomona's OrganizedCloud and PCL. Including this header needs PCL's
// headers (find_package(PCL) in the consuming project); nothing else in Pomona's public
// headers does.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "pomona/types.hpp"

namespace pomona::io {

pcl::PointCloud<pcl::PointXYZRGB> toPcl(const OrganizedCloud& cloud);
OrganizedCloud fromPcl(const pcl::PointCloud<pcl::PointXYZRGB>& cloud);

}  // namespace pomona::io
