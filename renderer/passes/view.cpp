#include "renderer/passes/view.h"

#include <cstring>
#include <stdexcept>
#include <string>

#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/multires.h"

namespace arealight {

const NamedOutput* find_output(const NamedOutputs& outputs, const char* name) {
  for (auto it = outputs.rbegin(); it != outputs.rend(); ++it) {
    if (std::strcmp(it->name, name) == 0) return &*it;
  }
  return nullptr;
}

namespace {

// Each debug view: the output it shows, a second one it reads (or none), and its encoding (the
// SHOW_* define of shaders/view.frag). A view at its output's own size draws no coverage.
struct ViewRow {
  View view;
  const char* output;
  const char* second;
  const char* encoding;
  bool own_size;
};
constexpr ViewRow kViews[] = {
    {View::albedo, "albedo", nullptr, "SHOW_COLOR", false},
    {View::normal, "normal", nullptr, "SHOW_UNIT_VECTOR", false},
    {View::depth, "position", nullptr, "SHOW_DEPTH", false},
    {View::emission, "emission", nullptr, "SHOW_RADIANCE", false},
    {View::levels, "gathered_irradiance", nullptr, "SHOW_LEVELS", false},
    {View::refinement, "gathered_irradiance", nullptr, "SHOW_REFINEMENT", true},
    {View::discontinuities, "marks", nullptr, "SHOW_MARKS", false},
    {View::irradiance, "irradiance", nullptr, "SHOW_IRRADIANCE", false},
    {View::visibility, "irradiance", "specular", "SHOW_VISIBILITY", false},
};

const ViewRow& row_of(View v) {
  for (const ViewRow& r : kViews) {
    if (r.view == v) return r;
  }
  throw std::logic_error(std::string("view ") + to_string(v) + " has no row in passes/view.cpp");
}

unsigned texture_of(const NamedOutputs& outputs, const char* name) {
  const NamedOutput* o = name != nullptr ? find_output(outputs, name) : nullptr;
  return o != nullptr ? o->texture : 0;
}

}  // namespace

void ViewPass::run(gl::ProgramCache& programs, const Inputs& in) {
  const ViewRow& row = row_of(in.view);
  const NamedOutput* source = find_output(in.outputs, row.output);
  if (row.own_size && source != nullptr) {
    shown.resize(source->width, source->height);
  } else {
    shown.resize(in.width, in.height);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, shown.fbo.id());
  glViewport(0, 0, shown.width, shown.height);
  gl::Program& prog = programs.get({"fullscreen.vert", "view.frag"}, {row.encoding});
  prog.use();
  glBindTextureUnit(bind::TEX_VIEW, source != nullptr ? source->texture : 0);
  glBindTextureUnit(bind::TEX_VIEW_SECOND, texture_of(in.outputs, row.second));
  glBindTextureUnit(bind::TEX_POSITION, texture_of(in.outputs, "position"));
  glUniform1f(prog.uniform("u_exposure"), in.exposure);
  glUniform1f(prog.uniform("u_max_depth"), in.max_depth);
  glUniform3fv(prog.uniform("u_level_palette"), 9, &kLevelPalette[0][0]);
  glUniform1i(prog.uniform("u_level_count"), 0);
  if (in.layout != nullptr) set_layout_uniforms(prog.id(), *in.layout);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

}  // namespace arealight
