// The scene as the renderer sees it: geometry flattened to world space in the rest pose,
// materials, textures, cameras, the node hierarchy (animations and placed nodes move primitives
// from the rest pose: renderer/scene/pose.h) and the area lights.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "renderer/image/image.h"

namespace arealight {

struct Vertex {
  glm::vec3 position{0.0f};  // world space
  glm::vec3 normal{0.0f, 0.0f, 1.0f};  // world space, unit length
  glm::vec2 uv{0.0f};   // TEXCOORD_0
  glm::vec2 uv1{0.0f};  // TEXCOORD_1 (a copy of TEXCOORD_0 when the file has none)
  glm::vec4 color{1.0f};  // COLOR_0, linear RGBA; multiplies the base colour
  // World-space tangent (xyz) and bitangent sign (w), for normal textures: from the file's TANGENT
  // or computed from the uvs the normal texture reads.
  glm::vec4 tangent{1.0f, 0.0f, 0.0f, 1.0f};
};

// glTF sampler wrap modes, per axis.
enum class Wrap { repeat, clamp, mirror };

// A texture: an image plus how its 8-bit values are to be read.
struct Texture {
  std::string name;
  Image image;
  bool srgb = true;  // colour textures (base colour, emissive) are sRGB; data textures are not
  // Bumped whenever the image is replaced (a dynamic light texture), so GPU copies can refresh.
  std::uint64_t version = 1;
  // Wrap per axis: repeat (glTF's default), mirrored repeat, or clamp to the edge (screens: a
  // filtered edge must not take colour from the opposite side).
  Wrap wrap_s = Wrap::repeat;
  Wrap wrap_t = Wrap::repeat;
  // The sampler's filters: magnification nearest or linear; minification nearest or linear
  // within a level, and whether (and how) it uses mips. glTF's defaults are left to the renderer:
  // linear, trilinear.
  bool mag_nearest = false;
  bool min_nearest = false;
  bool min_mipmaps = true;
  bool min_mip_nearest = false;  // between levels: nearest level instead of blending two
};

// Which uv set a texture reads, and KHR_texture_transform's affine map of it.
struct UvTransform {
  int tex_coord = 0;  // 0 or 1
  glm::vec2 offset{0.0f};
  float rotation = 0.0f;  // radians, counter-clockwise in uv space as the extension defines it
  glm::vec2 scale{1.0f};
  // uv' = T(offset) * R(rotation) * S(scale) * uv, as a 3x3 matrix on (u, v, 1).
  glm::mat3 matrix() const;
  glm::vec2 apply(const Vertex& v) const;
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
  // Tangent-space normal texture (linear), its scale on the xy perturbation.
  int normal_texture = -1;
  float normal_scale = 1.0f;
  // Occlusion texture (R, linear): multiplies the gathered light reflected by the base colour,
  // lerped towards 1 by (1 - strength). An approximation: the VPLs' own visibility is exact.
  int occlusion_texture = -1;
  float occlusion_strength = 1.0f;
  UvTransform base_color_uv, metallic_roughness_uv, emissive_uv, normal_uv, occlusion_uv;
  // alphaMode MASK: fragments whose alpha (base colour factor x texture x vertex colour) is below
  // the cutoff are not surfaces at all (G-buffer, voxels, the reference's rays). BLEND is read as
  // MASK at 0.5.
  bool alpha_mask = false;
  float alpha_cutoff = 0.5f;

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

// A node's local transform as a client places it (PATCH .../nodes/{node}): TRS, or a matrix.
struct NodeTransform {
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 scale{1.0f};
  bool has_matrix = false;  // when true, `matrix` is the local transform and TRS is unused
  glm::mat4 matrix{1.0f};
};

// The transform below is the file's: vertices are flattened to world space with it (the rest
// pose). Animations and `placed` move the node from there at render time (renderer/scene/pose.h).
struct Node {
  std::string name;
  int parent = -1;
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 scale{1.0f};
  bool has_matrix = false;  // when true, `matrix` is the local transform and TRS is unused
  glm::mat4 matrix{1.0f};
  int camera = -1;  // index into Scene::cameras
  // Set by a client: replaces the local transform, over any animation of the node.
  std::optional<NodeTransform> placed;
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

// KHR_lights_punctual: a light with no surface, placed by its node. Point and spot lights become
// one VPL each; a directional light is a VPL at infinity.
struct PunctualLight {
  enum class Type { point, spot, directional } type = Type::point;
  std::string name;
  glm::vec3 color{1.0f};  // linear
  float intensity = 1.0f;  // candela (point, spot) or lux (directional)
  float range = 0.0f;      // 0: infinite; else the smooth cut-off distance
  float inner_cone = 0.0f;  // spot: radians from the axis, full intensity within
  float outer_cone = 0.7853981634f;  // spot: none beyond
  glm::vec3 position{0.0f};  // world
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  // world, unit: the way the light travels (-Z of its node)
  int node = -1;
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
  std::vector<PunctualLight> punctual_lights;
  Bounds bounds;
  // Bumped whenever vertices, indices, primitives or materials change (add_rect_light bumps it),
  // so GPU copies can refresh.
  std::uint64_t geometry_version = 1;
  // Set on posed copies only (renderer/scene/pose.h), else empty: the rest pose's vertex positions
  // (shared, never written; one more element than `vertices`, so the last can be read as 16
  // bytes), and per primitive the transform that moved its vertices from there (identity at
  // rest), so a ray caster may keep a hierarchy per moving node built once at rest. Whoever edits
  // a posed copy's vertices, indices or primitives resets both.
  std::shared_ptr<const std::vector<glm::vec3>> rest_positions;
  std::vector<glm::mat4> motions;

  std::size_t triangle_count() const { return indices.size() / 3; }
  // Whether any material is alpha-masked (its holes then leave the G-buffer, voxels and rays).
  bool has_alpha_mask() const {
    for (const Material& m : materials)
      if (m.alpha_mask) return true;
    return false;
  }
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
