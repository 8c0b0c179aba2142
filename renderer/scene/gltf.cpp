// glTF 2.0 import. tinygltf is used header-only here, with every file access routed to the
// caller's FileMap and images decoded by our own codec, so a hostile file can name no server path.
#include "renderer/scene/gltf.h"

#define TINYGLTF_IMPLEMENTATION
#include "renderer/scene/gltf_internal.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>

#include "renderer/image/image.h"
#include "renderer/scene/json_depth.h"

namespace arealight {

namespace {

// Refuse absurd files before they exhaust memory; real scenes for this renderer are far smaller.
constexpr std::size_t kMaxVertices = 50'000'000;
constexpr std::size_t kMaxIndices = 50'000'000;
constexpr std::size_t kMaxAccessorCount = 50'000'000;
constexpr std::size_t kMaxTextureMegabytes = 2048;
constexpr std::size_t kMaxInputBytes = std::size_t(2) << 30;  // tinygltf takes 32-bit lengths
// Zeros that accessors without a bufferView may describe: 1 MiB, or 16 bytes per input byte.
constexpr std::uint64_t kMinUnbackedBytes = std::uint64_t(1) << 20;
constexpr std::uint64_t kUnbackedPerInputByte = 16;
// Animation keys (as the importer stores them, every channel its own copy): 16 MiB, or 64 bytes
// per input byte.
constexpr std::uint64_t kMinAnimationKeyBytes = std::uint64_t(16) << 20;
constexpr std::uint64_t kKeyBytesPerInputByte = 64;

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

// Where a Draco primitive's indices accessor waits for the importer (see rewrite_for_tinygltf).
constexpr const char* kDracoIndices = "arealight_indices";

std::string percent_decode(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out.push_back(char(hex(s[i + 1]) * 16 + hex(s[i + 2])));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

bool is_data_uri(const std::string& uri) { return uri.rfind("data:", 0) == 0; }

// A URI may name only a file travelling with the document: relative, no scheme, no "..".
bool uri_is_relative_and_inside(const std::string& raw) {
  const std::string uri = percent_decode(raw);
  if (uri.empty()) return false;
  if (uri.find('\0') != std::string::npos || uri.find('\\') != std::string::npos) return false;
  if (uri[0] == '/') return false;
  const std::size_t colon = uri.find(':');
  if (colon != std::string::npos && colon < uri.find('/')) return false;  // a scheme
  std::size_t start = 0;
  while (start <= uri.size()) {
    std::size_t end = uri.find('/', start);
    if (end == std::string::npos) end = uri.size();
    if (uri.compare(start, end - start, "..") == 0 && end - start == 2) return false;
    start = end + 1;
  }
  return true;
}

// Looks a URI up in the upload, as written or percent-decoded (tinygltf decodes before asking).
const std::vector<std::uint8_t>* find_file(const FileMap& files, const std::string& uri) {
  auto it = files.find(uri);
  if (it != files.end()) return &it->second;
  const std::string decoded = percent_decode(uri);
  for (const auto& [key, bytes] : files) {
    if (key == decoded || percent_decode(key) == decoded) return &bytes;
  }
  return nullptr;
}

struct Context {
  const FileMap* files = nullptr;
  std::vector<std::string> refused;  // URIs asked for that are not in the upload
  std::map<int, Image> decoded;      // images tinygltf handed over (data: URIs)
  std::size_t texture_bytes = 0;
};

void note_refused(Context& ctx, std::string path) {
  // tinygltf retries each miss as "./<uri>": report the URI once, as written.
  if (path.rfind("./", 0) == 0) path = path.substr(2);
  if (std::find(ctx.refused.begin(), ctx.refused.end(), path) == ctx.refused.end()) {
    ctx.refused.push_back(path);
  }
}

bool fs_file_exists(const std::string& path, void* user) {
  auto& ctx = *static_cast<Context*>(user);
  if (path.rfind("./", 0) == 0) return false;  // only the URI as written counts
  if (uri_is_relative_and_inside(path) && find_file(*ctx.files, path) != nullptr) return true;
  note_refused(ctx, path);
  return false;
}

std::string fs_expand(const std::string& path, void*) { return path; }

bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path,
             void* user) {
  auto& ctx = *static_cast<Context*>(user);
  const std::vector<std::uint8_t>* f =
      uri_is_relative_and_inside(path) ? find_file(*ctx.files, path) : nullptr;
  if (f == nullptr) {
    note_refused(ctx, path);
    if (err) *err += "not part of the upload";
    return false;
  }
  out->assign(f->begin(), f->end());
  return true;
}

bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is not allowed";
  return false;
}

bool decode_within_budget(Context& ctx, const std::uint8_t* data, std::size_t size, Image& out,
                          std::string& error) {
  DecodeLimits limits;
  const std::size_t used_mb = ctx.texture_bytes >> 20;
  limits.max_megabytes = int(
      std::min<std::size_t>(std::size_t(limits.max_megabytes),
                            used_mb >= kMaxTextureMegabytes ? 0 : kMaxTextureMegabytes - used_mb));
  if (!decode_image(data, size, out, error, limits)) return false;
  ctx.texture_bytes += out.rgba8.size() + out.rgba32f.size() * sizeof(float);
  return true;
}

bool image_loader(tinygltf::Image* image, const int index, std::string* err, std::string*, int, int,
                  const unsigned char* bytes, int size, void* user) {
  // Images in bufferViews are decoded later, after their ranges are checked: tinygltf hands
  // over a pointer into the buffer without checking that the view fits.
  if (image->bufferView >= 0) return true;
  auto& ctx = *static_cast<Context*>(user);
  Image decoded;
  std::string error;
  if (size <= 0 || !decode_within_budget(ctx, bytes, std::size_t(size), decoded, error)) {
    if (err) *err += "image " + std::to_string(index) + ": " + (size <= 0 ? "empty" : error);
    return false;
  }
  ctx.decoded[index] = std::move(decoded);
  return true;
}

const tinygltf::Value* find_ext(const tinygltf::ExtensionMap& m, const char* name) {
  auto it = m.find(name);
  return it == m.end() ? nullptr : &it->second;
}

bool value_number(const tinygltf::Value& obj, const char* key, double& out) {
  if (!obj.IsObject() || !obj.Has(key) || !obj.Get(key).IsNumber()) return false;
  out = obj.Get(key).GetNumberAsDouble();
  return std::isfinite(out);
}

std::size_t checked_sum(std::size_t a, std::size_t b) {
  return a > std::numeric_limits<std::size_t>::max() - b ? std::numeric_limits<std::size_t>::max()
                                                         : a + b;
}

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
  bool build_materials();
  bool dielectric_f0(const tinygltf::Material& gm, const std::string& where, float& out);
  bool flatten_node(int node, const glm::mat4& world);
  bool flatten_primitive(int mesh, int prim_index, int node, const glm::mat4& world);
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

std::string accessor_name(int index) { return "accessor " + std::to_string(index); }

bool Importer::view_range(int bv_index, std::size_t offset, std::size_t stride, std::size_t count,
                          std::size_t elem, const std::string& what, const std::uint8_t*& base) {
  if (bv_index < 0 || std::size_t(bv_index) >= m_.bufferViews.size()) {
    return fail(what + ": bufferView " + std::to_string(bv_index) + " does not exist (" +
                std::to_string(m_.bufferViews.size()) + " bufferViews)");
  }
  const tinygltf::BufferView& bv = m_.bufferViews[std::size_t(bv_index)];
  const std::string bv_name = "bufferView " + std::to_string(bv_index);
  if (bv.buffer < 0 || std::size_t(bv.buffer) >= m_.buffers.size()) {
    return fail(bv_name + ": buffer " + std::to_string(bv.buffer) + " does not exist (" +
                std::to_string(m_.buffers.size()) + " buffers)");
  }
  // A view EXT_meshopt_compression decoded holds its own bytes; any other lies in its buffer.
  const std::uint8_t* view_base = nullptr;
  if (auto dv = decoded_views_.find(bv_index); dv != decoded_views_.end()) {
    view_base = dv->second.data();
  } else {
    const std::size_t buf_size = m_.buffers[std::size_t(bv.buffer)].data.size();
    if (bv.byteLength > buf_size || bv.byteOffset > buf_size - bv.byteLength) {
      return fail(bv_name + ": byteOffset " + std::to_string(bv.byteOffset) + " + byteLength " +
                  std::to_string(bv.byteLength) + " exceeds buffer " + std::to_string(bv.buffer) +
                  " (" + std::to_string(buf_size) + " bytes)");
    }
    view_base = m_.buffers[std::size_t(bv.buffer)].data.data() + bv.byteOffset;
  }
  if (count == 0) {
    base = view_base;
    return true;
  }
  // count and stride are bounded by the callers, so this product cannot overflow 64 bits.
  const std::size_t span = (count - 1) * stride + elem;
  if (offset > bv.byteLength || span > bv.byteLength - offset) {
    return fail(what + ": byteOffset " + std::to_string(offset) + " + count " +
                std::to_string(count) + " x stride " + std::to_string(stride) + " exceeds " +
                bv_name + " (" + std::to_string(bv.byteLength) + " bytes)");
  }
  base = view_base + offset;
  return true;
}

bool Importer::view_accessor(int index, const std::string& what, View& v) {
  if (index < 0 || std::size_t(index) >= m_.accessors.size()) {
    return fail(what + ": accessor " + std::to_string(index) + " does not exist (" +
                std::to_string(m_.accessors.size()) + " accessors)");
  }
  const tinygltf::Accessor& a = m_.accessors[std::size_t(index)];
  const std::string an = accessor_name(index) + " (" + what + ")";
  v.comps = tinygltf::GetNumComponentsInType(std::uint32_t(a.type));
  v.csize = tinygltf::GetComponentSizeInBytes(std::uint32_t(a.componentType));
  v.ctype = a.componentType;
  v.normalized = a.normalized;
  if (v.comps <= 0) return fail(an + ": unknown type " + std::to_string(a.type));
  if (v.csize <= 0 || a.componentType == TINYGLTF_COMPONENT_TYPE_DOUBLE) {
    return fail(an + ": unknown componentType " + std::to_string(a.componentType));
  }
  if (a.count > kMaxAccessorCount) {
    return fail(an + ": count " + std::to_string(a.count) + " exceeds the limit of " +
                std::to_string(kMaxAccessorCount));
  }
  v.count = a.count;
  const std::size_t elem = std::size_t(v.comps) * std::size_t(v.csize);
  if (a.bufferView < 0) {
    v.base = nullptr;
    v.stride = elem;
    return true;
  }
  if (std::size_t(a.bufferView) < m_.bufferViews.size()) {
    const std::size_t bs = m_.bufferViews[std::size_t(a.bufferView)].byteStride;
    if (bs != 0 && (bs < elem || bs > 252)) {
      return fail(an + ": bufferView " + std::to_string(a.bufferView) + " byteStride " +
                  std::to_string(bs) + " is invalid for elements of " + std::to_string(elem) +
                  " bytes");
    }
    v.stride = bs != 0 ? bs : elem;
  }
  return view_range(a.bufferView, a.byteOffset, v.stride, v.count, elem, an, v.base);
}

// Reads one component, mapping normalized integers to [0,1] or [-1,1] as the spec defines.
float read_component(const std::uint8_t* p, int ctype, bool normalized) {
  switch (ctype) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const auto c = static_cast<std::int8_t>(*p);
      return normalized ? std::max(float(c) / 127.0f, -1.0f) : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? float(*p) / 255.0f : float(*p);
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      std::int16_t c;
      std::memcpy(&c, p, 2);
      return normalized ? std::max(float(c) / 32767.0f, -1.0f) : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      std::uint16_t c;
      std::memcpy(&c, p, 2);
      return normalized ? float(c) / 65535.0f : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      std::int32_t c;
      std::memcpy(&c, p, 4);
      return normalized ? std::max(float(double(c) / 2147483647.0), -1.0f) : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      std::uint32_t c;
      std::memcpy(&c, p, 4);
      return normalized ? float(double(c) / 4294967295.0) : float(c);
    }
    default:
      return 0.0f;
  }
}

