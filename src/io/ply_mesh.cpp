#include "pomona/io/ply_mesh.hpp"

#include <cstring>
#include <limits>

#include "pomona/error.hpp"
#include "pomona/io/safe_output.hpp"

namespace pomona::io {

namespace {

void put(std::string& out, const void* p, size_t n) { out.append(static_cast<const char*>(p), n); }

bool littleEndian() {
  const std::uint16_t one = 1;
  std::uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

}  // namespace

std::string plyBytes(const PlyMesh& mesh) {
  if (!littleEndian()) throw Error("PLY export writes little-endian data and this machine is big-endian");
  if (mesh.comment.find_first_of("\r\n") != std::string::npos)
    throw Error("PLY comment must be one line (it holds a line break)");
  if (mesh.vertices.size() > static_cast<size_t>(std::numeric_limits<std::int32_t>::max()))
    throw Error("too many vertices for one PLY file (" + std::to_string(mesh.vertices.size()) + ")");
  const auto n = static_cast<std::int64_t>(mesh.vertices.size());
  for (const auto& t : mesh.faces)
    for (std::int32_t i : t)
      if (i < 0 || i >= n)
        throw Error("PLY face index " + std::to_string(i) + " is outside the " + std::to_string(n) + " vertices");
  std::string out = "ply\nformat binary_little_endian 1.0\n";
  if (!mesh.comment.empty()) out += "comment " + mesh.comment + "\n";
  out += "element vertex " + std::to_string(mesh.vertices.size()) +
         "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nproperty int frame\nelement face " +
         std::to_string(mesh.faces.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + mesh.vertices.size() * 19 + mesh.faces.size() * 13);
  for (const PlyVertex& p : mesh.vertices) {
    put(out, &p.x, 4), put(out, &p.y, 4), put(out, &p.z, 4);
    put(out, &p.red, 1), put(out, &p.green, 1), put(out, &p.blue, 1);
    put(out, &p.frame, 4);
  }
  const std::uint8_t three = 3;
  for (const auto& t : mesh.faces) put(out, &three, 1), put(out, t.data(), 12);
  return out;
}

void writePly(const std::string& path, const PlyMesh& mesh) {
  std::string bytes;
  try {
    bytes = plyBytes(mesh);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  writeTextFileAtomically(path, bytes, "the PLY file");
}

}  // namespace pomona::io
