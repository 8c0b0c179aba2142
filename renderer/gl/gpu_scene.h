// GPU copies of a scene: one vertex/index buffer pair, and a texture per scene texture. Colour
// textures are sRGB8 with mips; light (emissive) textures are linear RGBA16F with a full mip chain,
// so their mips average radiance exactly.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/scene/scene.h"

namespace arealight {

class RayScene;

class GpuScene {
 public:
  explicit GpuScene(const Scene& scene) { sync(scene); }
  // Re-uploads what changed since the last call (geometry version, texture versions).
  void sync(const Scene& scene);

  GLuint vertex_array() const { return vao_.id(); }
  // The triangles of closed surfaces only (renderer/scene/topology.h), for solid voxelization.
  GLuint solid_vertex_array() const { return solid_vao_.id(); }
  GLsizei solid_index_count() const { return solid_index_count_; }
  // The vertex buffer (Vertex records) and the index buffer of every triangle, for shaders that
  // read them as storage (the world voxelizer), and a vertex array over the same vertices with
  // another element buffer.
  GLuint vertex_buffer() const { return vertices_.id(); }
  GLuint index_buffer() const { return indices_.id(); }
  std::size_t index_count() const { return index_count_; }
  gl::VertexArray make_vertex_array(GLuint element_buffer) const;
  GLuint texture(int index) const {
    return index >= 0 && std::size_t(index) < textures_.size() ? textures_[std::size_t(index)].id() : 0;
  }
  // A serial unique to each upload of texture `index` in this process (0: none): two equal ones
  // are the same texels, whatever GpuScene or GL name holds them.
  std::uint64_t texture_upload(int index) const {
    return index >= 0 && std::size_t(index) < texture_uploads_.size() ? texture_uploads_[std::size_t(index)] : 0;
  }
  std::size_t bytes() const { return bytes_; }
  // The Scene::geometry_version uploaded last.
  std::uint64_t geometry_version() const { return geometry_version_; }
  // The scene's Embree copy for the CPU backend (renderer/cpu/), built by its first CPU frame.
  std::shared_ptr<RayScene>& ray_scene() { return ray_scene_; }
  // This copy's identity for caches of what was made from it, with the versions above (VplCache
  // and the world voxel grid hold it weakly, so a later copy at a freed one's address is not taken
  // for it).
  const std::shared_ptr<const int>& identity() const { return identity_; }

 private:
  void upload_geometry(const Scene& scene);
  void update_vertices(const Scene& scene);
  void upload_texture(const Scene& scene, std::size_t index, bool emissive);

  gl::Buffer vertices_;
  gl::Buffer indices_;
  gl::VertexArray vao_;
  gl::Buffer solid_indices_;
  gl::VertexArray solid_vao_;
  GLsizei solid_index_count_ = 0;
  std::vector<gl::Texture> textures_;
  std::vector<std::uint64_t> texture_versions_;
  std::vector<std::uint64_t> texture_uploads_;
  std::vector<std::size_t> texture_bytes_;
  std::uint64_t geometry_version_ = 0;
  std::size_t vertex_count_ = 0, index_count_ = 0;
  std::size_t geometry_bytes_ = 0;
  std::size_t bytes_ = 0;
  std::shared_ptr<RayScene> ray_scene_;
  std::shared_ptr<const int> identity_ = std::make_shared<const int>(0);
};

}  // namespace arealight