std::uint64_t read_unsigned(const std::uint8_t* p, int csize) {
  if (csize == 1) return *p;
  if (csize == 2) {
    std::uint16_t v;
    std::memcpy(&v, p, 2);
    return v;
  }
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

bool Importer::read_floats(int index, const std::string& what, int want_comps, bool allow_int,
                           std::vector<float>& out, std::size_t& count) {
  View v;
  if (!view_accessor(index, what, v)) return false;
  const std::string an = accessor_name(index) + " (" + what + ")";
  if (v.comps != want_comps) {
    return fail(an + ": has " + std::to_string(v.comps) + " components, expected " +
                std::to_string(want_comps));
  }
  const bool is_float = v.ctype == TINYGLTF_COMPONENT_TYPE_FLOAT;
  const bool small_int = v.csize <= 2;
  if (!is_float && !(allow_int && small_int)) {
    return fail(an + ": componentType " + std::to_string(v.ctype) + " is not allowed here");
  }
  count = v.count;
  out.assign(v.count * std::size_t(v.comps), 0.0f);
  if (v.base != nullptr) {
    for (std::size_t i = 0; i < v.count; ++i) {
      const std::uint8_t* e = v.base + i * v.stride;
      for (int c = 0; c < v.comps; ++c) {
        out[i * std::size_t(v.comps) + std::size_t(c)] =
            read_component(e + std::size_t(c) * std::size_t(v.csize), v.ctype, v.normalized);
      }
    }
  }
  const tinygltf::Accessor& a = m_.accessors[std::size_t(index)];
  if (a.sparse.isSparse) {
    const int n = a.sparse.count;
    if (n <= 0 || std::size_t(n) > v.count) {
      return fail(an + ": sparse count " + std::to_string(n) + " must be in [1, " +
                  std::to_string(v.count) + "]");
    }
    const int ictype = a.sparse.indices.componentType;
    if (ictype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        ictype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        ictype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      return fail(an + ": sparse indices componentType " + std::to_string(ictype) +
                  " is not an unsigned integer type");
    }
    if (a.sparse.indices.byteOffset < 0 || a.sparse.values.byteOffset < 0) {
      return fail(an + ": sparse byteOffset is negative");
    }
    const int isize = tinygltf::GetComponentSizeInBytes(std::uint32_t(ictype));
    const std::size_t elem = std::size_t(v.comps) * std::size_t(v.csize);
    const std::uint8_t* ibase = nullptr;
    const std::uint8_t* vbase = nullptr;
    if (!view_range(a.sparse.indices.bufferView, std::size_t(a.sparse.indices.byteOffset),
                    std::size_t(isize), std::size_t(n), std::size_t(isize), an + " sparse indices",
                    ibase) ||
        !view_range(a.sparse.values.bufferView, std::size_t(a.sparse.values.byteOffset), elem,
                    std::size_t(n), elem, an + " sparse values", vbase)) {
      return false;
    }
    for (std::size_t k = 0; k < std::size_t(n); ++k) {
      const std::uint64_t target = read_unsigned(ibase + k * std::size_t(isize), isize);
      if (target >= v.count) {
        return fail(an + ": sparse index " + std::to_string(target) + " out of range (count " +
                    std::to_string(v.count) + ")");
      }
      for (int c = 0; c < v.comps; ++c) {
        out[target * std::size_t(v.comps) + std::size_t(c)] = read_component(
            vbase + k * elem + std::size_t(c) * std::size_t(v.csize), v.ctype, v.normalized);
      }
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!std::isfinite(out[i])) {
      return fail(an + ": element " + std::to_string(i / std::size_t(v.comps)) +
                  " is not a finite number");
    }
  }
  return true;
}

bool Importer::read_indices(int index, const std::string& what, std::vector<std::uint32_t>& out) {
  View v;
  if (!view_accessor(index, what, v)) return false;
  const std::string an = accessor_name(index) + " (" + what + ")";
  if (v.comps != 1) return fail(an + ": indices must be SCALAR");
  if (v.ctype == TINYGLTF_COMPONENT_TYPE_FLOAT) return fail(an + ": indices must be integers");
  if (m_.accessors[std::size_t(index)].sparse.isSparse) {
    return fail(an + ": sparse index accessors are not supported");
  }
  const bool is_signed = v.ctype == TINYGLTF_COMPONENT_TYPE_BYTE ||
                         v.ctype == TINYGLTF_COMPONENT_TYPE_SHORT ||
                         v.ctype == TINYGLTF_COMPONENT_TYPE_INT;
  out.assign(v.count, 0);
  if (v.base == nullptr) return true;
  for (std::size_t i = 0; i < v.count; ++i) {
    std::uint64_t u = read_unsigned(v.base + i * v.stride, v.csize);
    if (is_signed) {
      const std::uint64_t sign_bit = std::uint64_t(1) << (8 * v.csize - 1);
      if (u & sign_bit) return fail(an + ": index " + std::to_string(i) + " is negative");
    }
    out[i] = std::uint32_t(u);
  }
  return true;
}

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

bool Importer::check_image_uris() {
  for (std::size_t i = 0; i < m_.images.size(); ++i) {
    const tinygltf::Image& im = m_.images[i];
    if (im.bufferView >= 0 || ctx_.decoded.count(int(i)) || im.uri.empty()) continue;
    if (is_data_uri(im.uri)) continue;
    if (!uri_is_relative_and_inside(im.uri) || find_file(*ctx_.files, im.uri) == nullptr) {
      return fail("image " + std::to_string(i) + ": uri '" + im.uri +
                  "' refused: only data: URIs and files of the same upload may be referenced");
    }
  }
  return true;
}

bool Importer::image(int index, Image& out) {
  const std::string where = "image " + std::to_string(index);
  if (index < 0 || std::size_t(index) >= m_.images.size()) {
    return fail(where + " does not exist (" + std::to_string(m_.images.size()) + " images)");
  }
  auto it = ctx_.decoded.find(index);
  if (it != ctx_.decoded.end()) {
    out = it->second;
    return true;
  }
  const tinygltf::Image& im = m_.images[std::size_t(index)];
  std::string error;
  if (im.bufferView >= 0) {
    const tinygltf::BufferView* bv = std::size_t(im.bufferView) < m_.bufferViews.size()
                                         ? &m_.bufferViews[std::size_t(im.bufferView)]
                                         : nullptr;
    const std::uint8_t* base = nullptr;
    const std::size_t len = bv ? bv->byteLength : 0;
    if (!view_range(im.bufferView, 0, 1, len, 1, where, base)) return false;
    if (!decode_within_budget(ctx_, base, len, out, error)) return fail(where + ": " + error);
  } else {
    const std::vector<std::uint8_t>* f =
        uri_is_relative_and_inside(im.uri) ? find_file(*ctx_.files, im.uri) : nullptr;
    if (f == nullptr) {
      return fail(where + ": uri '" + im.uri +
                  "' refused: only data: URIs and files of the same upload may be referenced");
    }
    if (!decode_within_budget(ctx_, f->data(), f->size(), out, error)) {
      return fail(where + " ('" + im.uri + "'): " + error);
    }
  }
  ctx_.decoded[index] = out;  // a second use (sRGB and linear) decodes once
  return true;
}

bool Importer::texture_info(const tinygltf::TextureInfo& info, bool srgb, const std::string& where,
                            int& out, UvTransform& uv) {
  out = -1;
  if (info.index < 0) return true;
  std::string error;
  if (!gltf_detail::read_uv_transform(info.extensions, info.texCoord, where, uv, error)) return fail(error);
  return texture(info.index, srgb, where, out);
}

bool Importer::texture(int gltf_texture, bool srgb, const std::string& where, int& out) {
  out = -1;
  if (gltf_texture < 0) return true;
  if (std::size_t(gltf_texture) >= m_.textures.size()) {
    return fail(where + ": texture " + std::to_string(gltf_texture) + " does not exist (" +
                std::to_string(m_.textures.size()) + " textures)");
  }
  const tinygltf::Texture& gt = m_.textures[std::size_t(gltf_texture)];
  int source = gt.source;
  // EXT_texture_webp names the WebP image to prefer (its source may be the only one).
  if (const tinygltf::Value* webp = find_ext(gt.extensions, "EXT_texture_webp")) {
    double ws = -1;
    if (!value_number(*webp, "source", ws) || ws < 0 || ws >= double(m_.images.size())) {
      return fail(where + ": texture " + std::to_string(gltf_texture) + ": EXT_texture_webp has no valid source");
    }
    source = int(ws);
  }
  if (source < 0) {
    if (gt.extensions.count("KHR_texture_basisu")) {
      warn(where + ": texture " + std::to_string(gltf_texture) +
           " is KTX2 (KHR_texture_basisu), which is not read; the texture is skipped");
    } else {
      warn(where + ": texture " + std::to_string(gltf_texture) + " has no image we can read");
    }
    return true;
  }
  const int sampler = gt.sampler >= 0 && std::size_t(gt.sampler) < m_.samplers.size() ? gt.sampler : -1;
  auto key = std::make_tuple(source, sampler, srgb);
  auto it = texture_map_.find(key);
  if (it != texture_map_.end()) {
    out = it->second;
    return true;
  }
  Texture t;
  if (!image(source, t.image)) return false;
  const tinygltf::Image& im = m_.images[std::size_t(source)];
  t.name = !im.name.empty()                          ? im.name
           : !im.uri.empty() && !is_data_uri(im.uri) ? im.uri
                                                     : "image" + std::to_string(source);
  t.srgb = srgb;
  // The sampler's wrap modes and filters (glTF's defaults: repeat, trilinear).
  if (sampler >= 0) gltf_detail::apply_sampler(m_.samplers[std::size_t(sampler)], t);
  out = int(scene_.textures.size());
  scene_.textures.push_back(std::move(t));
  texture_map_[key] = out;
  return true;
}

// The dielectric specular level: ((ior - 1) / (ior + 1))^2 (KHR_materials_ior, ior 1.5 by default)
// times specularFactor and the mean of specularColorFactor (KHR_materials_specular), at most 1.
// Their textures are not read (a warning says so).
bool Importer::dielectric_f0(const tinygltf::Material& gm, const std::string& where, float& out) {
  double ior = 1.5, factor = 1.0;
  if (const tinygltf::Value* e = find_ext(gm.extensions, "KHR_materials_ior")) {
    value_number(*e, "ior", ior);
    if (!std::isfinite(ior) || (ior < 1.0 && ior != 0.0) || ior > 1e6) return fail(where + ": ior must be 0 or >= 1");
  }
  // ior 0 is the extension's spelling of "no refraction, full specular" (F0 of 1).
  const double r = ior == 0.0 ? 1.0 : (ior - 1.0) / (ior + 1.0);
  if (const tinygltf::Value* e = find_ext(gm.extensions, "KHR_materials_specular")) {
    value_number(*e, "specularFactor", factor);
    if (e->IsObject() && e->Has("specularColorFactor")) {
      const tinygltf::Value& c = e->Get("specularColorFactor");
      if (!c.IsArray() || c.ArrayLen() != 3) return fail(where + ": specularColorFactor must have 3 numbers");
      double sum = 0.0;
      for (int k = 0; k < 3; ++k) sum += c.Get(k).IsNumber() ? c.Get(k).GetNumberAsDouble() : 1.0;
      factor *= sum / 3.0;
    }
    if (e->IsObject() && (e->Has("specularTexture") || e->Has("specularColorTexture"))) {
      warn(where + ": KHR_materials_specular textures are ignored");
    }
  }
  if (!std::isfinite(factor) || factor < 0.0) return fail(where + ": specular factors must be finite and >= 0");
  out = float(std::min(1.0, r * r * factor));
  return true;
}

bool Importer::build_materials() {
  for (std::size_t i = 0; i < m_.materials.size(); ++i) {
    const tinygltf::Material& gm = m_.materials[i];
    const std::string where = "material " + std::to_string(i);
    Material mat;
    mat.name = gm.name.empty() ? "material" + std::to_string(i) : gm.name;
    mat.double_sided = gm.doubleSided;
    const auto& pbr = gm.pbrMetallicRoughness;
    const tinygltf::Value* sg = find_ext(gm.extensions, "KHR_materials_pbrSpecularGlossiness");
    if (sg != nullptr && sg->IsObject()) {
      // The specular-glossiness workflow, approximated: diffuse is the base colour, no metal.
      mat.metallic = 0.0f;
      double g = 1.0;
      value_number(*sg, "glossinessFactor", g);
      mat.roughness = float(std::clamp(1.0 - g, 0.0, 1.0));
      if (sg->Has("diffuseFactor")) {
        const tinygltf::Value& df = sg->Get("diffuseFactor");
        if (!df.IsArray() || df.ArrayLen() != 4) {
          return fail(where + ": diffuseFactor must have 4 numbers");
        }
        for (int c = 0; c < 4; ++c) {
          if (!df.Get(c).IsNumber() || !std::isfinite(df.Get(c).GetNumberAsDouble())) {
            return fail(where + ": diffuseFactor must have 4 numbers");
          }
          mat.base_color_factor[c] = float(df.Get(c).GetNumberAsDouble());
        }
      }
      if (sg->Has("diffuseTexture")) {
        const tinygltf::Value& dt = sg->Get("diffuseTexture");
        double idx = -1, tc = 0;
        if (!value_number(dt, "index", idx) || idx < 0 || idx > 1e9) {
          return fail(where + ": diffuseTexture has no valid index");
        }
        value_number(dt, "texCoord", tc);
        tinygltf::ExtensionMap dt_ext;
        if (dt.Has("extensions") && dt.Get("extensions").IsObject()) {
          const tinygltf::Value& ev = dt.Get("extensions");
          for (const std::string& k : ev.Keys()) dt_ext[k] = ev.Get(k);
        }
        std::string error;
        if (!gltf_detail::read_uv_transform(dt_ext, tc >= 0 && tc < 1e6 ? int(tc) : -1,
                                            where + " diffuseTexture", mat.base_color_uv, error)) {
          return fail(error);
        }
        if (!texture(int(idx), true, where + " diffuseTexture", mat.base_color_texture)) return false;
      }
      if (sg->Has("specularGlossinessTexture")) {
        warn(where + ": specularGlossinessTexture is ignored");
      }
    } else {
      if (pbr.baseColorFactor.size() != 4) {
        return fail(where + ": baseColorFactor must have 4 numbers");
      }
      for (int c = 0; c < 4; ++c)
        mat.base_color_factor[c] = float(pbr.baseColorFactor[std::size_t(c)]);
      mat.metallic = float(std::clamp(pbr.metallicFactor, 0.0, 1.0));
      mat.roughness = float(std::clamp(pbr.roughnessFactor, 0.0, 1.0));
      if (!texture_info(pbr.baseColorTexture, true, where + " baseColorTexture", mat.base_color_texture,
                        mat.base_color_uv) ||
          !texture_info(pbr.metallicRoughnessTexture, false, where + " metallicRoughnessTexture",
                        mat.metallic_roughness_texture, mat.metallic_roughness_uv)) {
        return false;
      }
    }
    if (gm.emissiveFactor.size() != 3) return fail(where + ": emissiveFactor must have 3 numbers");
    for (int c = 0; c < 3; ++c) mat.emissive_factor[c] = float(gm.emissiveFactor[std::size_t(c)]);
    if (!texture_info(gm.emissiveTexture, true, where + " emissiveTexture", mat.emissive_texture,
                      mat.emissive_uv)) {
      return false;
    }
    // Normal and occlusion textures: textureInfos with a scale or strength of their own.
    {
      tinygltf::TextureInfo ni;
      ni.index = gm.normalTexture.index;
      ni.texCoord = gm.normalTexture.texCoord;
      ni.extensions = gm.normalTexture.extensions;
      if (!texture_info(ni, false, where + " normalTexture", mat.normal_texture, mat.normal_uv)) return false;
      mat.normal_scale = float(gm.normalTexture.scale);
      tinygltf::TextureInfo oi;
      oi.index = gm.occlusionTexture.index;
      oi.texCoord = gm.occlusionTexture.texCoord;
      oi.extensions = gm.occlusionTexture.extensions;
      if (!texture_info(oi, false, where + " occlusionTexture", mat.occlusion_texture, mat.occlusion_uv)) {
        return false;
      }
      mat.occlusion_strength = float(std::clamp(gm.occlusionTexture.strength, 0.0, 1.0));
      if (!std::isfinite(mat.normal_scale) || std::abs(mat.normal_scale) > 1e6f ||
          !std::isfinite(gm.occlusionTexture.strength)) {
        return fail(where + ": normalTexture scale and occlusionTexture strength must be finite");
      }
    }
    {
      std::string error;
      if (!gltf_detail::read_alpha(gm, where, mat, result_.warnings, error)) return fail(error);
    }
    if (const tinygltf::Value* es = find_ext(gm.extensions, "KHR_materials_emissive_strength")) {
      double s = 1.0;
      if (value_number(*es, "emissiveStrength", s) && s >= 0.0) {
        mat.emissive_strength = float(s);
      } else if (es->IsObject() && es->Has("emissiveStrength")) {
        warn(where + ": emissiveStrength must be a number >= 0; using 1");
      }
    }
    if (!dielectric_f0(gm, where, mat.dielectric_f0)) return false;
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(mat.base_color_factor[c])) return fail(where + ": non-finite colour");
    }
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(mat.emissive_factor[c]) || mat.emissive_factor[c] < 0.0f) {
        return fail(where + ": emissiveFactor must be finite and >= 0");
      }
    }
    if (!std::isfinite(mat.emissive_strength)) return fail(where + ": non-finite emissiveStrength");
    scene_.materials.push_back(mat);
  }
  return true;
}

