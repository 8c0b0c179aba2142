#include "renderer/passes/compose.h"

#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/gather.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/refine.h"

namespace arealight {

void ComposeTargets::resize(int w, int h) {
  if (w == width && h == height && fbo) return;
  width = w;
  height = h;
  radiance = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
  display = gl::make_texture_2d(GL_RGBA8, w, h, 1);
  fbo = gl::make_framebuffer({radiance.id(), display.id()});
}

void ComposePass::run(gl::ProgramCache& programs, const Inputs& in) {
  composed.resize(in.gbuffer.width, in.gbuffer.height);
  glBindFramebuffer(GL_FRAMEBUFFER, composed.fbo.id());
  glViewport(0, 0, composed.width, composed.height);
  const UpsampledLighting* up = in.upsampled;
  gl::Program& prog = up != nullptr
                          ? programs.get({"fullscreen.vert", "compose.frag"}, {"UPSAMPLE"})
                          : programs.get({"fullscreen.vert", "compose.frag"});
  prog.use();
  glBindTextureUnit(bind::TEX_POSITION, in.gbuffer.position.id());
  glBindTextureUnit(bind::TEX_ALBEDO, in.gbuffer.albedo.id());
  glBindTextureUnit(bind::TEX_EMISSION, in.gbuffer.emission.id());
  if (up != nullptr) {
    bind_pyramid(prog, up->hierarchy);
    glBindTextureUnit(bind::TEX_GATHERED_IRRADIANCE, up->gathered.irradiance.id());
    glBindTextureUnit(bind::TEX_GATHERED_SPECULAR, up->gathered.specular.id());
    glBindTextureUnit(bind::TEX_UPSAMPLED_IRRADIANCE, up->upsampled.irradiance.id());
    glBindTextureUnit(bind::TEX_UPSAMPLED_SPECULAR, up->upsampled.specular.id());
  } else {
    glBindTextureUnit(bind::TEX_IRRADIANCE, in.irradiance);
    glBindTextureUnit(bind::TEX_SPECULAR, in.specular);
  }
  glUniform1f(prog.uniform("u_exposure"), in.exposure);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

NamedOutputs ComposePass::outputs() const {
  return {{"radiance", composed.radiance.id(), composed.width, composed.height},
          {"display", composed.display.id(), composed.width, composed.height}};
}

void AccumulatePass::run(gl::ProgramCache& programs, const Inputs& in) {
  sum.resize(in.sample.width, in.sample.height);
  glBindFramebuffer(GL_FRAMEBUFFER, sum.fbo.id());
  glViewport(0, 0, sum.width, sum.height);
  if (in.first) {
    const float zero[4] = {0, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero);
  }
  gl::Program& prog = programs.get({"fullscreen.vert", "accumulate.frag"});
  prog.use();
  glBindTextureUnit(bind::TEX_RADIANCE, in.sample.radiance.id());
  glUniform1f(prog.uniform("u_weight"), in.weight);
  glEnablei(GL_BLEND, 0);
  glBlendFunc(GL_ONE, GL_ONE);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDisablei(GL_BLEND, 0);
  if (in.resolve_into == nullptr) return;
  ComposeTargets& out = *in.resolve_into;
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  glViewport(0, 0, out.width, out.height);
  gl::Program& resolve = programs.get({"fullscreen.vert", "accumulate.frag"}, {"RESOLVE"});
  resolve.use();
  glBindTextureUnit(bind::TEX_RADIANCE, sum.radiance.id());
  glUniform1f(resolve.uniform("u_weight"), 1.0f);
  glUniform1f(resolve.uniform("u_exposure"), in.exposure);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

}  // namespace arealight
