// RAII owners of GL object names. Only renderer/gl and renderer/passes include GL headers.
#pragma once

#include <epoxy/gl.h>

#include <initializer_list>
#include <utility>

namespace arealight::gl {

// Owns one GL name; Deleter is a function deleting one name.
template <void (*Deleter)(GLuint)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(GLuint id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, 0);
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  GLuint id() const { return id_; }
  explicit operator bool() const { return id_ != 0; }
  void reset() {
    if (id_ != 0) Deleter(id_);
    id_ = 0;
  }

 private:
  GLuint id_ = 0;
};

namespace detail {
inline void delete_texture(GLuint id) { glDeleteTextures(1, &id); }
inline void delete_buffer(GLuint id) { glDeleteBuffers(1, &id); }
inline void delete_framebuffer(GLuint id) { glDeleteFramebuffers(1, &id); }
inline void delete_vertex_array(GLuint id) { glDeleteVertexArrays(1, &id); }
inline void delete_program(GLuint id) { glDeleteProgram(id); }
inline void delete_shader(GLuint id) { glDeleteShader(id); }
inline void delete_query(GLuint id) { glDeleteQueries(1, &id); }
}  // namespace detail

using Texture = Handle<detail::delete_texture>;
using Buffer = Handle<detail::delete_buffer>;
using Framebuffer = Handle<detail::delete_framebuffer>;
using VertexArray = Handle<detail::delete_vertex_array>;
using ProgramHandle = Handle<detail::delete_program>;
using Shader = Handle<detail::delete_shader>;
using Query = Handle<detail::delete_query>;

inline Texture make_texture_2d(GLenum internal_format, int width, int height, int levels = 1) {
  GLuint id = 0;
  glCreateTextures(GL_TEXTURE_2D, 1, &id);
  glTextureStorage2D(id, levels, internal_format, width, height);
  glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, levels > 1 ? GL_LINEAR_MIPMAP_LINEAR : GL_NEAREST);
  glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTextureParameteri(id, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(id, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return Texture(id);
}

inline Buffer make_buffer(GLsizeiptr size, const void* data, GLbitfield flags) {
  GLuint id = 0;
  glCreateBuffers(1, &id);
  glNamedBufferStorage(id, size > 0 ? size : 4, data, flags);
  return Buffer(id);
}

inline Framebuffer make_framebuffer() {
  GLuint id = 0;
  glCreateFramebuffers(1, &id);
  return Framebuffer(id);
}

// A framebuffer drawing into `colours` (attachment i = colours[i]), with an optional depth-stencil.
inline Framebuffer make_framebuffer(std::initializer_list<GLuint> colours, GLuint depth_stencil = 0) {
  Framebuffer fbo = make_framebuffer();
  GLenum bufs[8];
  GLsizei n = 0;
  for (GLuint tex : colours) {
    bufs[n] = GLenum(GL_COLOR_ATTACHMENT0 + n);
    glNamedFramebufferTexture(fbo.id(), bufs[n], tex, 0);
    ++n;
  }
  glNamedFramebufferDrawBuffers(fbo.id(), n, bufs);
  if (depth_stencil != 0) glNamedFramebufferTexture(fbo.id(), GL_DEPTH_STENCIL_ATTACHMENT, depth_stencil, 0);
  return fbo;
}

inline VertexArray make_vertex_array() {
  GLuint id = 0;
  glCreateVertexArrays(1, &id);
  return VertexArray(id);
}

}  // namespace arealight::gl