glm::mat4 local_matrix(const Node& n) {
  if (n.has_matrix) return n.matrix;
  return glm::translate(glm::mat4(1.0f), n.translation) * glm::mat4_cast(n.rotation) *
         glm::scale(glm::mat4(1.0f), n.scale);
}

bool finite_matrix(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

bool Importer::build_nodes() {
  const std::size_t n = m_.nodes.size();
  scene_.nodes.assign(n, Node{});
  for (std::size_t i = 0; i < n; ++i) {
    const tinygltf::Node& gn = m_.nodes[i];
    Node& node = scene_.nodes[i];
    const std::string where = "node " + std::to_string(i);
    node.name = gn.name.empty() ? "node" + std::to_string(i) : gn.name;
    if (!gn.matrix.empty()) {
      if (gn.matrix.size() != 16) return fail(where + ": matrix must have 16 numbers");
      float v[16];
      for (int k = 0; k < 16; ++k) v[k] = float(gn.matrix[std::size_t(k)]);
      node.has_matrix = true;
      node.matrix = glm::make_mat4(v);  // both column-major
    }
    if (!gn.translation.empty()) {
      if (gn.translation.size() != 3) return fail(where + ": translation must have 3 numbers");
      node.translation = glm::vec3(gn.translation[0], gn.translation[1], gn.translation[2]);
    }
    if (!gn.scale.empty()) {
      if (gn.scale.size() != 3) return fail(where + ": scale must have 3 numbers");
      node.scale = glm::vec3(gn.scale[0], gn.scale[1], gn.scale[2]);
    }
    if (!gn.rotation.empty()) {
      if (gn.rotation.size() != 4) return fail(where + ": rotation must have 4 numbers");
      // glTF stores (x, y, z, w); glm's constructor takes w first.
      glm::quat q(float(gn.rotation[3]), float(gn.rotation[0]), float(gn.rotation[1]),
                  float(gn.rotation[2]));
      const float len = glm::length(q);
      if (!(len > 0.0f) || !std::isfinite(len))
        return fail(where + ": rotation is not a unit quaternion");
      node.rotation = q / len;
    }
    if (gn.mesh >= 0 && std::size_t(gn.mesh) >= m_.meshes.size()) {
      return fail(where + ": mesh " + std::to_string(gn.mesh) + " does not exist (" +
                  std::to_string(m_.meshes.size()) + " meshes)");
    }
    if (gn.camera >= 0 && std::size_t(gn.camera) >= m_.cameras.size()) {
      return fail(where + ": camera " + std::to_string(gn.camera) + " does not exist (" +
                  std::to_string(m_.cameras.size()) + " cameras)");
    }
    if (gn.skin >= 0) warn(where + ": skin ignored (drawn in its bind pose)");
    for (int c : gn.children) {
      if (c < 0 || std::size_t(c) >= n) {
        return fail(where + ": child " + std::to_string(c) + " does not exist (" +
                    std::to_string(n) + " nodes)");
      }
      if (std::size_t(c) == i) return fail(where + ": is its own child");
      if (scene_.nodes[std::size_t(c)].parent >= 0) {
        return fail("node " + std::to_string(c) + ": has more than one parent");
      }
      scene_.nodes[std::size_t(c)].parent = int(i);
    }
  }
  // World matrices top-down from the roots; a node never reached sits on a parent cycle.
  world_.assign(n, glm::mat4(1.0f));
  std::vector<bool> done(n, false);
  std::vector<int> stack;
  for (std::size_t i = 0; i < n; ++i) {
    if (scene_.nodes[i].parent < 0) stack.push_back(int(i));
  }
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const Node& node = scene_.nodes[std::size_t(i)];
    world_[std::size_t(i)] =
        (node.parent >= 0 ? world_[std::size_t(node.parent)] : glm::mat4(1.0f)) *
        local_matrix(node);
    if (!finite_matrix(world_[std::size_t(i)])) {
      return fail("node " + std::to_string(i) + ": transform is not finite");
    }
    done[std::size_t(i)] = true;
    for (int c : m_.nodes[std::size_t(i)].children) stack.push_back(c);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!done[i]) return fail("node " + std::to_string(i) + ": the node hierarchy has a cycle");
  }

  // The scene to show: the default one, else the first, else every root node.
  std::vector<int> roots;
  if (!m_.scenes.empty()) {
    int s = m_.defaultScene;
    if (s >= 0 && std::size_t(s) >= m_.scenes.size()) {
      return fail("scene " + std::to_string(s) + " does not exist (" +
                  std::to_string(m_.scenes.size()) + " scenes)");
    }
    if (s < 0) s = 0;
    for (int r : m_.scenes[std::size_t(s)].nodes) {
      if (r < 0 || std::size_t(r) >= n) {
        return fail("scene " + std::to_string(s) + ": node " + std::to_string(r) +
                    " does not exist (" + std::to_string(n) + " nodes)");
      }
      roots.push_back(r);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      if (scene_.nodes[i].parent < 0) roots.push_back(int(i));
    }
  }
  in_scene_.assign(n, false);
  stack = roots;
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    if (in_scene_[std::size_t(i)]) continue;  // a scene listing a node and its ancestor
    in_scene_[std::size_t(i)] = true;
    for (int c : m_.nodes[std::size_t(i)].children) stack.push_back(c);
  }
  // In node order, so that primitive and camera order do not depend on traversal details.
  for (std::size_t i = 0; i < n; ++i) {
    if (!in_scene_[i]) continue;
    if (!flatten_node(int(i), world_[i])) return false;
  }
  return true;
}

