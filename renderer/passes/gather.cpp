#include "renderer/passes/gather.h"

#include <algorithm>
#include <string>

#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/multires.h"
#include "renderer/passes/voxelize.h"

namespace arealight {

void LightingTargets::resize(int w, int h, unsigned depth_stencil) {
  if (w == width && h == height && fbo && depth_stencil == stencil) return;
  width = w;
  height = h;
  stencil = depth_stencil;
  irradiance = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
  specular = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
  fbo = gl::make_framebuffer({irradiance.id(), specular.id()}, depth_stencil);
}

NamedOutputs LightingTargets::named(const char* irradiance_name, const char* specular_name) const {
  return {{irradiance_name, irradiance.id(), width, height},
          {specular_name, specular.id(), width, height}};
}

namespace {

gl::Program& bind_gather(gl::ProgramCache& programs, const GatherPass::Inputs& in, bool multires) {
  std::vector<std::string> defines;
  if (multires) defines.push_back("MULTIRES");
  if (in.voxels != nullptr) {
    defines.push_back("VISIBILITY");
    for (const std::string& d : voxel_defines(*in.voxels, in.march)) defines.push_back(d);
  }
  gl::Program& prog = programs.get({"fullscreen.vert", "gather.frag"}, defines);
  prog.use();
  if (in.voxels != nullptr) bind_voxel_grid(prog.id(), *in.voxels, in.march_samples);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VPLS, in.vpl_buffer);
  glBindTextureUnit(bind::TEX_POSITION, in.gbuffer.position.id());
  glBindTextureUnit(bind::TEX_NORMAL, in.gbuffer.normal.id());
  glBindTextureUnit(bind::TEX_ALBEDO, in.gbuffer.albedo.id());
  glBindTextureUnit(bind::TEX_EMISSION, in.gbuffer.emission.id());
  glUniform3f(prog.uniform("u_eye"), in.eye.x, in.eye.y, in.eye.z);
  return prog;
}

// Draws the bound gather once per VPL run, adding them up. A non-zero `samples_query` counts the
// texels of the first run (every run shades the same ones).
void draw_vpl_runs(const gl::Program& prog, const GatherPass::Inputs& in,
                   GLuint samples_query = 0) {
  std::vector<std::pair<int, int>> runs = in.runs;
  if (runs.empty()) runs.push_back({0, in.vpl_count});
  glEnablei(GL_BLEND, 0);
  glEnablei(GL_BLEND, 1);
  glBlendFunc(GL_ONE, GL_ONE);
  for (std::size_t r = 0; r < runs.size(); ++r) {
    glUniform1i(prog.uniform("u_vpl_first"), runs[r].first);
    glUniform1i(prog.uniform("u_vpl_count"), runs[r].second);
    if (r == 0 && samples_query != 0) glBeginQuery(GL_SAMPLES_PASSED, samples_query);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    if (r == 0 && samples_query != 0) glEndQuery(GL_SAMPLES_PASSED);
  }
  glDisablei(GL_BLEND, 0);
  glDisablei(GL_BLEND, 1);
}

// Zeroes both lighting targets of the bound framebuffer: every draw then adds to them.
void clear_lighting() {
  const float zero[4] = {0, 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, zero);
  glClearBufferfv(GL_COLOR, 1, zero);
}

}  // namespace

int march_bound(const VoxelGrid* voxels, March march, int march_samples) {
  if (voxels == nullptr) return 0;
  if (march == March::jitter) return march_samples;
  // The frustum walk tests each column's slices in a loop over its layers of 128.
  return voxels->space == VoxelSpace::world ? 4 * voxels->res + 16 : (2 * voxels->res + 2) * (1 + voxels->layers());
}

void GatherPass::run(gl::ProgramCache& programs, const Inputs& in) {
  multires = in.layout != nullptr;
  queries.clear();
  if (multires) {
    lighting.resize(in.layout->width, in.layout->height, in.stencil);
  } else {
    lighting.resize(in.gbuffer.width, in.gbuffer.height);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, lighting.fbo.id());
  glViewport(0, 0, lighting.width, lighting.height);
  clear_lighting();
  gl::Program& prog = bind_gather(programs, in, multires);
  if (!multires) {
    draw_vpl_runs(prog, in);
    return;
  }
  const MultiresLayout& layout = *in.layout;
  set_layout_uniforms(prog.id(), layout);
  glEnable(GL_STENCIL_TEST);
  glStencilFunc(GL_EQUAL, 1, 0xFF);
  glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
  for (int L = 0; L < layout.levels(); ++L) {
    select_level(prog.id(), layout, L);
    GLuint q = 0;
    glCreateQueries(GL_SAMPLES_PASSED, 1, &q);
    queries.emplace_back(q);
    draw_vpl_runs(prog, in, q);
  }
  glDisable(GL_STENCIL_TEST);
}

NamedOutputs GatherPass::outputs() const {
  return multires ? lighting.named("gathered_irradiance", "gathered_specular")
                  : lighting.named("irradiance", "specular");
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
