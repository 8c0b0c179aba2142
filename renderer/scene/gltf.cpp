// glTF 2.0 import: the entry points, the extensions accepted, and the order of the Importer's
// steps. tinygltf is used header-only (its implementation is compiled here), with every file
// access routed to the caller's FileMap (gltf_uri.cpp) and images decoded by our own codec, so a
// hostile file can name no server path.
#include "renderer/scene/gltf.h"

#define TINYGLTF_IMPLEMENTATION
#include "renderer/scene/gltf_internal.h"

#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "renderer/scene/gltf_importer.h"

namespace arealight {

namespace gltf_detail {

namespace {

// The extensions this importer reads: a file may require these; any other it uses is ignored with
// a warning, and any other it requires is refused.
const std::set<std::string> kSupportedRequired = {
    "EXT_meshopt_compression",
    "EXT_texture_webp",
    "KHR_draco_mesh_compression",
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_pbrSpecularGlossiness",
    "KHR_materials_specular",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
};

}  // namespace

bool Importer::check_extensions() {
  for (const std::string& e : m_.extensionsUsed) {
    if (kSupportedRequired.count(e) == 0) {
      result_.ignored_extensions.push_back(e);
      warn("extension " + e + " is not supported; ignored");
    }
  }
  std::vector<std::string> unsupported;
  for (const std::string& e : m_.extensionsRequired) {
    if (kSupportedRequired.count(e) == 0) unsupported.push_back(e);
  }
  if (unsupported.empty()) return true;
  std::string list;
  for (const std::string& e : unsupported) list += (list.empty() ? "" : ", ") + e;
  return fail("unsupported required extension" + std::string(unsupported.size() > 1 ? "s" : "") +
              ": " + list);
}

bool Importer::run() {
  if (!(check_extensions() && check_image_uris() && decode_meshopt_views() && build_materials() &&
        build_nodes())) {
    return false;
  }
  std::string error;
  if (!gltf_detail::read_punctual_lights(m_, world_, in_scene_, scene_, result_.warnings, error)) {
    return fail(error);
  }
  return build_animations();
}

}  // namespace gltf_detail

namespace {

constexpr std::size_t kMaxInputBytes = std::size_t(2) << 30;  // tinygltf takes 32-bit lengths

void split_lines(const std::string& text, std::vector<std::string>& out) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) out.push_back(line);
  }
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s) {
    if (c == '\n') c = ';';
  }
  return s;
}

}  // namespace

using namespace gltf_detail;

GltfResult load_gltf(const std::uint8_t* data, std::size_t size, const FileMap& files,
                     const std::string& name, Scene& out) {
  GltfResult result;
  out = Scene{};
  out.name = name;
  auto failed = [&](const std::string& msg) {
    result.ok = false;
    result.error = name + ": " + msg;
    out = Scene{};
    return result;
  };
  if (data == nullptr || size == 0) return failed("empty file");
  if (size > kMaxInputBytes) return failed("file larger than 2 GiB");

  Context ctx;
  ctx.files = &files;
  tinygltf::TinyGLTF loader;
  route_file_access(loader, ctx);

  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  try {
    if (size >= 4 && std::memcmp(data, "glTF", 4) == 0) {
      std::size_t length = 0;
      std::string glb_err;
      if (!check_glb(data, size, length, glb_err) ||
          !preflight(reinterpret_cast<const char*>(data) + 20, read_u32(data + 12), true, size,
                     glb_err)) {
        return failed(glb_err);
      }
      std::vector<std::uint8_t> rewritten;
      if (rewrite_for_tinygltf(data, length, true, rewritten)) {
        ok = loader.LoadBinaryFromMemory(&model, &err, &warn, rewritten.data(), unsigned(rewritten.size()), "");
      } else {
        ok = loader.LoadBinaryFromMemory(&model, &err, &warn, data, unsigned(length), "");
      }
    } else {
      std::string pre_err;
      if (!preflight(reinterpret_cast<const char*>(data), size, false, size, pre_err)) {
        return failed(pre_err);
      }
      std::vector<std::uint8_t> rewritten;
      if (rewrite_for_tinygltf(data, size, false, rewritten)) {
        ok = loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(rewritten.data()),
                                        unsigned(rewritten.size()), "");
      } else {
        ok = loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(data),
                                        unsigned(size), "");
      }
    }
  } catch (const std::exception& e) {
    ok = false;
    err = std::string("malformed glTF (") + e.what() + ")";
  }
  split_lines(warn, result.warnings);
  if (!ctx.refused.empty()) {
    // The URI is all that is said: nothing about any file of that name is looked at or reported.
    return failed("buffer uri '" + ctx.refused.front() +
                  "' refused: only data: URIs and files of the same upload may be referenced");
  }
  if (!ok)
    return failed("invalid glTF: " + (err.empty() ? std::string("parse failed") : trim(err)));

  try {
    Importer importer(model, ctx, out, result);
    importer.set_input_size(size);
    if (!importer.run()) return failed(importer.error());
  } catch (const std::exception& e) {
    return failed(std::string("import failed (") + e.what() + ")");
  }
  out.finalize();
  result.ok = true;
  return result;
}

GltfResult load_gltf_file(const std::string& path, Scene& out) {
  namespace fs = std::filesystem;
  GltfResult result;
  std::vector<std::uint8_t> bytes;
  std::string error;
  if (!read_file_bytes(path, bytes, error)) {
    result.error = error;
    return result;
  }

  // Collect the URIs the document names, to read just those files from beside it.
  std::vector<std::string> uris;
  std::string json_text;
  if (bytes.size() >= 20 && std::memcmp(bytes.data(), "glTF", 4) == 0) {
    const std::size_t json_len = read_u32(bytes.data() + 12);
    if (json_len <= bytes.size() - 20) {
      json_text.assign(reinterpret_cast<const char*>(bytes.data() + 20), json_len);
    }
  } else {
    json_text.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  }
  const nlohmann::json doc = nlohmann::json::parse(json_text, nullptr, false);
  if (doc.is_object()) {
    for (const char* key : {"buffers", "images"}) {
      auto it = doc.find(key);
      if (it == doc.end() || !it->is_array()) continue;
      for (const auto& entry : *it) {
        if (!entry.is_object()) continue;
        auto u = entry.find("uri");
        if (u != entry.end() && u->is_string()) uris.push_back(u->get<std::string>());
      }
    }
  }

  FileMap files;
  std::error_code ec;
  const fs::path dir = fs::weakly_canonical(fs::absolute(fs::path(path), ec).parent_path(), ec);
  for (const std::string& uri : uris) {
    if (is_data_uri(uri) || !uri_is_relative_and_inside(uri) || files.count(uri)) continue;
    const fs::path file = fs::weakly_canonical(dir / percent_decode(uri), ec);
    // Symbolic links may not lead out of the folder either.
    const std::string rel = file.lexically_relative(dir).generic_string();
    if (ec || rel.empty() || rel == ".." || rel.rfind("../", 0) == 0) continue;
    std::vector<std::uint8_t> content;
    if (read_file_bytes(file.string(), content, error)) files[uri] = std::move(content);
  }
  const std::string name = fs::path(path).filename().string();
  return load_gltf(bytes.data(), bytes.size(), files, name, out);
}

}  // namespace arealight
