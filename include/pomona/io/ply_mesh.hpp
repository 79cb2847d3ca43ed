#pragma once
// PLY meshes (binary little-endian) that CloudCompare and MeshLab open: vertices with float
// x y z, uchar red green blue and an int frame index, then triangle faces (list uchar int
// vertex_indices). The one place that knows the PLY byte layout; report/ply_export.hpp builds
// the fitted-apple mesh that goes into it.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace pomona::io {

struct PlyVertex {
  float x = 0, y = 0, z = 0;  // in the frame the comment names
  std::uint8_t red = 0, green = 0, blue = 0;
  std::int32_t frame = 0;  // which frame of a batch the vertex belongs to
};

struct PlyMesh {
  std::string comment;  // one header comment line (units, frame); no newline
  std::vector<PlyVertex> vertices;
  std::vector<std::array<std::int32_t, 3>> faces;  // indices into vertices (points no face uses are allowed)
};

// The file's bytes. Throws pomona::Error on a face index outside the vertices, a comment with
// a line break, more vertices than an int index reaches, or a big-endian machine.
std::string plyBytes(const PlyMesh& mesh);
// Writes plyBytes(mesh) through a temporary (io/safe_output.hpp); errors name the file.
void writePly(const std::string& path, const PlyMesh& mesh);

}  // namespace pomona::io
