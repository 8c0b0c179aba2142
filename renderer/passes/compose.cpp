#include "renderer/passes/compose.h"

#include "renderer/gl/program.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/multires.h"

namespace arealight {

void ComposeTargets::resize(int w, int h) {
  if (w == width && h == height && fbo) return;
  width = w;
  height = h;
  radiance = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
  display = gl::make_texture_2d(GL_RGBA8, w, h, 1);
  fbo = gl::make_framebuffer({radiance.id(), display.id()});
}

namespace {
// Must match the VIEW_* constants of shaders/compose.frag.
int view_code(View v) {
  switch (v) {
    case View::final: return 0;
    case View::albedo: return 1;
    case View::normal: return 2;
    case View::depth: return 3;
    case View::emission: return 4;
    case View::levels: return 5;
    case View::refinement: return 6;
    case View::discontinuities: return 7;
    case View::irradiance: return 8;
    case View::visibility: return 9;
  }
  return 0;
}
}  // namespace

void run_compose(gl::ProgramCache& programs, const ComposeInputs& in, ComposeTargets& out) {
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  glViewport(0, 0, out.width, out.height);
  gl::Program& prog = programs.get({"fullscreen.vert", "compose.frag"});
  prog.use();
  glBindTextureUnit(0, in.gbuffer->position.id());
  glBindTextureUnit(1, in.gbuffer->normal.id());
  glBindTextureUnit(2, in.gbuffer->albedo.id());
  glBindTextureUnit(3, in.gbuffer->emission.id());
  glBindTextureUnit(4, in.irradiance);
  glBindTextureUnit(5, in.specular);
  glBindTextureUnit(6, in.aux);
  glUniform1i(prog.uniform("u_view"), view_code(in.view));
  glUniform1f(prog.uniform("u_exposure"), in.exposure);
  glUniform1f(prog.uniform("u_max_depth"), in.max_depth);
  glUniform3fv(prog.uniform("u_level_palette"), 9, &kLevelPalette[0][0]);
  glUniform1i(prog.uniform("u_level_count"), 0);
  if (in.layout != nullptr) set_layout_uniforms(prog.id(), *in.layout);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

void run_accumulate(gl::ProgramCache& programs, const ComposeTargets& sample, bool first, float weight,
                    ComposeTargets& sum) {
  glBindFramebuffer(GL_FRAMEBUFFER, sum.fbo.id());
  glViewport(0, 0, sum.width, sum.height);
  if (first) {
    const float zero[4] = {0, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero);
  }
  gl::Program& prog = programs.get({"fullscreen.vert", "accumulate.frag"});
  prog.use();
  glBindTextureUnit(0, sample.radiance.id());
  glUniform1f(prog.uniform("u_weight"), weight);
  glEnablei(GL_BLEND, 0);
  glBlendFunc(GL_ONE, GL_ONE);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDisablei(GL_BLEND, 0);
}

void run_resolve(gl::ProgramCache& programs, const ComposeTargets& sum, float exposure, ComposeTargets& out) {
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  glViewport(0, 0, out.width, out.height);
  gl::Program& prog = programs.get({"fullscreen.vert", "accumulate.frag"}, {"RESOLVE"});
  prog.use();
  glBindTextureUnit(0, sum.radiance.id());
  glUniform1f(prog.uniform("u_weight"), 1.0f);
  glUniform1f(prog.uniform("u_exposure"), exposure);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

void run_refinement_view(gl::ProgramCache& programs, unsigned gathered_irradiance, float exposure,
                         ComposeTargets& out) {
  glBindFramebuffer(GL_FRAMEBUFFER, out.fbo.id());
  glViewport(0, 0, out.width, out.height);
  gl::Program& prog = programs.get({"fullscreen.vert", "refinement_view.frag"});
  prog.use();
  glBindTextureUnit(0, gathered_irradiance);
  glUniform1f(prog.uniform("u_exposure"), exposure);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

}  // namespace arealight
