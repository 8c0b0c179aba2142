#include "renderer/passes/upsample.h"

#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/discontinuity.h"
#include "renderer/passes/multires.h"
#include "renderer/passes/refine.h"

namespace arealight {

void UpsamplePass::run(gl::ProgramCache& programs, const Inputs& in) {
  const MultiresLayout& layout = in.hierarchy.layout;
  LightingTargets& out = lighting;
  out.resize(layout.width, layout.height);
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  gl::Program& prog = programs.get({"fullscreen.vert", "upsample.frag"});
  prog.use();
  bind_pyramid(prog, in.hierarchy);
  glBindTextureUnit(bind::TEX_GATHERED_IRRADIANCE, in.gathered.irradiance.id());
  glBindTextureUnit(bind::TEX_GATHERED_SPECULAR, in.gathered.specular.id());
  // The level above is read from the same targets being written: the draws touch disjoint
  // blocks, and a texture barrier makes each level's writes visible to the next draw.
  glBindTextureUnit(bind::TEX_UPSAMPLED_IRRADIANCE, out.irradiance.id());
  glBindTextureUnit(bind::TEX_UPSAMPLED_SPECULAR, out.specular.id());
  finest = in.finest;
  for (int L = layout.levels() - 1; L >= in.finest; --L) {
    select_level(prog.id(), layout, L);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glTextureBarrier();
  }
  glBindTextureUnit(bind::TEX_UPSAMPLED_IRRADIANCE, 0);
  glBindTextureUnit(bind::TEX_UPSAMPLED_SPECULAR, 0);
}

NamedOutputs UpsamplePass::outputs() const {
  if (finest > 0) return {};  // no full-resolution lighting
  return lighting.named("irradiance", "specular");
}

}  // namespace arealight
