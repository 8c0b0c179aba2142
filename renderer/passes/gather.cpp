#include "renderer/passes/gather.h"

#include <string>

#include "renderer/gl/program.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/multires.h"
#include "renderer/passes/voxelize.h"

namespace arealight {

void LightingTargets::resize(int w, int h, bool with_stencil) {
  if (w == width && h == height && fbo && (bool(depth_stencil) == with_stencil)) return;
  width = w;
  height = h;
  irradiance = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
  specular = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
  depth_stencil = with_stencil ? gl::make_texture_2d(GL_DEPTH24_STENCIL8, w, h, 1) : gl::Texture();
  fbo = gl::make_framebuffer({irradiance.id(), specular.id()}, depth_stencil.id());
}

namespace {

gl::Program& bind_gather(gl::ProgramCache& programs, const GatherInputs& in, bool multires) {
  std::vector<std::string> defines;
  if (multires) defines.push_back("MULTIRES");
  if (in.voxels != nullptr) {
    defines.push_back("VISIBILITY");
    for (const std::string& d : voxel_defines(*in.voxels, in.march)) defines.push_back(d);
  }
  gl::Program& prog = programs.get({"fullscreen.vert", "gather.frag"}, defines);
  prog.use();
  if (in.voxels != nullptr) bind_voxel_grid(prog.id(), *in.voxels, in.march_samples);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, in.vpl_buffer);
  glBindTextureUnit(0, in.gbuffer->position.id());
  glBindTextureUnit(1, in.gbuffer->normal.id());
  glBindTextureUnit(2, in.gbuffer->albedo.id());
  glUniform1i(prog.uniform("u_vpl_count"), in.vpl_count);
  glUniform3f(prog.uniform("u_eye"), in.eye.x, in.eye.y, in.eye.z);
  return prog;
}

}  // namespace

void run_gather_full(gl::ProgramCache& programs, const GatherInputs& in, LightingTargets& out) {
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  glViewport(0, 0, out.width, out.height);
  bind_gather(programs, in, false);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

std::vector<gl::Query> run_gather_multires(gl::ProgramCache& programs, const GatherInputs& in,
                                           const MultiresLayout& layout, LightingTargets& out) {
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  glViewport(0, 0, out.width, out.height);
  const float zero[4] = {0, 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, zero);
  glClearBufferfv(GL_COLOR, 1, zero);
  gl::Program& prog = bind_gather(programs, in, true);
  set_layout_uniforms(prog.id(), layout);
  glEnable(GL_STENCIL_TEST);
  glStencilFunc(GL_EQUAL, 1, 0xFF);
  glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
  std::vector<gl::Query> queries;
  for (int L = 0; L < layout.levels(); ++L) {
    const glm::ivec4 r = layout.rects[std::size_t(L)];
    glViewport(r.x, r.y, r.z, r.w);
    glUniform1i(prog.uniform("u_level"), L);
    GLuint q = 0;
    glCreateQueries(GL_SAMPLES_PASSED, 1, &q);
    queries.emplace_back(q);
    glBeginQuery(GL_SAMPLES_PASSED, q);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glEndQuery(GL_SAMPLES_PASSED);
  }
  glDisable(GL_STENCIL_TEST);
  return queries;
}

std::vector<std::uint64_t> gathered_counts(const std::vector<gl::Query>& queries) {
  std::vector<std::uint64_t> counts;
  for (const gl::Query& q : queries) {
    GLuint64 n = 0;
    glGetQueryObjectui64v(q.id(), GL_QUERY_RESULT, &n);
    counts.push_back(n);
  }
  return counts;
}

}  // namespace arealight