bool Importer::build_camera(int node, const glm::mat4& world) {
  const tinygltf::Node& gn = m_.nodes[std::size_t(node)];
  const tinygltf::Camera& gc = m_.cameras[std::size_t(gn.camera)];
  const std::string where = "camera " + std::to_string(gn.camera);
  if (gc.type != "perspective") {
    warn(where + ": " + (gc.type.empty() ? std::string("untyped") : gc.type) +
         " camera skipped (only perspective cameras are supported)");
    return true;
  }
  Camera cam;
  cam.name = gc.name.empty() ? scene_.nodes[std::size_t(node)].name : gc.name;
  cam.node = node;
  const double yfov = gc.perspective.yfov;
  if (yfov > 0.0 && yfov < 3.1) {
    cam.yfov_deg = float(yfov * 180.0 / 3.14159265358979323846);
  } else {
    warn(where + ": yfov " + std::to_string(yfov) + " out of range; using 45 degrees");
  }
  if (gc.perspective.znear > 0.0) cam.znear = float(gc.perspective.znear);
  if (gc.perspective.zfar > gc.perspective.znear) {
    cam.zfar = float(gc.perspective.zfar);
  } else {
    cam.zfar = std::max(cam.zfar, cam.znear * 1e4f);  // glTF: no zfar means infinite
  }
  cam.eye = glm::vec3(world * glm::vec4(0, 0, 0, 1));
  const glm::vec3 fwd = glm::vec3(world * glm::vec4(0, 0, -1, 0));
  const glm::vec3 up = glm::vec3(world * glm::vec4(0, 1, 0, 0));
  if (!(glm::length(fwd) > 0.0f) || !(glm::length(up) > 0.0f)) {
    warn(where + ": node " + std::to_string(node) + " has a degenerate transform; skipped");
    return true;
  }
  cam.target = cam.eye + glm::normalize(fwd);
  cam.up = glm::normalize(up);
  scene_.nodes[std::size_t(node)].camera = int(scene_.cameras.size());
  scene_.cameras.push_back(cam);
  return true;
}

