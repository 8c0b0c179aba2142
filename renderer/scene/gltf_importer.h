// The glTF importer's own parts, shared by its files: the limits, the file-access sandbox
// tinygltf is given, the checks run on the document before tinygltf parses it, and the Importer
// that turns a parsed tinygltf::Model into a Scene (its steps live in gltf_accessors.cpp,
// gltf_material.cpp, gltf_nodes.cpp, gltf_primitives.cpp and gltf_animations.cpp).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "renderer/image/image.h"
#include "renderer/scene/gltf.h"
#include "renderer/scene/gltf_internal.h"

namespace arealight::gltf_detail {

// Refuse absurd files before they exhaust memory; real scenes for this renderer are far smaller.
inline constexpr std::size_t kMaxVertices = 50'000'000;
inline constexpr std::size_t kMaxIndices = 50'000'000;
inline constexpr std::size_t kMaxAccessorCount = 50'000'000;
inline constexpr std::size_t kMaxTextureMegabytes = 2048;
// Where a Draco primitive's indices accessor waits for the importer (see rewrite_for_tinygltf).
inline constexpr const char* kDracoIndices = "arealight_indices";

// The URI sandbox (gltf_uri.cpp). Every file access tinygltf makes is routed to the upload.
struct Context {
  const FileMap* files = nullptr;
  std::vector<std::string> refused;  // URIs asked for that are not in the upload
  std::map<int, Image> decoded;      // images tinygltf handed over (data: URIs)
  std::size_t texture_bytes = 0;
};

std::string percent_decode(const std::string& s);
bool is_data_uri(const std::string& uri);
// A URI may name only a file travelling with the document: relative, no scheme, no "..".
bool uri_is_relative_and_inside(const std::string& raw);
// Looks a URI up in the upload, as written or percent-decoded (tinygltf decodes before asking).
const std::vector<std::uint8_t>* find_file(const FileMap& files, const std::string& uri);
// Decodes an image, counting it against the scene's texture budget (kMaxTextureMegabytes).
bool decode_within_budget(Context& ctx, const std::uint8_t* data, std::size_t size, Image& out,
                          std::string& error);
// Gives `loader` file callbacks that read only ctx.files (noting each URI refused in
// ctx.refused) and an image loader that decodes data: images within the budget.
void route_file_access(tinygltf::TinyGLTF& loader, Context& ctx);

// The checks before tinygltf parses anything (gltf_preflight.cpp).
std::uint32_t read_u32(const std::uint8_t* p);
// Checks the GLB container before tinygltf sees it: tinygltf 2.7 lets a BIN chunk's payload run
// up to 8 bytes past the declared length. `length` is the header's total length.
bool check_glb(const std::uint8_t* data, std::size_t size, std::size_t& length, std::string& err);
// The JSON document (`size` bytes of text; `glb` when it is a GLB's JSON chunk, of a file of
// `input_size` bytes): its nesting depth, what tinygltf and the importer would allocate, and the
// image bufferViews' ranges.
bool preflight(const char* text, std::size_t size, bool glb, std::size_t input_size,
               std::string& err);
// What tinygltf 2.7 would refuse in compressed files, rewritten before it parses them:
// - a primitive whose indices accessor has no bufferView, which is how Draco primitives come
//   (their indices are in the payload): its "indices" moves into its KHR_draco_mesh_compression
//   object (as kDracoIndices);
// - EXT_meshopt_compression fallback buffers (no uri): a placeholder uri.
// A GLB is rebuilt around the new JSON with its BIN chunk unchanged. False when nothing changed.
// Runs after preflight (which bounds the JSON's nesting before anything parses it).
bool rewrite_for_tinygltf(const std::uint8_t* data, std::size_t size, bool glb, std::vector<std::uint8_t>& out);

// Small readers of tinygltf values, for the Importer's files.
inline const tinygltf::Value* find_ext(const tinygltf::ExtensionMap& m, const char* name) {
  auto it = m.find(name);
  return it == m.end() ? nullptr : &it->second;
}

inline bool value_number(const tinygltf::Value& obj, const char* key, double& out) {
  if (!obj.IsObject() || !obj.Has(key) || !obj.Get(key).IsNumber()) return false;
  out = obj.Get(key).GetNumberAsDouble();
  return std::isfinite(out);
}

inline std::size_t checked_sum(std::size_t a, std::size_t b) {
  return a > std::numeric_limits<std::size_t>::max() - b ? std::numeric_limits<std::size_t>::max()
                                                         : a + b;
}

inline std::string accessor_name(int index) { return "accessor " + std::to_string(index); }

// A primitive's per-vertex attributes as floats, each empty when the primitive has none.
struct PrimitiveAttributes {
  std::size_t count = 0;     // vertices: POSITION's count
  bool has_normals = false;  // it has a NORMAL attribute
  std::vector<float> pos, nrm, uv, uv1, color, tangent;
  int color_comps = 4;  // COLOR_0: RGB or RGBA
};

// Turns a parsed tinygltf::Model into a Scene: run() checks the extensions and image URIs,
// decodes EXT_meshopt_compression views, then builds materials (gltf_material.cpp), nodes and
// cameras (gltf_nodes.cpp) with their primitives (gltf_primitives.cpp), punctual lights
// (gltf_lights.cpp) and animations (gltf_animations.cpp). Accessors are read in gltf_accessors.cpp.
class Importer {
 public:
  Importer(const tinygltf::Model& model, Context& ctx, Scene& out, GltfResult& result)
      : m_(model), ctx_(ctx), scene_(out), result_(result) {}

