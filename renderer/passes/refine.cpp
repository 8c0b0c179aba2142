#include "renderer/passes/refine.h"

#include <string>
#include <vector>

#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/discontinuity.h"
#include "renderer/passes/multires.h"

namespace arealight {

void bind_pyramid(const gl::Program& program, const PyramidInputs& in) {
  set_layout_uniforms(program.id(), in.layout);
  glUniform1f(program.uniform("u_normal_spread"), in.normal_spread);
  glBindTextureUnit(bind::TEX_MARKS, in.pyramid.marks.id());
  glBindTextureUnit(bind::TEX_NORMAL_MIN, in.pyramid.normal_min.id());
  glBindTextureUnit(bind::TEX_NORMAL_MAX, in.pyramid.normal_max.id());
}

void RefinePass::run(gl::ProgramCache& programs, const Inputs& in) {
  const MultiresLayout& layout = in.layout;
  if (layout.width != width || layout.height != height || !fbo) {
    width = layout.width;
    height = layout.height;
    stencil = gl::make_texture_2d(GL_DEPTH24_STENCIL8, width, height, 1);
    fbo = gl::make_framebuffer({}, stencil.id());
  }
  glBindFramebuffer(GL_FRAMEBUFFER, fbo.id());
  glViewport(0, 0, width, height);
  glClearBufferfi(GL_DEPTH_STENCIL, 0, 1.0f, 0);
  // The marked texels are listed too, unless the list would not fit (the gather then draws over
  // the stencil).
  list.valid = MarkedList::fits(layout);
  std::vector<std::string> defines;
  if (list.valid) defines.push_back("MARKED_LIST");
  gl::Program& prog = programs.get({"fullscreen.vert", "refine.frag"}, defines);
  prog.use();
  bind_pyramid(prog, in);
  if (list.valid) list.begin(layout);
  glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
  glEnable(GL_STENCIL_TEST);
  glStencilFunc(GL_ALWAYS, 1, 0xFF);
  glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
  for (int L = 0; L < layout.levels(); ++L) {
    select_level(prog.id(), layout, L);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }
  glDisable(GL_STENCIL_TEST);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  if (list.valid) list.end(programs);
}

}  // namespace arealight