bool Importer::flatten_node(int node, const glm::mat4& world) {
  const tinygltf::Node& gn = m_.nodes[std::size_t(node)];
  if (gn.camera >= 0 && !build_camera(node, world)) return false;
  if (gn.mesh < 0) return true;
  const tinygltf::Mesh& mesh = m_.meshes[std::size_t(gn.mesh)];
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    if (!flatten_primitive(gn.mesh, int(p), node, world)) return false;
  }
  return true;
}

// Turns strips and fans into a plain triangle list, as the spec's formulas define them.
std::vector<std::uint32_t> to_triangle_list(int mode, const std::vector<std::uint32_t>& idx) {
  std::vector<std::uint32_t> tri;
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    tri.assign(idx.begin(), idx.begin() + std::ptrdiff_t(idx.size() / 3 * 3));
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP && idx.size() >= 3) {
    tri.reserve((idx.size() - 2) * 3);
    for (std::size_t i = 0; i + 2 < idx.size(); ++i) {
      const std::size_t odd = i % 2;
      tri.insert(tri.end(), {idx[i], idx[i + 1 + odd], idx[i + 2 - odd]});
    }
  } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN && idx.size() >= 3) {
    tri.reserve((idx.size() - 2) * 3);
    for (std::size_t i = 0; i + 2 < idx.size(); ++i) {
      tri.insert(tri.end(), {idx[i + 1], idx[i + 2], idx[0]});
    }
  }
  return tri;
}

