#pragma once
// The simulator's scene directory (what `pomona synth` writes): a frame directory plus its
// ground truth. truth.json holds every apple (centre and radius in the camera's optical frame,
// metres; visible box; variety), branch and leaf of the scene; labels.png what each pixel shows.
#include <string>
#include <vector>

#include "pomona/sim/render.hpp"
#include "pomona/sim/scene.hpp"

namespace pomona::io {

// Writes DIR/{color.png, depth.png, intrinsics.yaml, cloud.pcd, truth.json, labels.png,
// detections.json}; detections.json holds the truth boxes of apples with at least 20 visible
// pixels. Each file through a temporary in DIR, renamed.
void writeSceneDir(const std::string& dir, const sim::Scene& scene, const sim::CameraModel& camera,
                   const sim::Rendered& r);

// The apples of a truth.json written by writeSceneDir. Throws pomona::Error naming the file.
std::vector<sim::AppleTruth> readTruthJson(const std::string& path);

}  // namespace pomona::io
