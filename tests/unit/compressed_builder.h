// Compressed twins of small meshes, for tests: the same triangles as a plain glTF primitive and
// as a KHR_draco_mesh_compression one, encoded here by Debian's libdraco.
#pragma once

#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>

#include <cmath>
#include <vector>

#include "unit/gltf_builder.h"

namespace arealight::gltftest {

// A triangle soup: per corner a position, a normal and a uv.
struct Soup {
  std::vector<float> positions, normals, uvs;  // 3, 3, 2 per corner
  std::size_t corners() const { return positions.size() / 3; }
};

// An n x n grid of quads over [x0, x1] x [z0, z1] at y = 0, facing up, its height bumped by a
// smooth function so the normals vary.
inline Soup bumpy_grid(int n, float x0, float x1, float z0, float z1) {
  Soup s;
  auto height = [](float x, float z) { return 0.15f * std::sin(1.7f * x) * std::cos(1.3f * z); };
  auto corner = [&](int i, int j) {
    const float x = x0 + (x1 - x0) * float(i) / float(n), z = z1 - (z1 - z0) * float(j) / float(n);
    const float e = 1e-3f;
    const float dx = (height(x + e, z) - height(x - e, z)) / (2 * e);
    const float dz = (height(x, z + e) - height(x, z - e)) / (2 * e);
    const float len = std::sqrt(dx * dx + 1 + dz * dz);
    s.positions.insert(s.positions.end(), {x, height(x, z), z});
    s.normals.insert(s.normals.end(), {-dx / len, 1 / len, -dz / len});
    s.uvs.insert(s.uvs.end(), {float(i) / float(n), 1.0f - float(j) / float(n)});
  };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      corner(i, j), corner(i + 1, j), corner(i + 1, j + 1);
      corner(i, j), corner(i + 1, j + 1), corner(i, j + 1);
    }
  }
  return s;
}

// The soup as a plain primitive (one vertex per corner, no indices): its mesh index.
inline int add_plain(GltfBuilder& b, const Soup& s, int material = -1) {
  const int pos = b.add_floats(s.positions, "VEC3", 3);
  const int nrm = b.add_floats(s.normals, "VEC3", 3);
  const int uv = b.add_floats(s.uvs, "VEC2", 2);
  return b.add_mesh({{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}, -1, material);
}

// The soup Draco-encoded (lossless: no quantization) into a bufferView, as a
// KHR_draco_mesh_compression primitive: its mesh index. Declares the extension used and required.
inline int add_draco(GltfBuilder& b, const Soup& s, int material = -1) {
  const int faces = int(s.corners() / 3);
  draco::TriangleSoupMeshBuilder mb;
  mb.Start(faces);
  const int pa = mb.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  const int na = mb.AddAttribute(draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32);
  const int ta = mb.AddAttribute(draco::GeometryAttribute::TEX_COORD, 2, draco::DT_FLOAT32);
  for (int f = 0; f < faces; ++f) {
    const std::size_t c = std::size_t(f) * 3;
    mb.SetAttributeValuesForFace(pa, draco::FaceIndex(f), &s.positions[c * 3], &s.positions[(c + 1) * 3],
                                 &s.positions[(c + 2) * 3]);
    mb.SetAttributeValuesForFace(na, draco::FaceIndex(f), &s.normals[c * 3], &s.normals[(c + 1) * 3],
                                 &s.normals[(c + 2) * 3]);
    mb.SetAttributeValuesForFace(ta, draco::FaceIndex(f), &s.uvs[c * 2], &s.uvs[(c + 1) * 2], &s.uvs[(c + 2) * 2]);
  }
  std::unique_ptr<draco::Mesh> mesh = mb.Finalize();
  draco::Encoder enc;
  draco::EncoderBuffer out;
  if (!mesh || !enc.EncodeMeshToBuffer(*mesh, &out).ok()) return -1;
  const int view = b.add_view(out.data(), out.size());
  const std::size_t points = mesh->num_points();
  const int pos = b.add_accessor(-1, kFloat, points, "VEC3");
  const int nrm = b.add_accessor(-1, kFloat, points, "VEC3");
  const int uv = b.add_accessor(-1, kFloat, points, "VEC2");
  const int idx = b.add_accessor(-1, kUInt, std::size_t(mesh->num_faces()) * 3, "SCALAR");
  nlohmann::json p = {{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                      {"indices", idx},
                      {"extensions",
                       {{"KHR_draco_mesh_compression",
                         {{"bufferView", view},
                          {"attributes",
                           {{"POSITION", mesh->attribute(pa)->unique_id()},
                            {"NORMAL", mesh->attribute(na)->unique_id()},
                            {"TEXCOORD_0", mesh->attribute(ta)->unique_id()}}}}}}}};
  if (material >= 0) p["material"] = material;
  for (const char* k : {"extensionsUsed", "extensionsRequired"}) {
    if (!b.doc.contains(k)) b.doc[k] = nlohmann::json::array();
    b.doc[k].push_back("KHR_draco_mesh_compression");
  }
  return b.push("meshes", {{"primitives", {p}}});
}

}  // namespace arealight::gltftest