bool Importer::flatten_primitive(int mesh_index, int prim_index, int node, const glm::mat4& world) {
  const tinygltf::Mesh& mesh = m_.meshes[std::size_t(mesh_index)];
  const tinygltf::Primitive& gp = mesh.primitives[std::size_t(prim_index)];
  const std::string where =
      "mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(prim_index);
  const int mode = gp.mode < 0 ? TINYGLTF_MODE_TRIANGLES : gp.mode;
  if (mode >= TINYGLTF_MODE_POINTS && mode <= TINYGLTF_MODE_LINE_STRIP) {
    warn(where + ": points and lines are skipped");
    return true;
  }
  if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN) {
    return fail(where + ": unknown mode " + std::to_string(mode));
  }
  if (gp.material >= 0 && std::size_t(gp.material) >= scene_.materials.size()) {
    return fail(where + ": material " + std::to_string(gp.material) + " does not exist (" +
                std::to_string(scene_.materials.size()) + " materials)");
  }
  auto pos_it = gp.attributes.find("POSITION");
  if (pos_it == gp.attributes.end()) {
    warn(where + ": no POSITION attribute; skipped");
    return true;
  }
  if (!gp.targets.empty()) warn(where + ": morph targets ignored (drawn in the bind pose)");

  std::vector<float> pos, nrm, uv;
  std::size_t n = 0, nn = 0;
  if (!read_floats(pos_it->second, where + " POSITION", 3, true, pos, n)) return false;
  auto nrm_it = gp.attributes.find("NORMAL");
  const bool has_normals = nrm_it != gp.attributes.end();
  if (has_normals) {
    if (!read_floats(nrm_it->second, where + " NORMAL", 3, true, nrm, nn)) return false;
    if (nn != n) {
      return fail(where + ": NORMAL count " + std::to_string(nn) + " differs from POSITION count " +
                  std::to_string(n));
    }
  }
  // Optional per-vertex attributes, each checked against the vertex count.
  auto optional = [&](const char* name, int comps, std::vector<float>& out) {
    auto it = gp.attributes.find(name);
    if (it == gp.attributes.end()) return true;
    std::size_t count = 0;
    if (!read_floats(it->second, where + " " + name, comps, true, out, count)) return false;
    if (count != n) {
      return fail(where + ": " + name + " count " + std::to_string(count) + " differs from POSITION count " +
                  std::to_string(n));
    }
    return true;
  };
  std::vector<float> uv1, color, tangent;
  int color_comps = 4;
  if (auto c = gp.attributes.find("COLOR_0"); c != gp.attributes.end() && c->second >= 0 &&
                                               std::size_t(c->second) < m_.accessors.size() &&
                                               m_.accessors[std::size_t(c->second)].type == TINYGLTF_TYPE_VEC3) {
    color_comps = 3;
  }
  if (!optional("TEXCOORD_0", 2, uv) || !optional("TEXCOORD_1", 2, uv1) ||
      !optional("COLOR_0", color_comps, color) || !optional("TANGENT", 4, tangent)) {
    return false;
  }
  for (const auto& entry : gp.attributes) {
    const std::string& attr = entry.first;
    if (attr.rfind("TEXCOORD_", 0) == 0 && attr != "TEXCOORD_0" && attr != "TEXCOORD_1") {
      warn(where + ": " + attr + " ignored (only TEXCOORD_0 and TEXCOORD_1 are read)");
    } else if (attr.rfind("COLOR_", 0) == 0 && attr != "COLOR_0") {
      warn(where + ": " + attr + " ignored (only COLOR_0 is read)");
    }
  }

  std::vector<std::uint32_t> idx;
  if (gp.indices >= 0) {
    if (!read_indices(gp.indices, where + " indices", idx)) return false;
  }
  // KHR_draco_mesh_compression: the attributes it names and the indices come from its payload;
  // the accessors above only gave their counts (they have no bufferView).
  if (const tinygltf::Value* draco = find_ext(gp.extensions, "KHR_draco_mesh_compression")) {
    std::vector<float>* targets[] = {&pos, &nrm, &uv, &uv1, &color, &tangent};
    const char* names[] = {"POSITION", "NORMAL", "TEXCOORD_0", "TEXCOORD_1", "COLOR_0", "TANGENT"};
    const int comps[] = {3, 3, 2, 2, color_comps, 4};
    if (!decode_draco_primitive(*draco, where, gp, n, idx, targets, names, comps)) return false;
  }
  if (gp.indices >= 0) {
    for (std::size_t i = 0; i < idx.size(); ++i) {
      if (idx[i] >= n) {
        return fail(where + ": index " + std::to_string(idx[i]) + " at position " +
                    std::to_string(i) + " exceeds the vertex count " + std::to_string(n) + " (" +
                    accessor_name(gp.indices) + ")");
      }
    }
  } else if (idx.empty()) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = std::uint32_t(i);
  }
  std::vector<std::uint32_t> tri = to_triangle_list(mode, idx);
  if (tri.empty()) return true;

  const glm::mat3 linear(world);
  const float det = glm::determinant(linear);
  if (!(std::abs(det) > 1e-30f)) {
    warn(where + ": node " + std::to_string(node) + " has a singular transform; skipped");
    return true;
  }
  // A mirroring transform turns counter-clockwise into clockwise: swap to keep CCW front faces.
  if (det < 0.0f) {
    for (std::size_t t = 0; t + 2 < tri.size(); t += 3) std::swap(tri[t + 1], tri[t + 2]);
  }
  const glm::mat3 normal_matrix = glm::transpose(glm::inverse(linear));

  const std::size_t new_vertices = has_normals ? n : tri.size();
  if (checked_sum(scene_.vertices.size(), new_vertices) > kMaxVertices) {
    return fail(where + ": the scene exceeds the limit of " + std::to_string(kMaxVertices) +
                " vertices");
  }
  if (checked_sum(scene_.indices.size(), tri.size()) > kMaxIndices) {
    return fail(where + ": the scene exceeds the limit of " + std::to_string(kMaxIndices) +
                " indices");
  }

  auto world_pos = [&](std::uint32_t i) {
    return glm::vec3(world * glm::vec4(pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2], 1.0f));
  };
  auto tex = [&](std::uint32_t i) {
    return uv.empty() ? glm::vec2(0.0f) : glm::vec2(uv[i * 2], uv[i * 2 + 1]);
  };
  // TEXCOORD_1 falls back to TEXCOORD_0, so a texture asking for set 1 still reads something.
  auto tex1 = [&](std::uint32_t i) { return uv1.empty() ? tex(i) : glm::vec2(uv1[i * 2], uv1[i * 2 + 1]); };
  auto vertex_color = [&](std::uint32_t i) {
    if (color.empty()) return glm::vec4(1.0f);
    const float* c = &color[std::size_t(i) * std::size_t(color_comps)];
    return glm::vec4(c[0], c[1], c[2], color_comps == 4 ? c[3] : 1.0f);
  };
  const Material* material = gp.material >= 0 ? &scene_.materials[std::size_t(gp.material)] : nullptr;
  const bool wants_tangents = material != nullptr && material->normal_texture >= 0;

  Primitive prim;
  prim.name = (mesh.name.empty() ? "mesh" + std::to_string(mesh_index) : mesh.name) + "/" +
              std::to_string(prim_index);
  prim.material = gp.material;
  prim.node = node;
  prim.first_index = std::uint32_t(scene_.indices.size());
  prim.index_count = std::uint32_t(tri.size());
  const auto base = std::uint32_t(scene_.vertices.size());
  // The tangent the file gives, to world space; its handedness flips with a mirroring transform.
  auto file_tangent = [&](std::uint32_t i) {
    const glm::vec3 wt = linear * glm::vec3(tangent[i * 4], tangent[i * 4 + 1], tangent[i * 4 + 2]);
    const float len = glm::length(wt);
    const float w = (tangent[i * 4 + 3] < 0.0f ? -1.0f : 1.0f) * (det < 0.0f ? -1.0f : 1.0f);
    return len > 0.0f && std::isfinite(len) ? glm::vec4(wt / len, w) : glm::vec4(1, 0, 0, w);
  };
  std::vector<Vertex> verts;
  std::vector<std::uint32_t> local;  // triangles, into verts
  // The source vertex of each of verts (for the tangents the file gives).
  std::vector<std::uint32_t> source;
  if (has_normals) {
    verts.reserve(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      Vertex v;
      v.position = world_pos(i);
      const glm::vec3 wn = normal_matrix * glm::vec3(nrm[i * 3], nrm[i * 3 + 1], nrm[i * 3 + 2]);
      const float len = glm::length(wn);
      v.normal = len > 0.0f && std::isfinite(len) ? wn / len : glm::vec3(0, 0, 1);
      v.uv = tex(i);
      v.uv1 = tex1(i);
      v.color = vertex_color(i);
      verts.push_back(v);
      source.push_back(i);
    }
    local = tri;
  } else {
    // Flat normals, as the spec asks: each face gets its own three vertices.
    verts.reserve(tri.size());
    for (std::size_t t = 0; t + 2 < tri.size(); t += 3) {
      const glm::vec3 a = world_pos(tri[t]), b = world_pos(tri[t + 1]), c = world_pos(tri[t + 2]);
      const glm::vec3 fn = glm::cross(b - a, c - a);
      const float len = glm::length(fn);
      const glm::vec3 normal = len > 0.0f && std::isfinite(len) ? fn / len : glm::vec3(0, 0, 1);
      const glm::vec3 p[3] = {a, b, c};
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t i = tri[t + std::size_t(k)];
        local.push_back(std::uint32_t(verts.size()));
        Vertex v{p[k], normal, tex(i)};
        v.uv1 = tex1(i);
        v.color = vertex_color(i);
        verts.push_back(v);
        source.push_back(i);
      }
    }
  }
  if (wants_tangents) {
    if (!tangent.empty()) {
      for (std::size_t k = 0; k < verts.size(); ++k) verts[k].tangent = file_tangent(source[k]);
    } else {
      // MikkTSpace-like tangents from the uvs the normal texture reads (transform included).
      std::vector<glm::vec3> ps(verts.size()), ns(verts.size());
      std::vector<glm::vec2> us(verts.size());
      for (std::size_t k = 0; k < verts.size(); ++k) {
        ps[k] = verts[k].position;
        ns[k] = verts[k].normal;
        us[k] = material->normal_uv.apply(verts[k]);
      }
      const std::vector<glm::vec4> ts = gltf_detail::compute_tangents(ps, ns, us, local);
      for (std::size_t k = 0; k < verts.size(); ++k) verts[k].tangent = ts[k];
    }
  }
  scene_.vertices.insert(scene_.vertices.end(), verts.begin(), verts.end());
  for (std::uint32_t t : local) scene_.indices.push_back(base + t);
  scene_.primitives.push_back(prim);
  return true;
}

