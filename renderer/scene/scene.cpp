#include "renderer/scene/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "renderer/scene/pose.h"

namespace arealight {

namespace {

float triangle_area(const Vertex& a, const Vertex& b, const Vertex& c) {
  return 0.5f * glm::length(glm::cross(b.position - a.position, c.position - a.position));
}

}  // namespace

glm::mat3 UvTransform::matrix() const {
  // KHR_texture_transform: translation * rotation * scale, column-major as its GLSL writes them.
  const float c = std::cos(rotation), s = std::sin(rotation);
  const glm::mat3 t(1, 0, 0, 0, 1, 0, offset.x, offset.y, 1);
  const glm::mat3 r(c, s, 0, -s, c, 0, 0, 0, 1);
  const glm::mat3 k(scale.x, 0, 0, 0, scale.y, 0, 0, 0, 1);
  return t * r * k;
}

glm::vec2 UvTransform::apply(const Vertex& v) const {
  return glm::vec2(matrix() * glm::vec3(tex_coord == 1 ? v.uv1 : v.uv, 1.0f));
}

void Scene::finalize() {
  if (vertices.empty()) {
    bounds = Bounds{};
  } else {
    bounds.min = glm::vec3(std::numeric_limits<float>::max());
    bounds.max = glm::vec3(std::numeric_limits<float>::lowest());
    for (const Vertex& v : vertices) {
      bounds.min = glm::min(bounds.min, v.position);
      bounds.max = glm::max(bounds.max, v.position);
    }
  }

  lights.clear();
  for (std::size_t p = 0; p < primitives.size(); ++p) {
    const Primitive& prim = primitives[p];
    if (prim.material < 0 || std::size_t(prim.material) >= materials.size()) continue;
    if (!materials[std::size_t(prim.material)].is_emissive()) continue;
    const std::size_t begin = prim.first_index;
    const std::size_t end = std::min(indices.size(), begin + prim.index_count);
    float area = 0.0f;
    for (std::size_t i = begin; i + 2 < end; i += 3) {
      const std::uint32_t a = indices[i], b = indices[i + 1], c = indices[i + 2];
      if (a >= vertices.size() || b >= vertices.size() || c >= vertices.size()) continue;
      area += triangle_area(vertices[a], vertices[b], vertices[c]);
    }
    // A light of no area emits nothing and would only divide by zero when sampled.
    if (!(area > 0.0f)) continue;
    lights.push_back(AreaLight{prim.name, int(p), area});
  }
}

int Scene::add_rect_light(const std::string& light_name, glm::vec3 center, glm::vec3 normal,
                          glm::vec3 up, glm::vec2 size, glm::vec3 emissive, float strength,
                          int texture) {
  glm::vec3 n = glm::length(normal) > 0.0f ? glm::normalize(normal) : glm::vec3(0, 0, 1);
  // Keep `up` in the plane even when the caller's is slightly off (or parallel to the normal).
  glm::vec3 u = up - n * glm::dot(up, n);
  if (glm::length(u) < 1e-6f) {
    const glm::vec3 alt = std::abs(n.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(0, 0, 1);
    u = alt - n * glm::dot(alt, n);
  }
  u = glm::normalize(u);
  // Seen from the emitting side (looking along -n), +right is the viewer's right.
  const glm::vec3 r = glm::normalize(glm::cross(u, n));
  const glm::vec3 hw = r * (0.5f * size.x);
  const glm::vec3 hh = u * (0.5f * size.y);

  const auto base = std::uint32_t(vertices.size());
  // Image space: uv (0,0) is the top-left texel, v grows downwards.
  vertices.push_back(Vertex{center - hw + hh, n, {0.0f, 0.0f}});
  vertices.push_back(Vertex{center + hw + hh, n, {1.0f, 0.0f}});
  vertices.push_back(Vertex{center + hw - hh, n, {1.0f, 1.0f}});
  vertices.push_back(Vertex{center - hw - hh, n, {0.0f, 1.0f}});

  Primitive prim;
  prim.name = light_name;
  prim.first_index = std::uint32_t(indices.size());
  prim.index_count = 6;
  // Counter-clockwise seen from +n, so the geometric normal agrees with `n`.
  for (std::uint32_t i : {0u, 3u, 2u, 0u, 2u, 1u}) indices.push_back(base + i);

  Material m;
  m.name = light_name;
  m.base_color_factor = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
  m.roughness = 1.0f;
  m.emissive_factor = emissive;
  m.emissive_strength = strength;
  m.emissive_texture = texture;
  m.double_sided = false;
  prim.material = int(materials.size());
  materials.push_back(m);
  const int prim_index = int(primitives.size());
  primitives.push_back(prim);
  ++geometry_version;  // GPU copies re-upload the vertices and indices
  rest_positions.reset();  // a posed copy's rest pose no longer covers every vertex
  motions.clear();

  finalize();
  for (std::size_t i = 0; i < lights.size(); ++i) {
    if (lights[i].primitive == prim_index) return int(i);
  }
  return -1;  // not emissive (zero colour, strength or size): added as geometry only
}

glm::mat4 Scene::node_world_matrix(int node) const {
  glm::mat4 m(1.0f);
  // The step bound stops a (malformed) parent cycle from looping forever.
  for (std::size_t steps = 0;
       node >= 0 && std::size_t(node) < nodes.size() && steps <= nodes.size(); ++steps) {
    const Node& n = nodes[std::size_t(node)];
    m = local_matrix(n) * m;
    node = n.parent;
  }
  return m;
}

std::size_t Scene::byte_size() const {
  std::size_t bytes = vertices.size() * sizeof(Vertex) + indices.size() * sizeof(std::uint32_t);
  if (rest_positions) bytes += rest_positions->size() * sizeof(glm::vec3);
  bytes += motions.size() * sizeof(glm::mat4);
  for (const Texture& t : textures) {
    bytes += t.image.rgba8.size() + t.image.rgba32f.size() * sizeof(float);
  }
  return bytes;
}

Camera frame_bounds(const Bounds& b, float yfov_deg, float aspect) {
  Camera cam;
  cam.name = "framed";
  cam.yfov_deg = yfov_deg;
  const glm::vec3 c = b.center();
  float radius = 0.5f * glm::length(b.extent());
  if (!(radius > 0.0f) || !std::isfinite(radius)) radius = 1.0f;
  const float half_y = glm::radians(std::clamp(yfov_deg, 1.0f, 179.0f)) * 0.5f;
  const float half_x = std::atan(std::tan(half_y) * std::max(aspect, 1e-3f));
  // The narrower of the two fields of view decides the distance at which the sphere fits.
  const float half = std::min(half_y, half_x);
  const float dist = radius / std::sin(half);
  cam.eye = c + glm::vec3(0.0f, 0.0f, dist);
  cam.target = c;
  cam.up = glm::vec3(0.0f, 1.0f, 0.0f);
  cam.znear = std::max((dist - radius) * 0.5f, dist * 1e-3f);
  cam.zfar = dist + 2.0f * radius;
  return cam;
}

}  // namespace arealight
