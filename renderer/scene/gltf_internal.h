// Shared by the glTF importer's files: tinygltf as configured for it (header-only, no file
// system, no stb; gltf.cpp holds the implementation) and the free functions of the import that
// live in their own files (materials and samplers, punctual lights, compressed meshes). The
// Importer itself and its sandbox are in gltf_importer.h.
#pragma once

// tinygltf 2.7 uses std::ofstream without including <fstream> when TINYGLTF_NO_FS is defined.
#include <fstream>

#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_FS
#include <tiny_gltf.h>

#include <map>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"

namespace arealight::gltf_detail {

// KHR_texture_transform on a textureInfo (its `extensions`), with the textureInfo's texCoord
// (overridden by the extension's own texCoord). Only sets 0 and 1 exist here: a higher set is an
// error. `where` names the textureInfo in errors.
bool read_uv_transform(const tinygltf::ExtensionMap& extensions, int tex_coord, const std::string& where,
                       UvTransform& out, std::string& error);

// A glTF sampler's wrap modes and filters onto a texture.
void apply_sampler(const tinygltf::Sampler& sampler, Texture& out);

// alphaMode and alphaCutoff; BLEND becomes MASK at 0.5 with a warning naming the material.
bool read_alpha(const tinygltf::Material& material, const std::string& where, Material& out,
                std::vector<std::string>& warnings, std::string& error);

// KHR_lights_punctual: at most this many lights in a scene (each is one more VPL per frame).
inline constexpr std::size_t kMaxPunctualLights = 1024;

// KHR_lights_punctual: the lights of every node in the scene (world matrices per node, and which
// nodes the shown scene holds).
bool read_punctual_lights(const tinygltf::Model& model, const std::vector<glm::mat4>& world,
                          const std::vector<bool>& in_scene, Scene& out,
                          std::vector<std::string>& warnings, std::string& error);

// Tangents for normal textures: per-vertex, from the uvs `uv` (one per vertex) accumulated over
// the triangles `tri` (indices into positions/normals), then orthogonalised against the normal.
// Vertices without a usable uv gradient get any tangent perpendicular to their normal.
std::vector<glm::vec4> compute_tangents(const std::vector<glm::vec3>& positions,
                                        const std::vector<glm::vec3>& normals,
                                        const std::vector<glm::vec2>& uv,
                                        const std::vector<std::uint32_t>& tri);

// A KHR_draco_mesh_compression payload, decoded: triangle indices, and per glTF attribute name
// its values (floats, normalized integers mapped as the payload declares) and component count.
struct DracoPrimitive {
  std::size_t vertex_count = 0;
  std::vector<std::uint32_t> indices;
  std::map<std::string, std::vector<float>> attributes;
  std::map<std::string, int> components;
};

// Decodes `size` bytes; `ids` maps glTF attribute names to Draco unique ids. A payload whose
// header (read_draco_header, before libdraco sees it) declares more points or indices than the
// limits (the accessors' counts) is refused before decoding; the decoded counts are checked again.
bool decode_draco(const std::uint8_t* data, std::size_t size, const std::map<std::string, int>& ids,
                  std::size_t max_points, std::size_t max_indices, DracoPrimitive& out, std::string& error);

// An EXT_meshopt_compression bufferView: `count` elements of `stride` bytes decoded from `size`
// bytes (mode ATTRIBUTES, TRIANGLES or INDICES; filter NONE, OCTAHEDRAL, QUATERNION or
// EXPONENTIAL) by Debian's libmeshoptimizer. The caller bounds count x stride.
bool decode_meshopt(const std::uint8_t* data, std::size_t size, std::size_t count, std::size_t stride,
                    const std::string& mode, const std::string& filter, std::vector<std::uint8_t>& out,
                    std::string& error);

}  // namespace arealight::gltf_detail
