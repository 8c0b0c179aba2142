// Compressed twins of small meshes, for tests: the same triangles as a plain glTF primitive and
// as a KHR_draco_mesh_compression one, encoded here by Debian's libdraco.
#pragma once

#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>
#include <meshoptimizer.h>

#include <memory>
#include <string>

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

// The soup Draco-encoded (lossless: no quantization) by libdraco with `method` (edgebreaker or
// sequential); with `metadata`, the mesh and its POSITION carry metadata entries (one longer than
// 127 bytes, one nested). `ids` gets the POSITION, NORMAL and TEXCOORD_0 unique ids; `points`
// and `faces` the mesh's counts. Empty on failure.
struct DracoPayload {
  std::vector<std::uint8_t> bytes;
  std::uint32_t ids[3] = {0, 0, 0};
  std::size_t points = 0, faces = 0;
};
inline DracoPayload encode_draco(const Soup& s, int method = draco::MESH_EDGEBREAKER_ENCODING,
                                 bool metadata = false) {
  DracoPayload r;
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
  if (!mesh) return r;
  if (metadata) {
    auto geometry = std::make_unique<draco::GeometryMetadata>();
    geometry->AddEntryString("generator", std::string(300, 'g'));
    auto child = std::make_unique<draco::Metadata>();
    child->AddEntryInt("level", 3);
    geometry->AddSubMetadata("child", std::move(child));
    mesh->AddMetadata(std::move(geometry));
    auto att = std::make_unique<draco::AttributeMetadata>();
    att->AddEntryString("name", "position");
    mesh->AddAttributeMetadata(pa, std::move(att));
  }
  draco::Encoder enc;
  enc.SetEncodingMethod(method);
  draco::EncoderBuffer out;
  if (!enc.EncodeMeshToBuffer(*mesh, &out).ok()) return r;
  r.bytes.assign(reinterpret_cast<const std::uint8_t*>(out.data()),
                 reinterpret_cast<const std::uint8_t*>(out.data()) + out.size());
  r.ids[0] = mesh->attribute(pa)->unique_id();
  r.ids[1] = mesh->attribute(na)->unique_id();
  r.ids[2] = mesh->attribute(ta)->unique_id();
  r.points = mesh->num_points();
  r.faces = mesh->num_faces();
  return r;
}

