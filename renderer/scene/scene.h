// The scene as the renderer sees it: geometry flattened to world space, materials, textures,
// cameras, the node hierarchy (for animations) and the area lights.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "renderer/image/image.h"

namespace arealight {

struct Vertex {
  glm::vec3 position{0.0f};  // world space
  glm::vec3 normal{0.0f, 0.0f, 1.0f};  // world space, unit length
  glm::vec2 uv{0.0f};
};

// A texture: an image plus how its 8-bit values are to be read.
struct Texture {
  std::string name;
  Image image;
  bool srgb = true;  // colour textures (base colour, emissive) are sRGB; data textures are not
  // Wrap: repeat (glTF's default) or clamp to the edge (screens: a filtered edge must not take
  // colour from the opposite side).
  bool repeat = true;
  // Bumped whenever the image is replaced (a dynamic light texture), so GPU copies can refresh.
  std::uint64_t version = 1;
};

struct Material {
  std::string name;
  glm::vec4 base_color_factor{1.0f};
  int base_color_texture = -1;  // index into Scene::textures, -1 for none
  float metallic = 0.0f;
  float roughness = 1.0f;
  int metallic_roughness_texture = -1;  // glTF: G = roughness, B = metallic (linear)
  glm::vec3 emissive_factor{0.0f};
  int emissive_texture = -1;  // sRGB
  float emissive_strength = 1.0f;  // KHR_materials_emissive_strength
  // Normal-incidence reflectance of the dielectric (non-metal) specular lobe: 0.04 (ior 1.5) unless
  // KHR_materials_ior / KHR_materials_specular say otherwise (0 for no specular at all).
  float dielectric_f0 = 0.04f;
  bool double_sided = false;

  bool is_emissive() const {
    return emissive_strength > 0.0f &&
           (emissive_factor.r > 0.0f || emissive_factor.g > 0.0f || emissive_factor.b > 0.0f);
  }
};

// A run of triangles of one material: indices [first_index, first_index + index_count) of
// Scene::indices (always a multiple of 3), each naming a vertex of Scene::vertices.
struct Primitive {
  std::string name;  // "<mesh name>/<primitive index>"
  std::uint32_t first_index = 0;
  std::uint32_t index_count = 0;
  int material = -1;  // -1: the default material (white, rough, not emissive)
  int node = -1;
};

struct Camera {
  std::string name;
  glm::vec3 eye{0.0f, 0.0f, 5.0f};
  glm::vec3 target{0.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float yfov_deg = 45.0f;
  float znear = 0.05f;
  float zfar = 1000.0f;
  int node = -1;  // glTF node carrying it, -1 if not from a node
};

struct Node {
  std::string name;
  int parent = -1;
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 scale{1.0f};
  bool has_matrix = false;  // when true, `matrix` is the local transform and TRS is unused
  glm::mat4 matrix{1.0f};
  int camera = -1;  // index into Scene::cameras
};

struct AnimationChannel {
  int node = -1;
  enum class Path { translation, rotation, scale } path = Path::translation;
  enum class Interpolation { linear, step, cubic_spline } interpolation = Interpolation::linear;
  std::vector<float> times;  // seconds, increasing
  // translation/scale: xyz in .xyz; rotation: quaternion as (x, y, z, w). For cubic_spline,
  // three entries per key (in-tangent, value, out-tangent), as glTF stores them.
  std::vector<glm::vec4> values;
};

struct Animation {
  std::string name;
  std::vector<AnimationChannel> channels;
  float duration = 0.0f;  // last key time over all channels
};

// An emissive primitive is an area light.
struct AreaLight {
  std::string name;
  int primitive = -1;  // index into Scene::primitives; its material is emissive
  float area = 0.0f;  // world-space surface area of its triangles
};

struct Bounds {
  glm::vec3 min{0.0f};
  glm::vec3 max{0.0f};
  glm::vec3 center() const { return 0.5f * (min + max); }
  glm::vec3 extent() const { return max - min; }
};

struct Scene {
  std::string name;
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;
  std::vector<Primitive> primitives;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  std::vector<Camera> cameras;
  std::vector<Node> nodes;
  std::vector<Animation> animations;
  std::vector<AreaLight> lights;
  Bounds bounds;
  // Bumped whenever vertices, indices, primitives or materials change (add_rect_light bumps it),
  // so GPU copies can refresh.
  std::uint64_t geometry_version = 1;

  std::size_t triangle_count() const { return indices.size() / 3; }
  // Recomputes bounds from the vertices and the light list (with areas) from the emissive
  // primitives. Loaders and builders call it last.
  void finalize();
  // Adds a rectangle light (two triangles, an emissive material, optional texture) and returns
  // the index of its AreaLight. `center`, unit `normal` (the side it emits to), `up` within the
  // plane; `size` = (width, height) in world units.
  int add_rect_light(const std::string& name, glm::vec3 center, glm::vec3 normal, glm::vec3 up,
                     glm::vec2 size, glm::vec3 emissive, float strength, int texture = -1);
  // World transform of a node (parents applied).
  glm::mat4 node_world_matrix(int node) const;
  // Bytes held by vertex, index and texture data (for memory budgets).
  std::size_t byte_size() const;
};

// A camera that frames the scene's bounds from the front (+Z side), looking at the centre.
Camera frame_bounds(const Bounds& b, float yfov_deg = 45.0f, float aspect = 1.0f);

}  // namespace arealight
