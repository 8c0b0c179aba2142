#include "renderer/passes/temporal.h"

#include <algorithm>
#include <cstddef>
#include <glm/gtc/type_ptr.hpp>
#include <utility>

#include "renderer/gl/bindings.h"
#include "renderer/gl/program.h"
#include "renderer/passes/multires.h"
#include "renderer/technique/temporal.h"

namespace arealight {

void TexelOrigins::resize(int w, int h) {
  if (w == width && h == height && origin) return;
  width = w;
  height = h;
  origin = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
  eye_dir = gl::make_texture_2d(GL_RGBA32F, w, h, 1);
}

bool TemporalPass::begin(bool on, std::vector<std::uint64_t> key, bool vpls_reused,
                         GBuffer& gbuffer, LightingTargets& lighting) {
  if (!on) {
    // The history (a second G-buffer, lighting and origins) goes back while temporal is off.
    if (history_.valid || history_.gbuffer.position) history_ = History{};
    origins_ = TexelOrigins{};
    reuse_ = false;
    return false;
  }
  std::swap(gbuffer, history_.gbuffer);
  std::swap(lighting, history_.lighting);
  std::swap(origins_, history_.origins);
  reuse_ = history_.valid && vpls_reused && key == history_.key;
  history_.key = std::move(key);
  history_.valid = false;  // until end(): a frame that throws leaves no history
  return true;
}

void TemporalPass::run(gl::ProgramCache& programs, const Inputs& in) {
  const MultiresLayout& layout = in.layout;
  in.lighting.resize(layout.width, layout.height, in.stencil);
  origins_.resize(layout.width, layout.height);
  const History& h = history_;
  const bool reuse = reuse_ && h.gbuffer.width == in.gbuffer.width &&
                     h.gbuffer.height == in.gbuffer.height && h.lighting.width == layout.width &&
                     h.lighting.height == layout.height && h.origins.width == layout.width &&
                     h.origins.height == layout.height;
  // Every texel the gather will not write reads as unlit (alpha 0), as a fresh gather leaves it.
  glBindFramebuffer(GL_FRAMEBUFFER, in.lighting.fbo.id());
  const float zero[4] = {0, 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, zero);
  glClearBufferfv(GL_COLOR, 1, zero);
  fresh.begin(layout);
  fresh.valid = true;
  gl::Program& prog = programs.get({"reproject.comp"});
  prog.use();
  set_layout_uniforms(prog.id(), layout);
  glUniform1i(prog.uniform("u_reuse"), reuse ? 1 : 0);
  glUniformMatrix4fv(prog.uniform("u_prev_view"), 1, GL_FALSE, glm::value_ptr(h.cam.view));
  glUniformMatrix4fv(prog.uniform("u_prev_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(h.cam.view_proj));
  glUniform2i(prog.uniform("u_size"), in.gbuffer.width, in.gbuffer.height);
  glUniform3f(prog.uniform("u_eye"), in.cam.eye.x, in.cam.eye.y, in.cam.eye.z);
  glUniform1f(prog.uniform("u_pixel_per_depth"), in.pixel_per_depth);
  glUniform1f(prog.uniform("u_depth_tolerance"), kTemporalDepth);
  glUniform1f(prog.uniform("u_normal_tolerance"), kTemporalNormal);
  glUniform1f(prog.uniform("u_reach"), kTemporalReach);
  glUniform1f(prog.uniform("u_view_cos"), kTemporalView);
  glBindTextureUnit(bind::TEX_POSITION, in.gbuffer.position.id());
  glBindTextureUnit(bind::TEX_NORMAL, in.gbuffer.normal.id());
  // Without a history of this frame's shape the units get this frame's textures: never read.
  const bool held = reuse;
  glBindTextureUnit(bind::TEX_PREV_POSITION,
                    held ? h.gbuffer.position.id() : in.gbuffer.position.id());
  glBindTextureUnit(bind::TEX_PREV_NORMAL, held ? h.gbuffer.normal.id() : in.gbuffer.normal.id());
  glBindTextureUnit(bind::TEX_PREV_IRRADIANCE,
                    held ? h.lighting.irradiance.id() : origins_.origin.id());
  glBindTextureUnit(bind::TEX_PREV_SPECULAR,
                    held ? h.lighting.specular.id() : origins_.origin.id());
  glBindTextureUnit(bind::TEX_PREV_ORIGIN, held ? h.origins.origin.id() : origins_.origin.id());
  glBindTextureUnit(bind::TEX_PREV_EYE_DIR, held ? h.origins.eye_dir.id() : origins_.origin.id());
  glBindImageTexture(bind::IMG_GATHERED_IRRADIANCE, in.lighting.irradiance.id(), 0, GL_FALSE, 0,
                     GL_WRITE_ONLY, GL_RGBA32F);
  glBindImageTexture(bind::IMG_GATHERED_SPECULAR, in.lighting.specular.id(), 0, GL_FALSE, 0,
                     GL_WRITE_ONLY, GL_RGBA32F);
  glBindImageTexture(bind::IMG_ORIGIN, origins_.origin.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY,
                     GL_RGBA32F);
  glBindImageTexture(bind::IMG_EYE_DIR, origins_.eye_dir.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY,
                     GL_RGBA32F);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_MARKED_TEXELS, in.marked.texels.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_MARKED_COUNTS, in.marked.counts.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_FRESH_TEXELS, fresh.texels.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_FRESH_COUNTS, fresh.counts.id());
  glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, in.marked.counts.id());
  glDispatchComputeIndirect(0);
  glBindBuffer(GL_DISPATCH_INDIRECT_BUFFER, 0);
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_FETCH_BARRIER_BIT);
  fresh.end(programs);
  // The frame's marks for its statistics: the gather counts only the fresh ones.
  marked_counts = level_counts(in.marked, layout.levels());
}