// A Draco payload as a KHR_draco_mesh_compression primitive, with accessors for `points`
// vertices and `faces` triangles: its mesh index. Declares the extension used and required.
inline int add_draco_payload(GltfBuilder& b, const DracoPayload& d, int material = -1) {
  const int view = b.add_view(d.bytes.data(), d.bytes.size());
  const std::size_t points = d.points;
  const int pos = b.add_accessor(-1, kFloat, points, "VEC3");
  const int nrm = b.add_accessor(-1, kFloat, points, "VEC3");
  const int uv = b.add_accessor(-1, kFloat, points, "VEC2");
  const int idx = b.add_accessor(-1, kUInt, d.faces * 3, "SCALAR");
  nlohmann::json p = {{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                      {"indices", idx},
                      {"extensions",
                       {{"KHR_draco_mesh_compression",
                         {{"bufferView", view},
                          {"attributes", {{"POSITION", d.ids[0]}, {"NORMAL", d.ids[1]}, {"TEXCOORD_0", d.ids[2]}}}}}}}};
  if (material >= 0) p["material"] = material;
  for (const char* k : {"extensionsUsed", "extensionsRequired"}) {
    if (!b.doc.contains(k)) b.doc[k] = nlohmann::json::array();
    b.doc[k].push_back("KHR_draco_mesh_compression");
  }
  return b.push("meshes", {{"primitives", {p}}});
}

// The soup Draco-encoded (edgebreaker, lossless) as a KHR_draco_mesh_compression primitive.
inline int add_draco(GltfBuilder& b, const Soup& s, int material = -1) {
  const DracoPayload d = encode_draco(s);
  return d.bytes.empty() ? -1 : add_draco_payload(b, d, material);
}

// The soup as an EXT_meshopt_compression primitive: its attributes (mode ATTRIBUTES) and an index
// buffer (TRIANGLES, 32-bit) encoded by Debian's libmeshoptimizer into buffer 0, their decoded
// bufferViews on buffer 1, the fallback buffer (meshopt_glb adds it). Returns the mesh index.
inline int add_meshopt(GltfBuilder& b, const Soup& s, int material = -1) {
  const std::size_t n = s.corners();
  std::size_t fallback = 0;
  for (const auto& v : b.doc.value("bufferViews", nlohmann::json::array()))
    if (v["buffer"] == 1) fallback = std::max<std::size_t>(fallback, v["byteOffset"].get<std::size_t>() + v["byteLength"].get<std::size_t>());
  auto view = [&](const void* raw, std::size_t stride, std::size_t count, const char* mode) {
    std::vector<std::uint8_t> enc;
    if (std::string(mode) == "ATTRIBUTES") {
      enc.resize(meshopt_encodeVertexBufferBound(count, stride));
      enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), raw, count, stride));
    } else {
      enc.resize(meshopt_encodeIndexBufferBound(count, n));
      enc.resize(meshopt_encodeIndexBuffer(enc.data(), enc.size(), static_cast<const unsigned*>(raw), count));
    }
    const int compressed = b.add_view(enc.data(), enc.size());
    const nlohmann::json c = b.doc["bufferViews"][std::size_t(compressed)];
    // The compressed view stays (as buffer 0's bytes); the decoded view names it in its extension.
    nlohmann::json v = {{"buffer", 1}, {"byteOffset", fallback}, {"byteLength", count * stride},
                        {"extensions", {{"EXT_meshopt_compression",
                                         {{"buffer", 0}, {"byteOffset", c["byteOffset"]}, {"byteLength", c["byteLength"]},
                                          {"byteStride", stride}, {"count", count}, {"mode", mode}}}}}};
    if (std::string(mode) == "ATTRIBUTES") v["byteStride"] = stride;
    fallback += (count * stride + 3) / 4 * 4;
    return b.push("bufferViews", v);
  };
  std::vector<unsigned> idx(n);
  for (std::size_t i = 0; i < n; ++i) idx[i] = unsigned(i);
  const int pos = b.add_accessor(view(s.positions.data(), 12, n, "ATTRIBUTES"), kFloat, n, "VEC3");
  const int nrm = b.add_accessor(view(s.normals.data(), 12, n, "ATTRIBUTES"), kFloat, n, "VEC3");
  const int uv = b.add_accessor(view(s.uvs.data(), 8, n, "ATTRIBUTES"), kFloat, n, "VEC2");
  const int ix = b.add_accessor(view(idx.data(), 4, n, "TRIANGLES"), kUInt, n, "SCALAR");
  for (const char* k : {"extensionsUsed", "extensionsRequired"}) {
    if (!b.doc.contains(k)) b.doc[k] = nlohmann::json::array();
    b.doc[k].push_back("EXT_meshopt_compression");
  }
  return b.add_mesh({{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}, ix, material);
}

// A .glb of a builder that add_meshopt used: buffer 0 in the BIN chunk, buffer 1 the fallback.
inline std::vector<std::uint8_t> meshopt_glb(const GltfBuilder& b) {
  nlohmann::json d = b.finished_doc(false);
  std::size_t fallback = 0;
  for (const auto& v : d["bufferViews"])
    if (v["buffer"] == 1) fallback = std::max<std::size_t>(fallback, v["byteOffset"].get<std::size_t>() + v["byteLength"].get<std::size_t>());
  d["buffers"].push_back({{"byteLength", fallback}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  return GltfBuilder::make_glb(d.dump(), b.bin);
}

}  // namespace arealight::gltftest
