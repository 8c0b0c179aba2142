#include "renderer/passes/refine.h"

#include "renderer/gl/program.h"
#include "renderer/passes/discontinuity.h"
#include "renderer/passes/gather.h"
#include "renderer/passes/multires.h"

namespace arealight {

void bind_pyramid(const DiscontinuityPyramid& pyramid) {
  glBindTextureUnit(3, pyramid.marks.id());
  glBindTextureUnit(4, pyramid.normal_min.id());
  glBindTextureUnit(5, pyramid.normal_max.id());
}

void run_refine(gl::ProgramCache& programs, const MultiresLayout& layout,
                const DiscontinuityPyramid& pyramid, float normal_spread, LightingTargets& target) {
  glBindFramebuffer(GL_FRAMEBUFFER, target.fbo.id());
  glViewport(0, 0, target.width, target.height);
  glClearBufferfi(GL_DEPTH_STENCIL, 0, 1.0f, 0);
  gl::Program& prog = programs.get({"fullscreen.vert", "refine.frag"});
  prog.use();
  set_layout_uniforms(prog.id(), layout);
  glUniform1f(prog.uniform("u_normal_spread"), normal_spread);
  bind_pyramid(pyramid);
  glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
  glEnable(GL_STENCIL_TEST);
  glStencilFunc(GL_ALWAYS, 1, 0xFF);
  glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
  for (int L = 0; L < layout.levels(); ++L) {
    const glm::ivec4 r = layout.rects[std::size_t(L)];
    glViewport(r.x, r.y, r.z, r.w);
    glUniform1i(prog.uniform("u_level"), L);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }
  glDisable(GL_STENCIL_TEST);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
}

}  // namespace arealight