bool Importer::decode_draco_primitive(const tinygltf::Value& ext, const std::string& where,
                                      const tinygltf::Primitive& gp, std::size_t vertex_count,
                                      std::vector<std::uint32_t>& indices, std::vector<float>* const targets[6],
                                      const char* const names[6], const int comps[6]) {
  const std::string dw = where + " KHR_draco_mesh_compression";
  double view = -1;
  if (!value_number(ext, "bufferView", view) || view < 0 || view > 1e9 || !ext.Has("attributes") ||
      !ext.Get("attributes").IsObject()) {
    return fail(dw + ": needs a bufferView and an attributes object");
  }
  std::map<std::string, int> ids;
  const tinygltf::Value& attrs = ext.Get("attributes");
  for (const std::string& key : attrs.Keys()) {
    double id = -1;
    if (!attrs.Get(key).IsNumber() || !((id = attrs.Get(key).GetNumberAsDouble()) >= 0) || id > 1e9) {
      return fail(dw + ": attribute " + key + " has no valid id");
    }
    if (gp.attributes.count(key) == 0) return fail(dw + ": attribute " + key + " is not one of the primitive's");
    ids[key] = int(id);
  }
  if (ids.count("POSITION") == 0) return fail(dw + ": POSITION is not compressed");
  const int bv = int(view);
  const std::size_t len = std::size_t(bv) < m_.bufferViews.size() ? m_.bufferViews[std::size_t(bv)].byteLength : 0;
  const std::uint8_t* base = nullptr;
  if (!view_range(bv, 0, 1, len, 1, dw, base)) return false;
  // The accessors' counts bound what the payload may decode to.
  std::size_t max_indices = gp.indices >= 0 ? indices.size() : vertex_count;
  double index_accessor = -1;
  if (value_number(ext, kDracoIndices, index_accessor)) {
    if (index_accessor < 0 || index_accessor >= double(m_.accessors.size())) {
      return fail(where + ": indices accessor " + std::to_string(index_accessor) + " does not exist");
    }
    max_indices = std::min<std::size_t>(m_.accessors[std::size_t(index_accessor)].count, kMaxAccessorCount);
  }
  gltf_detail::DracoPrimitive decoded;
  std::string error;
  if (!gltf_detail::decode_draco(base, len, ids, vertex_count, std::max<std::size_t>(max_indices, 3), decoded,
                                 error)) {
    return fail(dw + ": " + error);
  }
  if (decoded.vertex_count != vertex_count) {
    return fail(dw + ": decodes " + std::to_string(decoded.vertex_count) + " vertices, POSITION's accessor has " +
                std::to_string(vertex_count));
  }
  for (int k = 0; k < 6; ++k) {
    auto it = decoded.attributes.find(names[k]);
    if (it == decoded.attributes.end()) continue;
    if (decoded.components[names[k]] != comps[k]) {
      return fail(dw + ": " + names[k] + " has " + std::to_string(decoded.components[names[k]]) +
                  " components, its accessor " + std::to_string(comps[k]));
    }
    *targets[k] = std::move(it->second);
  }
  for (const float f : *targets[0]) {
    if (!std::isfinite(f)) return fail(dw + ": POSITION is not finite");
  }
  indices = std::move(decoded.indices);
  return true;
}

