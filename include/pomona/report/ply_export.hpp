#pragma once
// The fitted apples as a coloured PLY mesh (`pomona analyze --ply`; the byte layout is
// io/ply_mesh.hpp's) that CloudCompare and MeshLab open: binary little-endian, vertices (float x y z in metres, uchar
// red green blue, int frame = index of the frame in the results) and triangle faces (list uchar int vertex_indices).
// The cloud's points come first as vertices no face uses, then one sphere mesh per located apple in its cluster's
// colour (report/annotate.hpp's palette; grey = noise).
#include <string>
#include <vector>

#include "pomona/io/json.hpp"
#include "pomona/types.hpp"

namespace pomona::report {

enum class PlyFrame {
  kCamera,  // centres as center_m (each frame in its own camera frame)
  kBase,    // centres as center_base_m (fruits without one are left out); no cloud
};

struct PlyOptions {
  PlyFrame frame = PlyFrame::kCamera;
  int sphere_segments = 16;                        // around the axis; rings = segments / 2
  int cloud_stride = 1;                            // every stride-th pixel of the cloud in x and y
  bool IsValid(std::string* why = nullptr) const;  // segments in [4, 128], stride in [1, 64]
};

// Writes the file through a temporary. cloud (camera frame of frames[0], may be null) is refused
// with PlyFrame::kBase. Throws pomona::Error naming the file on a write failure or bad options.
void writeApplesPly(const std::string& path, const std::vector<io::FrameResult>& frames, const OrganizedCloud* cloud,
                    const PlyOptions& options = {});

}  // namespace pomona::report
