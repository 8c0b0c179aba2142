#include "renderer/scene/build.h"

#include <glm/gtc/matrix_transform.hpp>

namespace arealight {

int add_material(Scene& s, const std::string& name, glm::vec3 colour, float roughness,
                 float metallic) {
  Material m;
  m.name = name;
  m.base_color_factor = glm::vec4(colour, 1.0f);
  m.roughness = roughness;
  m.metallic = metallic;
  s.materials.push_back(m);
  return int(s.materials.size()) - 1;
}

void add_quad(Scene& s, const std::string& name, int material, glm::vec3 c0, glm::vec3 c1,
              glm::vec3 c2, glm::vec3 c3) {
  const glm::vec3 n = glm::normalize(glm::cross(c1 - c0, c3 - c0));
  const auto base = std::uint32_t(s.vertices.size());
  const glm::vec2 uv[4] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  const glm::vec3 c[4] = {c0, c1, c2, c3};
  for (int i = 0; i < 4; ++i) s.vertices.push_back({c[i], n, uv[i]});
  Primitive p;
  p.name = name;
  p.first_index = std::uint32_t(s.indices.size());
  p.index_count = 6;
  p.material = material;
  for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) s.indices.push_back(base + i);
  s.primitives.push_back(p);
}

void add_box(Scene& s, const std::string& name, int material, glm::vec2 centre, glm::vec2 half,
             float height, float degrees) {
  const glm::mat4 m = glm::rotate(glm::translate(glm::mat4(1.0f), {centre.x, 0.0f, centre.y}),
                                  glm::radians(degrees), {0, 1, 0});
  auto p = [&](float x, float y, float z) { return glm::vec3(m * glm::vec4(x, y, z, 1.0f)); };
  const float a = half.x, b = half.y, hgt = height;
  // Six faces in one primitive: a closed surface, so the solid voxelization fills it.
  const std::size_t first_primitive = s.primitives.size();
  add_quad(s, name, material, p(-a, hgt, b), p(a, hgt, b), p(a, hgt, -b), p(-a, hgt, -b));
  add_quad(s, name, material, p(-a, 0, b), p(a, 0, b), p(a, hgt, b), p(-a, hgt, b));
  add_quad(s, name, material, p(a, 0, -b), p(-a, 0, -b), p(-a, hgt, -b), p(a, hgt, -b));
  add_quad(s, name, material, p(-a, 0, -b), p(-a, 0, b), p(-a, hgt, b), p(-a, hgt, -b));
  add_quad(s, name, material, p(a, 0, b), p(a, 0, -b), p(a, hgt, -b), p(a, hgt, b));
  add_quad(s, name, material, p(-a, 0, -b), p(a, 0, -b), p(a, 0, b), p(-a, 0, b));
  Primitive merged = s.primitives[first_primitive];
  merged.index_count = 36;
  s.primitives.resize(first_primitive);
  s.primitives.push_back(merged);
}

}  // namespace arealight

#include <cmath>

#include "renderer/scene/demo.h"

namespace arealight {

void add_sphere(Scene& s, const std::string& name, int material, glm::vec3 centre, float radius,
                int rings) {
  rings = std::max(rings, 2);
  const int segments = 2 * rings;
  const auto base = std::uint32_t(s.vertices.size());
  for (int r = 0; r <= rings; ++r) {
    const float theta = float(r) / float(rings) * 3.14159265f;
    for (int k = 0; k <= segments; ++k) {
      // The seam column repeats the first and the poles are exact, so positions weld shut.
      const float phi = float(k % segments) / float(segments) * 6.2831853f;
      glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      if (r == 0 || r == rings) n = {0.0f, r == 0 ? 1.0f : -1.0f, 0.0f};
      s.vertices.push_back({centre + radius * n, n, {float(k) / float(segments), float(r) / float(rings)}});
    }
  }
  Primitive p;
  p.name = name;
  p.first_index = std::uint32_t(s.indices.size());
  p.material = material;
  const auto row = std::uint32_t(segments + 1);
  for (int r = 0; r < rings; ++r) {
    for (int k = 0; k < segments; ++k) {
      const std::uint32_t a = base + std::uint32_t(r) * row + std::uint32_t(k), b = a + row;
      // The pole rows would make zero-area triangles: one triangle per segment there.
      if (r != 0) s.indices.insert(s.indices.end(), {a, a + 1, b});
      if (r != rings - 1) s.indices.insert(s.indices.end(), {a + 1, b + 1, b});
    }
  }
  p.index_count = std::uint32_t(s.indices.size()) - p.first_index;
  s.primitives.push_back(p);
}

Scene make_sphere_field(int target_triangles) {
  Scene s = make_demo_scene();
  const int grey = add_material(s, "sphere", {0.7f, 0.7f, 0.72f}, 0.5f);
  // n x n spheres of `rings` bands hold n^2 x (4 rings^2 - 2 x 2 rings) triangles.
  const int n = 8;
  const int per_sphere = std::max(8, target_triangles / (n * n));
  // The ring count whose sphere comes nearest the share of each sphere.
  auto tris = [](int r) { return 4 * r * r - 4 * r; };
  int rings = 2;
  while (std::abs(tris(rings + 1) - per_sphere) < std::abs(tris(rings) - per_sphere)) ++rings;
  const float r = 0.05f;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const glm::vec3 c(-0.7f + 1.4f * (float(i) + 0.5f) / float(n), r, -0.7f + 1.4f * (float(j) + 0.5f) / float(n));
      add_sphere(s, "sphere_" + std::to_string(i) + "_" + std::to_string(j), grey, c, r, rings);
    }
  }
  s.name = "sphere_field_" + std::to_string(target_triangles);
  s.finalize();
  return s;
}

}  // namespace arealight