  bool run();
  const std::string& error() const { return error_; }

 private:
  // A validated accessor: `base` null means all zeros (no bufferView, per the spec).
  struct View {
    const std::uint8_t* base = nullptr;
    std::size_t stride = 0;
    std::size_t count = 0;
    int comps = 0;
    int ctype = 0;
    int csize = 0;
    bool normalized = false;
  };

  bool fail(const std::string& msg) {
    error_ = msg;
    return false;
  }
  void warn(const std::string& msg) { result_.warnings.push_back(msg); }

  bool check_extensions();
  bool check_image_uris();
  bool build_nodes();
  // One node's transform, mesh, camera and children checked (its children's parent set).
  bool read_node(std::size_t i);
  bool compute_world_matrices();
  // in_scene_: the nodes of the scene shown.
  bool mark_scene_nodes();
  bool build_materials();
  bool dielectric_f0(const tinygltf::Material& gm, const std::string& where, float& out);
  bool read_specular_glossiness(const tinygltf::Value& sg, const std::string& where, Material& mat);
  bool read_metallic_roughness(const tinygltf::PbrMetallicRoughness& pbr, const std::string& where,
                               Material& mat);
  bool read_normal_occlusion(const tinygltf::Material& gm, const std::string& where, Material& mat);
  bool flatten_node(int node, const glm::mat4& world);
  bool flatten_primitive(int mesh, int prim_index, int node, const glm::mat4& world);
  // The attributes of a primitive that has a POSITION, each one's count checked against POSITION's.
  bool read_attributes(const tinygltf::Primitive& gp, const std::string& where, PrimitiveAttributes& a);
  // Its indices: its accessor's, or its Draco payload's (which also replaces the attributes the
  // payload holds), or 0..count-1; each checked against the vertex count.
  bool read_primitive_indices(const tinygltf::Primitive& gp, const std::string& where, PrimitiveAttributes& a,
                              std::vector<std::uint32_t>& idx);
  // Replaces a primitive's attribute arrays (targets[k] for the glTF attribute names[k], comps[k]
  // components, when the payload has it) and its indices with a Draco payload's.
  bool decode_draco_primitive(const tinygltf::Value& ext, const std::string& where, const tinygltf::Primitive& gp,
                              std::size_t vertex_count, std::vector<std::uint32_t>& indices,
                              std::vector<float>* const targets[6], const char* const names[6], const int comps[6]);
  bool build_camera(int node, const glm::mat4& world);
  bool build_animations();

  bool view_accessor(int index, const std::string& what, View& v);
  bool view_range(int bv_index, std::size_t offset, std::size_t stride, std::size_t count,
                  std::size_t elem, const std::string& what, const std::uint8_t*& base);
  bool read_floats(int index, const std::string& what, int want_comps, bool allow_int,
                   std::vector<float>& out, std::size_t& count);
  bool read_indices(int index, const std::string& what, std::vector<std::uint32_t>& out);
  bool texture(int gltf_texture, bool srgb, const std::string& where, int& out);
  // A textureInfo: its texture and its uv set and transform.
  bool texture_info(const tinygltf::TextureInfo& info, bool srgb, const std::string& where, int& out,
                    UvTransform& uv);
  bool image(int index, Image& out);

  const tinygltf::Model& m_;
  Context& ctx_;
  Scene& scene_;
  GltfResult& result_;
  std::string error_;
  std::vector<glm::mat4> world_;
  std::vector<bool> in_scene_;
  std::map<std::tuple<int, int, bool>, int> texture_map_;  // (image, sampler, srgb) -> texture
  std::map<int, std::vector<std::uint8_t>> decoded_views_;  // EXT_meshopt_compression bufferViews
  std::size_t input_size_ = 0;
 public:
  void set_input_size(std::size_t n) { input_size_ = n; }
 private:
  bool decode_meshopt_views();
};

}  // namespace arealight::gltf_detail
