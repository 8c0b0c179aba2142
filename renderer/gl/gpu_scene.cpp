#include "renderer/gl/gpu_scene.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstddef>

#include "renderer/scene/pose.h"
#include "renderer/scene/topology.h"

namespace arealight {
namespace {

int mip_count(int w, int h) {
  int levels = 1;
  while ((w >> levels) > 0 || (h >> levels) > 0) ++levels;
  return levels;
}

}  // namespace

gl::VertexArray GpuScene::make_vertex_array(GLuint elements) const {
  gl::VertexArray vao = gl::make_vertex_array();
  glVertexArrayVertexBuffer(vao.id(), 0, vertices_.id(), 0, sizeof(Vertex));
  glVertexArrayElementBuffer(vao.id(), elements);
  const GLuint offsets[6] = {offsetof(Vertex, position), offsetof(Vertex, normal), offsetof(Vertex, uv),
                             offsetof(Vertex, uv1),      offsetof(Vertex, color),  offsetof(Vertex, tangent)};
  const GLint sizes[6] = {3, 3, 2, 2, 4, 4};
  for (GLuint a = 0; a < 6; ++a) {
    glEnableVertexArrayAttrib(vao.id(), a);
    glVertexArrayAttribFormat(vao.id(), a, sizes[a], GL_FLOAT, GL_FALSE, offsets[a]);
    glVertexArrayAttribBinding(vao.id(), a, 0);
  }
  return vao;
}

void GpuScene::upload_geometry(const Scene& scene) {
  // Dynamic: moving geometry rewrites the vertices in place (update_vertices).
  vertices_ = gl::make_buffer(GLsizeiptr(scene.vertices.size() * sizeof(Vertex)),
                              scene.vertices.data(), GL_DYNAMIC_STORAGE_BIT);
  vertex_count_ = scene.vertices.size();
  index_count_ = scene.indices.size();
  indices_ = gl::make_buffer(GLsizeiptr(scene.indices.size() * sizeof(std::uint32_t)),
                             scene.indices.data(), 0);
  const std::vector<std::uint32_t> solid = closed_surface_indices(scene);
  solid_indices_ = gl::make_buffer(GLsizeiptr(solid.size() * sizeof(std::uint32_t)), solid.data(), 0);
  solid_index_count_ = GLsizei(solid.size());
  vao_ = make_vertex_array(indices_.id());
  solid_vao_ = make_vertex_array(solid_indices_.id());
  geometry_bytes_ = scene.vertices.size() * sizeof(Vertex) + (scene.indices.size() + solid.size()) * 4;
  geometry_version_ = scene.geometry_version;
}

void GpuScene::update_vertices(const Scene& scene) {
  glNamedBufferSubData(vertices_.id(), 0, GLsizeiptr(scene.vertices.size() * sizeof(Vertex)),
                       scene.vertices.data());
  geometry_version_ = scene.geometry_version;
}

void GpuScene::upload_texture(const Scene& scene, std::size_t index, bool emissive) {
  const Texture& tex = scene.textures[index];
  const Image& im = tex.image;
  if (im.empty()) {
    textures_[index].reset();
    texture_bytes_[index] = 0;
    return;
  }
  const int levels = mip_count(im.width, im.height);
  const bool linear_float = emissive || im.is_float();
  const GLenum internal = linear_float ? GL_RGBA16F : (tex.srgb ? GL_SRGB8_ALPHA8 : GL_RGBA8);
  gl::Texture t = gl::make_texture_2d(internal, im.width, im.height, levels);
  const GLuint id = t.id();
  auto wrap = [](Wrap w) -> GLint {
    return w == Wrap::clamp ? GL_CLAMP_TO_EDGE : w == Wrap::mirror ? GL_MIRRORED_REPEAT : GL_REPEAT;
  };
  glTextureParameteri(id, GL_TEXTURE_WRAP_S, wrap(tex.wrap_s));
  glTextureParameteri(id, GL_TEXTURE_WRAP_T, wrap(tex.wrap_t));
  // Light textures keep trilinear filtering: their mips are what each VPL reads.
  const bool sampled = !emissive;
  glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, sampled && tex.mag_nearest ? GL_NEAREST : GL_LINEAR);
  GLint min = GL_LINEAR_MIPMAP_LINEAR;
  if (sampled) {
    if (!tex.min_mipmaps) min = tex.min_nearest ? GL_NEAREST : GL_LINEAR;
    else if (tex.min_mip_nearest) min = tex.min_nearest ? GL_NEAREST_MIPMAP_NEAREST : GL_LINEAR_MIPMAP_NEAREST;
    else min = tex.min_nearest ? GL_NEAREST_MIPMAP_LINEAR : GL_LINEAR_MIPMAP_LINEAR;
  }
  glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, min);
  // Images are stored top row first; glTF's uv (0,0) is the image's top-left, which GL addresses
  // as t = 0 when the first row uploaded is the top row. So no flip is needed.
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (im.is_float()) {
    glTextureSubImage2D(id, 0, 0, 0, im.width, im.height, GL_RGBA, GL_FLOAT, im.rgba32f.data());
  } else if (linear_float) {
    // Light textures: decode sRGB on the CPU so mips average linear radiance.
    const std::vector<float> lin = linear_rgba(im, tex.srgb);
    glTextureSubImage2D(id, 0, 0, 0, im.width, im.height, GL_RGBA, GL_FLOAT, lin.data());
  } else {
    glTextureSubImage2D(id, 0, 0, 0, im.width, im.height, GL_RGBA, GL_UNSIGNED_BYTE, im.rgba8.data());
  }
  glGenerateTextureMipmap(id);
  textures_[index] = std::move(t);
  static std::atomic<std::uint64_t> uploads{0};
  texture_uploads_[index] = ++uploads;
  const std::size_t texel_bytes = linear_float ? 8 : 4;
  texture_bytes_[index] = std::size_t(double(im.pixel_count() * texel_bytes) * 4.0 / 3.0);
}

void GpuScene::sync(const Scene& scene) {
  if (geometry_version_ != scene.geometry_version || !vao_) {
    // Moving geometry (a posed copy of the same shape): the triangles, and so the closed surfaces,
    // are the same; only the vertices are written again.
    if (vao_ && geometry_shape(geometry_version_) == geometry_shape(scene.geometry_version) &&
        vertex_count_ == scene.vertices.size() && index_count_ == scene.indices.size()) {
      update_vertices(scene);
    } else {
      upload_geometry(scene);
    }
  }
  std::vector<bool> emissive(scene.textures.size(), false);
  for (const Material& m : scene.materials) {
    if (m.emissive_texture >= 0 && std::size_t(m.emissive_texture) < emissive.size()) {
      emissive[std::size_t(m.emissive_texture)] = true;
    }
  }
  textures_.resize(scene.textures.size());
  texture_versions_.resize(scene.textures.size(), 0);
  texture_uploads_.resize(scene.textures.size(), 0);
  texture_bytes_.resize(scene.textures.size(), 0);
  for (std::size_t i = 0; i < scene.textures.size(); ++i) {
    if (texture_versions_[i] != scene.textures[i].version) {
      upload_texture(scene, i, emissive[i]);
      texture_versions_[i] = scene.textures[i].version;
    }
  }
  bytes_ = geometry_bytes_;
  for (std::size_t b : texture_bytes_) bytes_ += b;
}

}  // namespace arealight
