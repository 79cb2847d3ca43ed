// A minimal outside project: uses the installed headers and library.
#include <iostream>

#include <pomona/sim/camera_model.hpp>
#include <pomona/types.hpp>

int main() {
  const pomona::sim::CameraModel m = pomona::sim::cameraModel("realsense-d415");
  const Eigen::Vector2d px = m.intrinsics.project({0.1, -0.05, 1.0});
  std::cout << "consumer ok " << px.transpose() << "\n";
  return m.intrinsics.IsValid() ? 0 : 1;
}