void TemporalPass::end(bool ran, const CameraMatrices& cam) {
  history_.valid = ran;
  history_.cam = cam;
}

std::uint64_t TemporalPass::reused(std::uint64_t marked) const {
  if (!fresh.valid) return 0;
  const std::uint64_t gathered = fresh.read_counts().count;
  return marked > gathered ? marked - gathered : 0;
}

namespace {

std::vector<glm::vec4> read_mip(GLuint tex, int level, int w, int h) {
  std::vector<glm::vec4> px(std::size_t(w) * std::size_t(h));
  glGetTextureImage(tex, level, GL_RGBA, GL_FLOAT, GLsizei(px.size() * sizeof(glm::vec4)),
                    px.data());
  return px;
}

}  // namespace

void read_temporal_levels(const GBuffer& gbuffer, const MultiresLayout& layout,
                          const MarkedList& marked, const MarkedList* fresh, TemporalInfo& info) {
  info.levels.assign(std::size_t(layout.levels()), {});
  for (int L = 0; L < layout.levels(); ++L) {
    TemporalInfo::Level& out = info.levels[std::size_t(L)];
    out.w = layout.rects[std::size_t(L)].z;
    out.h = layout.rects[std::size_t(L)].w;
    out.position = read_mip(gbuffer.position.id(), L, out.w, out.h);
    out.normal = read_mip(gbuffer.normal.id(), L, out.w, out.h);
    out.state.assign(out.position.size(), TemporalInfo::kNotMarked);
  }
  auto mark = [&](const std::vector<MarkedTexel>& texels, std::uint8_t state) {
    for (const MarkedTexel& t : texels) {
      if (t.level < 0 || t.level >= layout.levels()) continue;
      TemporalInfo::Level& out = info.levels[std::size_t(t.level)];
      const glm::ivec4 r = layout.rects[std::size_t(t.level)];
      const int x = t.x - r.x, y = t.y - r.y;
      if (x < 0 || y < 0 || x >= out.w || y >= out.h) continue;
      out.state[std::size_t(y) * std::size_t(out.w) + std::size_t(x)] = state;
    }
  };
  // Listed and not fresh: reused. Without temporal every listed texel is gathered.
  mark(marked.read_texels(), fresh ? TemporalInfo::kReused : TemporalInfo::kGathered);
  if (fresh) mark(fresh->read_texels(), TemporalInfo::kGathered);
}

}  // namespace arealight