bool Importer::build_animations() {
  for (std::size_t ai = 0; ai < m_.animations.size(); ++ai) {
    const tinygltf::Animation& ga = m_.animations[ai];
    Animation anim;
    anim.name = ga.name.empty() ? "animation" + std::to_string(ai) : ga.name;
    for (std::size_t ci = 0; ci < ga.channels.size(); ++ci) {
      const tinygltf::AnimationChannel& gc = ga.channels[ci];
      const std::string where =
          "animation " + std::to_string(ai) + " channel " + std::to_string(ci);
      AnimationChannel ch;
      int comps = 3;
      if (gc.target_path == "translation") {
        ch.path = AnimationChannel::Path::translation;
      } else if (gc.target_path == "rotation") {
        ch.path = AnimationChannel::Path::rotation;
        comps = 4;
      } else if (gc.target_path == "scale") {
        ch.path = AnimationChannel::Path::scale;
      } else {
        warn(where + ": path '" + gc.target_path + "' skipped");
        continue;
      }
      if (gc.target_node < 0) {
        warn(where + ": no target node; skipped");
        continue;
      }
      if (std::size_t(gc.target_node) >= m_.nodes.size()) {
        return fail(where + ": node " + std::to_string(gc.target_node) + " does not exist (" +
                    std::to_string(m_.nodes.size()) + " nodes)");
      }
      ch.node = gc.target_node;
      if (gc.sampler < 0 || std::size_t(gc.sampler) >= ga.samplers.size()) {
        return fail(where + ": sampler " + std::to_string(gc.sampler) + " does not exist (" +
                    std::to_string(ga.samplers.size()) + " samplers)");
      }
      const tinygltf::AnimationSampler& gs = ga.samplers[std::size_t(gc.sampler)];
      std::size_t per_key = 1;
      if (gs.interpolation == "LINEAR" || gs.interpolation.empty()) {
        ch.interpolation = AnimationChannel::Interpolation::linear;
      } else if (gs.interpolation == "STEP") {
        ch.interpolation = AnimationChannel::Interpolation::step;
      } else if (gs.interpolation == "CUBICSPLINE") {
        ch.interpolation = AnimationChannel::Interpolation::cubic_spline;
        per_key = 3;
      } else {
        return fail(where + ": unknown interpolation '" + gs.interpolation + "'");
      }
      std::size_t nt = 0, nv = 0;
      std::vector<float> values;
      if (!read_floats(gs.input, where + " input", 1, false, ch.times, nt) ||
          !read_floats(gs.output, where + " output", comps, true, values, nv)) {
        return false;
      }
      if (nt == 0) return fail(where + ": no keyframes");
      if (nv != nt * per_key) {
        return fail(where + ": output has " + std::to_string(nv) + " values for " +
                    std::to_string(nt) + " keyframes (expected " + std::to_string(nt * per_key) +
                    ")");
      }
      for (std::size_t k = 0; k < nt; ++k) {
        if (ch.times[k] < 0.0f || (k > 0 && ch.times[k] < ch.times[k - 1])) {
          return fail(where + ": keyframe times must be >= 0 and increasing (key " +
                      std::to_string(k) + ")");
        }
      }
      ch.values.resize(nv);
      for (std::size_t k = 0; k < nv; ++k) {
        const float* s = &values[k * std::size_t(comps)];
        ch.values[k] = glm::vec4(s[0], s[1], s[2], comps == 4 ? s[3] : 0.0f);
      }
      anim.duration = std::max(anim.duration, ch.times.back());
      anim.channels.push_back(std::move(ch));
    }
    scene_.animations.push_back(std::move(anim));
  }
  return true;
}

bool Importer::decode_meshopt_views() {
  // Decoded bytes: at most 256 per input byte (and 64 MiB for small files), so a small file
  // cannot claim gigabytes.
  const std::size_t cap = std::max<std::size_t>(std::size_t(64) << 20, input_size_ * 256);
  std::size_t total = 0;
  for (std::size_t i = 0; i < m_.bufferViews.size(); ++i) {
    const tinygltf::Value* e = find_ext(m_.bufferViews[i].extensions, "EXT_meshopt_compression");
    if (e == nullptr) continue;
    const std::string where = "bufferView " + std::to_string(i) + " EXT_meshopt_compression";
    double buffer = -1, offset = 0, length = -1, stride = -1, count = -1;
    value_number(*e, "byteOffset", offset);
    if (!value_number(*e, "buffer", buffer) || !value_number(*e, "byteLength", length) ||
        !value_number(*e, "byteStride", stride) || !value_number(*e, "count", count) || buffer < 0 ||
        buffer >= double(m_.buffers.size()) || offset < 0 || length < 0 || stride < 1 || stride > 256 ||
        count < 0 || count > double(kMaxAccessorCount)) {
      return fail(where + ": needs buffer, byteLength, byteStride (1 to 256) and count (at most " +
                  std::to_string(kMaxAccessorCount) + ")");
    }
    std::string mode = "ATTRIBUTES", filter = "NONE";
    if (e->Has("mode") && e->Get("mode").IsString()) mode = e->Get("mode").Get<std::string>();
    if (e->Has("filter") && e->Get("filter").IsString()) filter = e->Get("filter").Get<std::string>();
    const std::vector<unsigned char>& src = m_.buffers[std::size_t(buffer)].data;
    if (length > double(src.size()) || offset > double(src.size()) - length) {
      return fail(where + ": byteOffset " + std::to_string(std::size_t(offset)) + " + byteLength " +
                  std::to_string(std::size_t(length)) + " exceeds buffer " + std::to_string(std::size_t(buffer)) +
                  " (" + std::to_string(src.size()) + " bytes)");
    }
    const std::size_t n = std::size_t(count), st = std::size_t(stride);
    if (n * st != m_.bufferViews[i].byteLength) {
      return fail(where + ": count x byteStride " + std::to_string(n * st) + " differs from the bufferView's byteLength " +
                  std::to_string(m_.bufferViews[i].byteLength));
    }
    total += n * st;
    if (total > cap) {
      return fail(where + ": decoded views need " + std::to_string(total) + " bytes, more than the limit of " +
                  std::to_string(cap) + " for a file of " + std::to_string(input_size_) + " bytes");
    }
    std::vector<std::uint8_t> out;
    std::string error;
    if (!gltf_detail::decode_meshopt(src.data() + std::size_t(offset), std::size_t(length), n, st, mode, filter, out,
                                     error)) {
      return fail(where + ": " + error);
    }
    decoded_views_[int(i)] = std::move(out);
  }
  return true;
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

std::uint32_t read_u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
         std::uint32_t(p[3]) << 24;
}

// Checks the GLB container before tinygltf sees it: tinygltf 2.7 lets a BIN chunk's payload run
// up to 8 bytes past the declared length.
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

// A buffer EXT_meshopt_compression marks as a fallback: it has no data of its own (the compressed
// bufferViews that name it are decoded into their own bytes).
bool is_meshopt_fallback(const nlohmann::json& b) {
  if (!b.is_object() || b.contains("uri")) return false;
  auto e = b.find("extensions");
  if (e == b.end() || !e->is_object()) return false;
  auto m = e->find("EXT_meshopt_compression");
  return m != e->end() && m->is_object() && m->value("fallback", false) == true;
}

// tinygltf takes a pointer into the buffer for an image's bufferView before any range check,
// so image views are checked here, on the JSON, before tinygltf parses it.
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

// What tinygltf 2.7 would refuse in compressed files, rewritten before it parses them:
// - a primitive whose indices accessor has no bufferView, which is how Draco primitives come
//   (their indices are in the payload): its "indices" moves into its KHR_draco_mesh_compression
//   object (as kDracoIndices);
// - EXT_meshopt_compression fallback buffers (no uri): a placeholder uri.
// A GLB is rebuilt around the new JSON with its BIN chunk unchanged. False when nothing changed.
// Runs after preflight (which bounds the JSON's nesting before anything parses it).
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

}  // namespace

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
  loader.SetFsCallbacks(
      tinygltf::FsCallbacks{&fs_file_exists, &fs_expand, &fs_read, &fs_write, &ctx});
  loader.SetImageLoader(&image_loader, &ctx);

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
