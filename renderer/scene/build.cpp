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
