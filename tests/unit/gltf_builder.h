// Builds small glTF documents in code, for tests: one binary buffer, JSON edited freely.
#pragma once

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace arealight::gltftest {

inline constexpr int kByte = 5120;
inline constexpr int kUByte = 5121;
inline constexpr int kShort = 5122;
inline constexpr int kUShort = 5123;
inline constexpr int kUInt = 5125;
inline constexpr int kFloat = 5126;

inline std::string base64(const std::vector<std::uint8_t>& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t v = std::uint32_t(in[i]) << 16 | std::uint32_t(in[i + 1]) << 8 | in[i + 2];
    out += t[v >> 18 & 63], out += t[v >> 12 & 63], out += t[v >> 6 & 63], out += t[v & 63];
  }
  if (i + 1 == in.size()) {
    const std::uint32_t v = std::uint32_t(in[i]) << 16;
    out += t[v >> 18 & 63], out += t[v >> 12 & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const std::uint32_t v = std::uint32_t(in[i]) << 16 | std::uint32_t(in[i + 1]) << 8;
    out += t[v >> 18 & 63], out += t[v >> 12 & 63], out += t[v >> 6 & 63], out += '=';
  }
  return out;
}

struct GltfBuilder {
  nlohmann::json doc = {{"asset", {{"version", "2.0"}}}};
  std::vector<std::uint8_t> bin;

  int push(const char* key, nlohmann::json value) {
    doc[key].push_back(std::move(value));
    return int(doc[key].size()) - 1;
  }

  // Appends raw bytes as a new bufferView (4-byte aligned) and returns its index.
  int add_view(const void* data, std::size_t bytes, int stride = 0) {
    while (bin.size() % 4) bin.push_back(0);
    const std::size_t offset = bin.size();
    bin.resize(offset + bytes);
    std::memcpy(bin.data() + offset, data, bytes);
    nlohmann::json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
    if (stride) v["byteStride"] = stride;
    return push("bufferViews", v);
  }

  int add_accessor(int view, int ctype, std::size_t count, const char* type, std::size_t offset = 0,
                   bool normalized = false) {
    nlohmann::json a = {{"componentType", ctype}, {"count", count}, {"type", type}};
    if (view >= 0) a["bufferView"] = view;
    if (offset) a["byteOffset"] = offset;
    if (normalized) a["normalized"] = true;
    return push("accessors", a);
  }

  int add_floats(const std::vector<float>& v, const char* type, int comps) {
    const int view = add_view(v.data(), v.size() * sizeof(float));
    return add_accessor(view, kFloat, v.size() / std::size_t(comps), type);
  }
  int add_indices_u16(const std::vector<std::uint16_t>& v) {
    const int view = add_view(v.data(), v.size() * 2);
    return add_accessor(view, kUShort, v.size(), "SCALAR");
  }
  int add_indices_u32(const std::vector<std::uint32_t>& v) {
    const int view = add_view(v.data(), v.size() * 4);
    return add_accessor(view, kUInt, v.size(), "SCALAR");
  }

  // One primitive in a new mesh; `attributes` maps names to accessors.
  int add_mesh(nlohmann::json attributes, int indices = -1, int material = -1, int mode = -1) {
    nlohmann::json p = {{"attributes", std::move(attributes)}};
    if (indices >= 0) p["indices"] = indices;
    if (material >= 0) p["material"] = material;
    if (mode >= 0) p["mode"] = mode;
    return push("meshes", {{"primitives", {p}}});
  }

  int add_node(nlohmann::json node) { return push("nodes", std::move(node)); }

  void set_scene(const std::vector<int>& roots) {
    doc["scenes"] = nlohmann::json::array({{{"nodes", roots}}});
    doc["scene"] = 0;
  }

  // A unit quad in the z=0 plane facing +z (two triangles), with normals and uvs.
  int add_quad_mesh(int material = -1, bool normals = true) {
    const int pos = add_floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, "VEC3", 3);
    const int uv = add_floats({0, 1, 1, 1, 1, 0, 0, 0}, "VEC2", 2);
    nlohmann::json attr = {{"POSITION", pos}, {"TEXCOORD_0", uv}};
    if (normals) attr["NORMAL"] = add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
    const int idx = add_indices_u16({0, 1, 2, 0, 2, 3});
    return add_mesh(attr, idx, material);
  }

  nlohmann::json finished_doc(bool embedded) const {
    nlohmann::json d = doc;
    if (!bin.empty() || d.contains("bufferViews")) {
      nlohmann::json b = {{"byteLength", bin.size()}};
      if (embedded) b["uri"] = "data:application/octet-stream;base64," + base64(bin);
      d["buffers"] = nlohmann::json::array({b});
    }
    return d;
  }

  // A .gltf with its buffer as a data: URI.
  std::vector<std::uint8_t> gltf() const {
    const std::string s = finished_doc(true).dump();
    return {s.begin(), s.end()};
  }

  // A .glb with the buffer in its BIN chunk.
  std::vector<std::uint8_t> glb() const { return make_glb(finished_doc(false).dump(), bin); }

  static std::vector<std::uint8_t> make_glb(std::string json, std::vector<std::uint8_t> payload) {
    while (json.size() % 4) json.push_back(' ');
    while (payload.size() % 4) payload.push_back(0);
    const std::size_t total = 12 + 8 + json.size() + (payload.empty() ? 0 : 8 + payload.size());
    // Sized once and filled with memcpy: GCC 12 misreads vector inserts here as overflows.
    std::vector<std::uint8_t> out(total);
    std::size_t at = 0;
    auto put = [&](const void* src, std::size_t n) {
      std::memcpy(out.data() + at, src, n);
      at += n;
    };
    auto u32 = [&](std::uint32_t v) {
      const std::uint8_t b[4] = {std::uint8_t(v), std::uint8_t(v >> 8), std::uint8_t(v >> 16),
                                 std::uint8_t(v >> 24)};
      put(b, 4);
    };
    put("glTF", 4);
    u32(2);
    u32(std::uint32_t(total));
    u32(std::uint32_t(json.size()));
    u32(0x4E4F534A);
    put(json.data(), json.size());
    if (!payload.empty()) {
      u32(std::uint32_t(payload.size()));
      u32(0x004E4942);
      put(payload.data(), payload.size());
    }
    return out;
  }
};

}  // namespace arealight::gltftest
