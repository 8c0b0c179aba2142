// Primitives: attributes and indices (or a Draco payload) read, triangulated, and flattened to
// world-space vertices with normals and tangents.
#include "renderer/scene/gltf_importer.h"

#include <algorithm>

namespace arealight::gltf_detail {

namespace {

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

// A primitive's vertices in world space, with the triangles into them.
struct FlatVertices {
  std::vector<Vertex> verts;
  std::vector<std::uint32_t> local;   // triangles, into verts
  std::vector<std::uint32_t> source;  // the source vertex of each of verts
};

// One vertex per source vertex when the primitive has normals (its triangles unchanged); else
// flat normals, as the spec asks: each face gets its own three vertices.
FlatVertices flatten_vertices(const PrimitiveAttributes& a, const std::vector<std::uint32_t>& tri,
                              const glm::mat4& world) {
  const glm::mat3 normal_matrix = glm::transpose(glm::inverse(glm::mat3(world)));
  auto world_pos = [&](std::uint32_t i) {
    return glm::vec3(world * glm::vec4(a.pos[i * 3], a.pos[i * 3 + 1], a.pos[i * 3 + 2], 1.0f));
  };
  auto tex = [&](std::uint32_t i) {
    return a.uv.empty() ? glm::vec2(0.0f) : glm::vec2(a.uv[i * 2], a.uv[i * 2 + 1]);
  };
  // TEXCOORD_1 falls back to TEXCOORD_0, so a texture asking for set 1 still reads something.
  auto tex1 = [&](std::uint32_t i) { return a.uv1.empty() ? tex(i) : glm::vec2(a.uv1[i * 2], a.uv1[i * 2 + 1]); };
  auto vertex_color = [&](std::uint32_t i) {
    if (a.color.empty()) return glm::vec4(1.0f);
    const float* c = &a.color[std::size_t(i) * std::size_t(a.color_comps)];
    return glm::vec4(c[0], c[1], c[2], a.color_comps == 4 ? c[3] : 1.0f);
  };
  FlatVertices f;
  if (a.has_normals) {
    f.verts.reserve(a.count);
    for (std::uint32_t i = 0; i < a.count; ++i) {
      Vertex v;
      v.position = world_pos(i);
      const glm::vec3 wn = normal_matrix * glm::vec3(a.nrm[i * 3], a.nrm[i * 3 + 1], a.nrm[i * 3 + 2]);
      const float len = glm::length(wn);
      v.normal = len > 0.0f && std::isfinite(len) ? wn / len : glm::vec3(0, 0, 1);
      v.uv = tex(i);
      v.uv1 = tex1(i);
      v.color = vertex_color(i);
      f.verts.push_back(v);
      f.source.push_back(i);
    }
    f.local = tri;
    return f;
  }
  f.verts.reserve(tri.size());
  for (std::size_t t = 0; t + 2 < tri.size(); t += 3) {
    const glm::vec3 pa = world_pos(tri[t]), pb = world_pos(tri[t + 1]), pc = world_pos(tri[t + 2]);
    const glm::vec3 fn = glm::cross(pb - pa, pc - pa);
    const float len = glm::length(fn);
    const glm::vec3 normal = len > 0.0f && std::isfinite(len) ? fn / len : glm::vec3(0, 0, 1);
    const glm::vec3 p[3] = {pa, pb, pc};
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t i = tri[t + std::size_t(k)];
      f.local.push_back(std::uint32_t(f.verts.size()));
      Vertex v{p[k], normal, tex(i)};
      v.uv1 = tex1(i);
      v.color = vertex_color(i);
      f.verts.push_back(v);
      f.source.push_back(i);
    }
  }
  return f;
}

// Tangents for a normal texture: the file's TANGENT when it has one, else computed.
void add_tangents(const PrimitiveAttributes& a, const Material& material, const glm::mat3& linear, float det,
                  FlatVertices& f) {
  if (!a.tangent.empty()) {
    // The tangent the file gives, to world space; its handedness flips with a mirroring transform.
    for (std::size_t k = 0; k < f.verts.size(); ++k) {
      const std::uint32_t i = f.source[k];
      const glm::vec3 wt = linear * glm::vec3(a.tangent[i * 4], a.tangent[i * 4 + 1], a.tangent[i * 4 + 2]);
      const float len = glm::length(wt);
      const float w = (a.tangent[i * 4 + 3] < 0.0f ? -1.0f : 1.0f) * (det < 0.0f ? -1.0f : 1.0f);
      f.verts[k].tangent = len > 0.0f && std::isfinite(len) ? glm::vec4(wt / len, w) : glm::vec4(1, 0, 0, w);
    }
    return;
  }
  // MikkTSpace-like tangents from the uvs the normal texture reads (transform included).
  std::vector<glm::vec3> ps(f.verts.size()), ns(f.verts.size());
  std::vector<glm::vec2> us(f.verts.size());
  for (std::size_t k = 0; k < f.verts.size(); ++k) {
    ps[k] = f.verts[k].position;
    ns[k] = f.verts[k].normal;
    us[k] = material.normal_uv.apply(f.verts[k]);
  }
  const std::vector<glm::vec4> ts = compute_tangents(ps, ns, us, f.local);
  for (std::size_t k = 0; k < f.verts.size(); ++k) f.verts[k].tangent = ts[k];
}

}  // namespace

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
  if (gp.attributes.find("POSITION") == gp.attributes.end()) {
    warn(where + ": no POSITION attribute; skipped");
    return true;
  }
  if (!gp.targets.empty()) warn(where + ": morph targets ignored (drawn in the bind pose)");

  PrimitiveAttributes a;
  std::vector<std::uint32_t> idx;
  if (!read_attributes(gp, where, a) || !read_primitive_indices(gp, where, a, idx)) return false;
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
  const std::size_t new_vertices = a.has_normals ? a.count : tri.size();
  if (checked_sum(scene_.vertices.size(), new_vertices) > kMaxVertices) {
    return fail(where + ": the scene exceeds the limit of " + std::to_string(kMaxVertices) +
                " vertices");
  }
  if (checked_sum(scene_.indices.size(), tri.size()) > kMaxIndices) {
    return fail(where + ": the scene exceeds the limit of " + std::to_string(kMaxIndices) +
                " indices");
  }

  FlatVertices flat = flatten_vertices(a, tri, world);
  const Material* material = gp.material >= 0 ? &scene_.materials[std::size_t(gp.material)] : nullptr;
  if (material != nullptr && material->normal_texture >= 0) add_tangents(a, *material, linear, det, flat);

  Primitive prim;
  prim.name = (mesh.name.empty() ? "mesh" + std::to_string(mesh_index) : mesh.name) + "/" +
              std::to_string(prim_index);
  prim.material = gp.material;
  prim.node = node;
  prim.first_index = std::uint32_t(scene_.indices.size());
  prim.index_count = std::uint32_t(tri.size());
  const auto base = std::uint32_t(scene_.vertices.size());
  scene_.vertices.insert(scene_.vertices.end(), flat.verts.begin(), flat.verts.end());
  for (std::uint32_t t : flat.local) scene_.indices.push_back(base + t);
  scene_.primitives.push_back(prim);
  return true;
}

