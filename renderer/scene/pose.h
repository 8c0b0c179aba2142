// Posing: where the scene's nodes, and the primitives and punctual lights they carry, stand at a
// scene time. A scene's vertices are flattened to world space in the rest pose (the file's node
// transforms); glTF node animations and nodes a client placed move whole primitives from there,
// each by its node's world matrix at that time times the inverse of its rest world matrix.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "renderer/scene/scene.h"

namespace arealight {

// A node's local matrix from its own transform (the file's TRS or matrix).
glm::mat4 local_matrix(const Node& node);
glm::mat4 local_matrix(const NodeTransform& transform);

// World matrices of every node, from a local matrix per node (parents applied; a node on a
// parent cycle, which the importer refuses, stops at the cycle).
std::vector<glm::mat4> world_matrices(const Scene& scene, const std::vector<glm::mat4>& local);
// The rest pose: the file's transforms, no animation, no placed node.
std::vector<glm::mat4> rest_world_matrices(const Scene& scene);
// At scene time `t` (seconds): every animation sampled at animation_time(), in order, then the
// transforms clients placed (which win over animations).
std::vector<glm::mat4> posed_world_matrices(const Scene& scene, double t);

// The time at which an animation is sampled at scene time `t`: `t` itself up to the animation's
// duration (negative times hold the first key), then `t` modulo the duration, so animations loop.
float animation_time(const Animation& animation, double t);

// Whether any animation moves a node that carries a primitive or a punctual light (itself or
// through an ancestor): such a scene changes with scene time.
bool animates_geometry(const Scene& scene);
// Whether any node was placed by a client.
bool has_placed_nodes(const Scene& scene);

// Geometry versions of one shape differ in vertex data only (same vertex and index arrays
// sizes, same triangles): a posed copy's version names the shape of the scene it was posed from
// (unless a mirroring transform swapped windings), so a GPU copy may rewrite just its vertices.
// A scene's own version is its own shape.
std::uint64_t geometry_shape(std::uint64_t geometry_version);

// Poses scenes for rendering, keeping one posed copy. Not thread-safe: one per render thread (or
// per scene on it). The copy shares nothing with the scene it was posed from, so posing never
// writes to a scene another thread reads.
class ScenePoser {
 public:
  // The scene as it stands at scene time `t`: `scene` itself when every primitive and punctual
  // light is in its rest pose (so a scene that does not move renders exactly as before), else the
  // posed copy (valid until the next call), whose geometry_version changes whenever its vertices
  // did. Only primitives whose transform changed since the last call are transformed again. The
  // copy carries the rest positions and each primitive's transform from them (Scene::motions).
  const Scene& pose(const Scene& scene, double t);
  // Bytes the posed copy holds (vertices, indices, textures, rest positions).
  std::size_t bytes() const { return copy_ ? posed_.byte_size() : 0; }
  // Drops the posed copy.
  void clear();

 private:
  // Rebuilds the copy from `scene` (its vertices in the rest pose).
  void rebuild(const Scene& scene);
  void sync_small(const Scene& scene);

  Scene posed_;
  bool copy_ = false;
  // What the copy was made from: the source's address, geometry version and array sizes.
  const Scene* source_ = nullptr;
  std::uint64_t source_version_ = 0;
  std::size_t source_vertices_ = 0, source_indices_ = 0, source_primitives_ = 0;
  std::uint64_t shape_ = 0;  // of the posed copy's versions (geometry_shape)
  // Per primitive: its vertex range [first, last] (last < first: none, or shared with a primitive
  // of another node: it cannot move alone), and the transform its posed vertices carry now.
  std::vector<std::uint32_t> first_vertex_, last_vertex_;
  std::vector<std::optional<glm::mat4>> applied_;
  std::vector<bool> flipped_;  // its winding is swapped (a mirroring transform)
};

}  // namespace arealight
