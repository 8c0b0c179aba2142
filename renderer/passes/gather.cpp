#include "renderer/passes/gather.h"

#include <algorithm>
#include <cstddef>
#include <string>

#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/compact.h"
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

// Uses and binds the gather program of `stages` (the fragment gather, or the compute gather over
// the compacted list) with its inputs.
gl::Program& bind_gather(gl::ProgramCache& programs, const GatherPass::Inputs& in,
                         const std::vector<std::string>& stages, bool multires_define) {
  std::vector<std::string> defines;
  if (multires_define) defines.push_back("MULTIRES");
  if (in.voxels != nullptr) {
    defines.push_back("VISIBILITY");
    for (const std::string& d : voxel_defines(*in.voxels, in.march)) defines.push_back(d);
  }
  gl::Program& prog = programs.get(stages, defines);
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

// The VPL runs of a gather: the given ones, or one run of every VPL.
std::vector<std::pair<int, int>> runs_of(const GatherPass::Inputs& in) {
  std::vector<std::pair<int, int>> runs = in.runs;
  if (runs.empty()) runs.push_back({0, in.vpl_count});
  return runs;
}

// Draws the bound gather once per VPL run, adding them up. A non-zero `samples_query` counts the
// texels of the first run (every run shades the same ones).
void draw_vpl_runs(const gl::Program& prog, const GatherPass::Inputs& in,
                   GLuint samples_query = 0) {
  const std::vector<std::pair<int, int>> runs = runs_of(in);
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

// The stencil path: one draw a level (and VPL run), each level's texels counted by a query.
void gather_by_stencil(gl::ProgramCache& programs, const GatherPass::Inputs& in,
                       GatherCounts& counts) {
  const MultiresLayout& layout = *in.layout;
  gl::Program& prog = bind_gather(programs, in, {"fullscreen.vert", "gather.frag"}, true);
  set_layout_uniforms(prog.id(), layout);
  glEnable(GL_STENCIL_TEST);
  glStencilFunc(GL_EQUAL, 1, 0xFF);
  glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
  for (int L = 0; L < layout.levels(); ++L) {
    select_level(prog.id(), layout, L);
    GLuint q = 0;
    glCreateQueries(GL_SAMPLES_PASSED, 1, &q);
    counts.queries.emplace_back(q);
    draw_vpl_runs(prog, in, q);
  }
  glDisable(GL_STENCIL_TEST);
  counts.level_count = layout.levels();
}

// The compacted path: one indirect dispatch a VPL run over the refinement's list, each adding to
// the lighting images what the runs before it stored.
void gather_compacted(gl::ProgramCache& programs, const GatherPass::Inputs& in,
                      const LightingTargets& lighting, GatherCounts& counts) {
  const MultiresLayout& layout = *in.layout;
  const MarkedList& list = *in.list;
  gl::Program& prog = bind_gather(programs, in, {"gather.comp"}, false);
  set_layout_uniforms(prog.id(), layout);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_MARKED_TEXELS, list.texels.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_MARKED_COUNTS, list.counts.id());
  glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, list.counts.id());
  glBindImageTexture(bind::IMG_GATHERED_IRRADIANCE, lighting.irradiance.id(), 0, GL_FALSE, 0,
                     GL_READ_WRITE, GL_RGBA32F);
  glBindImageTexture(bind::IMG_GATHERED_SPECULAR, lighting.specular.id(), 0, GL_FALSE, 0,
                     GL_READ_WRITE, GL_RGBA32F);
  for (const std::pair<int, int>& run : runs_of(in)) {
    glUniform1i(prog.uniform("u_vpl_first"), run.first);
    glUniform1i(prog.uniform("u_vpl_count"), run.second);
    glDispatchComputeIndirect(0);
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  }
  glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, 0);
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_FRAMEBUFFER_BARRIER_BIT);
  // The per-level counts outlive the list (the next anti-aliasing sample's refinement rebuilds it).
  counts = level_counts(list, layout.levels());
}

}  // namespace

GatherCounts level_counts(const MarkedList& list, int levels) {
  GatherCounts counts;
  counts.levels = gl::make_buffer(sizeof(MarkedCounts::level), nullptr, 0);
  glCopyNamedBufferSubData(list.counts.id(), counts.levels.id(), offsetof(MarkedCounts, level), 0,
                           sizeof(MarkedCounts::level));
  counts.level_count = levels;
  return counts;
}

int march_bound(const VoxelGrid* voxels, March march, int march_samples) {
  if (voxels == nullptr) return 0;
  if (march == March::jitter) return march_samples;
  // The frustum walk tests each column's slices in a loop over its layers of 128.
  return voxels->space == VoxelSpace::world ? 4 * voxels->res + 16 : (2 * voxels->res + 2) * (1 + voxels->layers());
}

void GatherPass::run(gl::ProgramCache& programs, const Inputs& in) {
  multires = in.layout != nullptr;
  counts = GatherCounts();
  if (multires) {
    lighting.resize(in.layout->width, in.layout->height, in.stencil);
  } else {
    lighting.resize(in.gbuffer.width, in.gbuffer.height);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, lighting.fbo.id());
  glViewport(0, 0, lighting.width, lighting.height);
  if (!in.keep_targets) clear_lighting();
  if (!multires) {
    draw_vpl_runs(bind_gather(programs, in, {"fullscreen.vert", "gather.frag"}, false), in);
  } else if (in.path == GatherPath::stencil || in.list == nullptr || !in.list->valid) {
    gather_by_stencil(programs, in, counts);
  } else {
    gather_compacted(programs, in, lighting, counts);
  }
}

NamedOutputs GatherPass::outputs() const {
  return multires ? lighting.named("gathered_irradiance", "gathered_specular")
                  : lighting.named("irradiance", "specular");
}

std::vector<std::uint64_t> gathered_counts(const GatherCounts& counts) {
  std::vector<std::uint64_t> out;
  for (const gl::Query& q : counts.queries) {
    GLuint64 n = 0;
    glGetQueryObjectui64v(q.id(), GL_QUERY_RESULT, &n);
    out.push_back(n);
  }
  if (counts.levels) {
    std::uint32_t level[9] = {};
    glGetNamedBufferSubData(counts.levels.id(), 0, sizeof(level), level);
    for (int L = 0; L < counts.level_count && L < 9; ++L) out.push_back(level[L]);
  }
  return out;
}

}  // namespace arealight