bool Importer::read_attributes(const tinygltf::Primitive& gp, const std::string& where,
                               PrimitiveAttributes& a) {
  std::size_t& n = a.count;
  if (!read_floats(gp.attributes.at("POSITION"), where + " POSITION", 3, true, a.pos, n)) return false;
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
  a.has_normals = gp.attributes.count("NORMAL") != 0;
  if (!optional("NORMAL", 3, a.nrm)) return false;
  if (auto c = gp.attributes.find("COLOR_0"); c != gp.attributes.end() && c->second >= 0 &&
                                               std::size_t(c->second) < m_.accessors.size() &&
                                               m_.accessors[std::size_t(c->second)].type == TINYGLTF_TYPE_VEC3) {
    a.color_comps = 3;
  }
  if (!optional("TEXCOORD_0", 2, a.uv) || !optional("TEXCOORD_1", 2, a.uv1) ||
      !optional("COLOR_0", a.color_comps, a.color) || !optional("TANGENT", 4, a.tangent)) {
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
  return true;
}

bool Importer::read_primitive_indices(const tinygltf::Primitive& gp, const std::string& where,
                                      PrimitiveAttributes& a, std::vector<std::uint32_t>& idx) {
  const std::size_t n = a.count;
  if (gp.indices >= 0) {
    if (!read_indices(gp.indices, where + " indices", idx)) return false;
  }
  // KHR_draco_mesh_compression: the attributes it names and the indices come from its payload;
  // the accessors above only gave their counts (they have no bufferView).
  if (const tinygltf::Value* draco = find_ext(gp.extensions, "KHR_draco_mesh_compression")) {
    std::vector<float>* targets[] = {&a.pos, &a.nrm, &a.uv, &a.uv1, &a.color, &a.tangent};
    const char* names[] = {"POSITION", "NORMAL", "TEXCOORD_0", "TEXCOORD_1", "COLOR_0", "TANGENT"};
    const int comps[] = {3, 3, 2, 2, a.color_comps, 4};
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

}  // namespace arealight::gltf_detail
