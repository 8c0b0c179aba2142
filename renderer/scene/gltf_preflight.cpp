// Checks on the file before tinygltf parses it (the GLB container, JSON nesting, what the
// document would allocate, image bufferViews), and the rewrite of what tinygltf 2.7 refuses in
// compressed files.
#include "renderer/scene/gltf_importer.h"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

#include "renderer/scene/json_depth.h"

namespace arealight::gltf_detail {

namespace {

// Zeros that accessors without a bufferView may describe: 1 MiB, or 16 bytes per input byte.
constexpr std::uint64_t kMinUnbackedBytes = std::uint64_t(1) << 20;
constexpr std::uint64_t kUnbackedPerInputByte = 16;
// Animation keys (as the importer stores them, every channel its own copy): 16 MiB, or 64 bytes
// per input byte.
constexpr std::uint64_t kMinAnimationKeyBytes = std::uint64_t(16) << 20;
constexpr std::uint64_t kKeyBytesPerInputByte = 64;

// A buffer EXT_meshopt_compression marks as a fallback: it has no data of its own (the compressed
// bufferViews that name it are decoded into their own bytes).
bool is_meshopt_fallback(const nlohmann::json& b) {
  if (!b.is_object() || b.contains("uri")) return false;
  auto e = b.find("extensions");
  if (e == b.end() || !e->is_object()) return false;
  auto m = e->find("EXT_meshopt_compression");
  return m != e->end() && m->is_object() && m->value("fallback", false) == true;
}

// Element count x components of accessor `index` as the importer expands it (floats), or 0 when
// it does not exist; `backed` says whether a bufferView holds its bytes.
std::uint64_t accessor_floats(const nlohmann::json& accessors, std::uint64_t index, bool& backed) {
  backed = false;
  if (index >= accessors.size() || !accessors[index].is_object()) return 0;
  const nlohmann::json& a = accessors[index];
  auto count = a.find("count");
  auto type = a.find("type");
  if (count == a.end() || !count->is_number_unsigned() || type == a.end() || !type->is_string())
    return 0;
  static const std::map<std::string, std::uint64_t> comps = {
      {"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4}, {"MAT2", 4}, {"MAT3", 9}, {"MAT4", 16}};
  auto c = comps.find(type->get<std::string>());
  if (c == comps.end()) return 0;
  backed = a.contains("bufferView");
  // Counts past the importer's limit are refused by it before anything is allocated.
  return std::min<std::uint64_t>(count->get<std::uint64_t>(), kMaxAccessorCount) * c->second;
}

// What tinygltf and the importer would allocate, counted from the document before either runs.
// Accessors without a bufferView are "count zeros": only as many as the file could plausibly
// describe are accepted. Animation channels each copy their sampler's keys, so they are counted
// per channel. A GLB's BIN chunk belongs to buffer 0 alone (tinygltf copies it into every buffer
// without a uri).
bool preflight_allocations(const nlohmann::json& doc, bool glb, std::size_t input_size,
                           std::string& err) {
  auto array = [&](const char* key) -> const nlohmann::json* {
    auto it = doc.find(key);
    return it != doc.end() && it->is_array() ? &*it : nullptr;
  };
  if (glb) {
    if (const nlohmann::json* buffers = array("buffers")) {
      for (std::size_t i = 1; i < buffers->size(); ++i) {
        const nlohmann::json& b = (*buffers)[i];
        if (b.is_object() && !b.contains("uri") && !is_meshopt_fallback(b)) {
          err = "buffer " + std::to_string(i) +
                ": has no uri; only buffer 0 of a GLB may use its BIN chunk";
          return false;
        }
      }
    }
  }
  const nlohmann::json* accessors = array("accessors");
  if (accessors == nullptr) return true;
  const std::uint64_t unbacked_cap =
      std::max<std::uint64_t>(kMinUnbackedBytes, std::uint64_t(input_size) * kUnbackedPerInputByte);
  std::uint64_t unbacked = 0;
  for (std::size_t i = 0; i < accessors->size(); ++i) {
    bool backed = false;
    const std::uint64_t floats = accessor_floats(*accessors, i, backed);
    if (backed) continue;
    unbacked += floats * sizeof(float);
    if (unbacked > unbacked_cap) {
      err = "accessor " + std::to_string(i) +
            ": accessors without a bufferView describe " + std::to_string(unbacked) +
            " bytes of zeros, more than the limit of " + std::to_string(unbacked_cap) +
            " for a file of " + std::to_string(input_size) + " bytes";
      return false;
    }
  }
  const std::uint64_t keys_cap = std::max<std::uint64_t>(
      kMinAnimationKeyBytes, std::uint64_t(input_size) * kKeyBytesPerInputByte);
  std::uint64_t keys = 0;
  if (const nlohmann::json* animations = array("animations")) {
    for (std::size_t ai = 0; ai < animations->size(); ++ai) {
      const nlohmann::json& an = (*animations)[ai];
      if (!an.is_object()) continue;
      auto ch = an.find("channels");
      auto sa = an.find("samplers");
      if (ch == an.end() || sa == an.end() || !ch->is_array() || !sa->is_array()) continue;
      for (const nlohmann::json& c : *ch) {
        if (!c.is_object()) continue;
        auto si = c.find("sampler");
        if (si == c.end() || !si->is_number_unsigned() || si->get<std::uint64_t>() >= sa->size())
          continue;
        const nlohmann::json& s = (*sa)[si->get<std::size_t>()];
        if (!s.is_object()) continue;
        for (const char* k : {"input", "output"}) {
          auto a = s.find(k);
          if (a == s.end() || !a->is_number_unsigned()) continue;
          bool backed = false;
          // Each value becomes a vec4 (16 bytes) and passes through a float copy first.
          keys += accessor_floats(*accessors, a->get<std::uint64_t>(), backed) * 8 * sizeof(float);
        }
        if (keys > keys_cap) {
          err = "animation " + std::to_string(ai) + ": its channels' keyframes need " +
                std::to_string(keys) + " bytes, more than the limit of " +
                std::to_string(keys_cap) + " for a file of " + std::to_string(input_size) +
                " bytes";
          return false;
        }
      }
    }
  }
  return true;
}

}  // namespace

std::uint32_t read_u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
         std::uint32_t(p[3]) << 24;
}

bool check_glb(const std::uint8_t* data, std::size_t size, std::size_t& length, std::string& err) {
  if (size < 20) {
    err = "GLB: truncated header (" + std::to_string(size) + " bytes)";
    return false;
  }
  const std::uint32_t version = read_u32(data + 4);
  length = read_u32(data + 8);
  if (version != 2) {
    err = "GLB: version " + std::to_string(version) + " is not 2";
    return false;
  }
  if (length > size) {
    err = "GLB: header length " + std::to_string(length) + " exceeds the data (" +
          std::to_string(size) + " bytes): truncated";
    return false;
  }
  const std::uint64_t json_len = read_u32(data + 12);
  if (read_u32(data + 16) != 0x4E4F534Au) {
    err = "GLB: first chunk is not JSON";
    return false;
  }
  if (json_len == 0 || 20 + json_len > length) {
    err = "GLB: JSON chunk length " + std::to_string(json_len) + " exceeds the file length " +
          std::to_string(length);
    return false;
  }
  const std::uint64_t bin_at = 20 + json_len;
  if (bin_at < length) {
    if (bin_at + 8 > length) {
      err = "GLB: truncated chunk header at byte " + std::to_string(bin_at);
      return false;
    }
    const std::uint64_t bin_len = read_u32(data + bin_at);
    if (bin_at + 8 + bin_len > length) {
      err = "GLB: BIN chunk length " + std::to_string(bin_len) + " exceeds the file length " +
            std::to_string(length);
      return false;
    }
  }
  return true;
}

// tinygltf takes a pointer into the buffer for an image's bufferView before any range check,
// so image views are checked here, on the JSON, before tinygltf parses it.
bool preflight(const char* text, std::size_t size, bool glb, std::size_t input_size,
               std::string& err) {
  // tinygltf parses extras and extensions by recursion: deep nesting would overflow the stack.
  if (json_depth(text, size) > kMaxJsonDepth) {
    err = "JSON nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels";
    return false;
  }
  const nlohmann::json doc = nlohmann::json::parse(text, text + size, nullptr, false);
  if (!doc.is_object()) return true;  // tinygltf reports the parse error
  if (!preflight_allocations(doc, glb, input_size, err)) return false;
  auto array = [&](const char* key) -> const nlohmann::json* {
    auto it = doc.find(key);
    return it != doc.end() && it->is_array() ? &*it : nullptr;
  };
  const nlohmann::json* images = array("images");
  const nlohmann::json* views = array("bufferViews");
  const nlohmann::json* buffers = array("buffers");
  if (images == nullptr || views == nullptr || buffers == nullptr) return true;
  auto unsigned_field = [](const nlohmann::json& o, const char* key, std::uint64_t& out) {
    auto it = o.find(key);
    if (it == o.end() || !it->is_number_unsigned()) return false;
    out = it->get<std::uint64_t>();
    return true;
  };
  for (std::size_t i = 0; i < images->size(); ++i) {
    const nlohmann::json& im = (*images)[i];
    std::uint64_t bv = 0, buf = 0, offset = 0, length = 0, buf_length = 0;
    if (!im.is_object() || !unsigned_field(im, "bufferView", bv) || bv >= views->size()) continue;
    const nlohmann::json& view = (*views)[bv];
    if (!view.is_object() || !unsigned_field(view, "buffer", buf) || buf >= buffers->size() ||
        !unsigned_field(view, "byteLength", length) || !(*buffers)[buf].is_object() ||
        !unsigned_field((*buffers)[buf], "byteLength", buf_length)) {
      continue;  // tinygltf refuses these itself
    }
    unsigned_field(view, "byteOffset", offset);
    if (length > buf_length || offset > buf_length - length) {
      err = "image " + std::to_string(i) + ": bufferView " + std::to_string(bv) + " (byteOffset " +
            std::to_string(offset) + " + byteLength " + std::to_string(length) +
            ") exceeds buffer " + std::to_string(buf) + " (" + std::to_string(buf_length) +
            " bytes)";
      return false;
    }
  }
  return true;
}

bool rewrite_for_tinygltf(const std::uint8_t* data, std::size_t size, bool glb, std::vector<std::uint8_t>& out) {
  const char* text = reinterpret_cast<const char*>(glb ? data + 20 : data);
  const std::size_t text_len = glb ? read_u32(data + 12) : size;
  nlohmann::json doc = nlohmann::json::parse(text, text + text_len, nullptr, false);
  if (!doc.is_object()) return false;
  bool moved = false;
  // EXT_meshopt_compression fallback buffers have no uri, which tinygltf refuses (or, in a GLB,
  // fills with the BIN chunk): give each a placeholder of three zero bytes.
  if (doc.contains("buffers") && doc["buffers"].is_array()) {
    for (nlohmann::json& b : doc["buffers"]) {
      if (!is_meshopt_fallback(b)) continue;
      b["uri"] = "data:application/octet-stream;base64,AAAA";
      b["byteLength"] = 3;
      moved = true;
    }
  }
  nlohmann::json no_meshes = nlohmann::json::array();
  nlohmann::json& meshes = doc.contains("meshes") && doc["meshes"].is_array() ? doc["meshes"] : no_meshes;
  for (nlohmann::json& mesh : meshes) {
    if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
    for (nlohmann::json& p : mesh["primitives"]) {
      if (!p.is_object() || !p.contains("indices") || !p.contains("extensions") || !p["extensions"].is_object())
        continue;
      nlohmann::json& ext = p["extensions"];
      auto d = ext.find("KHR_draco_mesh_compression");
      if (d == ext.end() || !d->is_object()) continue;
      (*d)[kDracoIndices] = p["indices"];
      p.erase("indices");
      moved = true;
    }
  }
  if (!moved) return false;
  std::string json = doc.dump();
  if (!glb) {
    out.assign(json.begin(), json.end());
    return true;
  }
  while (json.size() % 4) json.push_back(' ');
  const std::size_t bin_at = 20 + std::size_t(read_u32(data + 12));
  const std::size_t rest = size > bin_at ? size - bin_at : 0;  // the BIN chunk, header included
  const std::size_t total = 20 + json.size() + rest;
  out.assign(total, 0);
  auto put_u32 = [&](std::size_t at, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out[at + std::size_t(k)] = std::uint8_t(v >> (8 * k));
  };
  std::memcpy(out.data(), "glTF", 4);
  put_u32(4, 2);
  put_u32(8, std::uint32_t(total));
  put_u32(12, std::uint32_t(json.size()));
  put_u32(16, 0x4E4F534Au);
  std::memcpy(out.data() + 20, json.data(), json.size());
  if (rest) std::memcpy(out.data() + 20 + json.size(), data + bin_at, rest);
  return true;
}

}  // namespace arealight::gltf_detail
