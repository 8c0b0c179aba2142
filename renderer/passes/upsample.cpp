#include "renderer/passes/upsample.h"

#include "renderer/gl/program.h"
#include "renderer/passes/discontinuity.h"
#include "renderer/passes/gather.h"
#include "renderer/passes/multires.h"
#include "renderer/passes/refine.h"

namespace arealight {

void run_upsample(gl::ProgramCache& programs, const MultiresLayout& layout,
                  const DiscontinuityPyramid& pyramid, float normal_spread,
                  const LightingTargets& gathered, LightingTargets& out) {
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  gl::Program& prog = programs.get({"fullscreen.vert", "upsample.frag"});
  prog.use();
  set_layout_uniforms(prog.id(), layout);
  glUniform1f(prog.uniform("u_normal_spread"), normal_spread);
  bind_pyramid(pyramid);
  glBindTextureUnit(0, gathered.irradiance.id());
  glBindTextureUnit(1, gathered.specular.id());
  // The level above is read from the same targets being written: the draws touch disjoint
  // blocks, and a texture barrier makes each level's writes visible to the next draw.
  glBindTextureUnit(6, out.irradiance.id());
  glBindTextureUnit(7, out.specular.id());
  for (int L = layout.levels() - 1; L >= 0; --L) {
    const glm::ivec4 r = layout.rects[std::size_t(L)];
    glViewport(r.x, r.y, r.z, r.w);
    glUniform1i(prog.uniform("u_level"), L);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glTextureBarrier();
  }
  glBindTextureUnit(6, 0);
  glBindTextureUnit(7, 0);
}

}  // namespace arealight
