#include "renderer/passes/discontinuity.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/voxelize.h"

namespace arealight {

void DiscontinuityPyramid::resize(int w, int h, int n) {
  if (w == width && h == height && n == levels && marks) return;
  width = w;
  height = h;
  levels = n;
  marks = gl::make_texture_2d(GL_RGBA8, w, h, n);
  // The visibility bits follow the size too (kept only while the size and level stay).
  visibility_bits = gl::Texture();
  visibility_level = -1;
  normal_min = gl::make_texture_2d(GL_RGBA16F, w, h, n);
  normal_max = gl::make_texture_2d(GL_RGBA16F, w, h, n);
  for (GLuint t : {marks.id(), normal_min.id(), normal_max.id()}) {
    glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST_MIPMAP_NEAREST);
  }
}

namespace {

void mark_visibility_edges(gl::ProgramCache& programs, const GBuffer& gb, const VisibilityRefinement& v,
                           DiscontinuityPyramid& out) {
  const int L = v.level;
  const int w = std::max(1, out.width >> L), h = std::max(1, out.height >> L);
  if (!out.visibility_bits || out.visibility_level != L) {
    out.visibility_bits = gl::make_texture_2d(GL_R32UI, w, h, 1);
    out.visibility_level = L;
  }
  std::vector<std::string> defines = voxel_defines(*v.voxels, v.march);
  gl::Program& marks = programs.get({"visibility_marks.comp"}, defines);
  marks.use();
  bind_voxel_grid(marks.id(), *v.voxels, v.march_samples);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VPLS, v.vpl_buffer);
  glBindTextureUnit(bind::TEX_POSITION, gb.position.id());
  glBindTextureUnit(bind::TEX_NORMAL, gb.normal.id());
  glUniform1i(marks.uniform("u_level"), L);
  const int sampled = std::min(32, int(v.subset.size()));
  glUniform1iv(marks.uniform("u_subset"), sampled, v.subset.data());
  glUniform1i(marks.uniform("u_subset_count"), sampled);
  glBindImageTexture(bind::IMG_VISIBILITY_BITS, out.visibility_bits.id(), 0, GL_FALSE, 0,
                     GL_WRITE_ONLY, GL_R32UI);
  glDispatchCompute(GLuint(w + 7) / 8, GLuint(h + 7) / 8, 1);
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);

  gl::Program& edges = programs.get({"visibility_edges.comp"});
  edges.use();
  glUniform1i(edges.uniform("u_min_bits"), int(std::floor(v.threshold * float(std::max(1, sampled)))));
  glBindImageTexture(bind::IMG_VISIBILITY_BITS, out.visibility_bits.id(), 0, GL_FALSE, 0,
                     GL_READ_ONLY, GL_R32UI);
  glBindImageTexture(bind::IMG_MARKS, out.marks.id(), L, GL_FALSE, 0, GL_READ_WRITE, GL_RGBA8);
  glDispatchCompute(GLuint(w + 7) / 8, GLuint(h + 7) / 8, 1);
}

}  // namespace

namespace {

// Level L - 1 of the pyramid's three images reduced into level L.
void reduce_level(gl::ProgramCache& programs, DiscontinuityPyramid& out, int L) {
  gl::Program& reduce = programs.get({"discontinuity_reduce.comp"});
  reduce.use();
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  glBindImageTexture(bind::IMG_MARKS_IN, out.marks.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY,
                     GL_RGBA8);
  glBindImageTexture(bind::IMG_NORMAL_MIN_IN, out.normal_min.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY,
                     GL_RGBA16F);
  glBindImageTexture(bind::IMG_NORMAL_MAX_IN, out.normal_max.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY,
                     GL_RGBA16F);
  glBindImageTexture(bind::IMG_MARKS_OUT, out.marks.id(), L, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA8);
  glBindImageTexture(bind::IMG_NORMAL_MIN_OUT, out.normal_min.id(), L, GL_FALSE, 0, GL_WRITE_ONLY,
                     GL_RGBA16F);
  glBindImageTexture(bind::IMG_NORMAL_MAX_OUT, out.normal_max.id(), L, GL_FALSE, 0, GL_WRITE_ONLY,
                     GL_RGBA16F);
  const int w = std::max(1, out.width >> L), h = std::max(1, out.height >> L);
  glDispatchCompute(GLuint(w + 7) / 8, GLuint(h + 7) / 8, 1);
}

}  // namespace

void DiscontinuityPass::run(gl::ProgramCache& programs, const Inputs& in) {
  const GBuffer& gb = in.gbuffer;
  DiscontinuityPyramid& out = pyramid;
  out.resize(gb.width, gb.height, in.levels);
  gl::Program& base = programs.get({"discontinuity.comp"});
  base.use();
  glUniform1f(base.uniform("u_depth_threshold"), in.thresholds.depth_threshold);
  glUniform1f(base.uniform("u_normal_threshold"), in.thresholds.normal_threshold);
  glBindTextureUnit(bind::TEX_POSITION, gb.position.id());
  glBindTextureUnit(bind::TEX_NORMAL, gb.normal.id());
  glBindImageTexture(bind::IMG_MARKS_OUT, out.marks.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA8);
  glBindImageTexture(bind::IMG_NORMAL_MIN_OUT, out.normal_min.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY,
                     GL_RGBA16F);
  glBindImageTexture(bind::IMG_NORMAL_MAX_OUT, out.normal_max.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY,
                     GL_RGBA16F);
  glDispatchCompute(GLuint(out.width + 7) / 8, GLuint(out.height + 7) / 8, 1);

  const VisibilityRefinement& visibility = in.visibility;
  const bool refine_visibility = visibility.voxels != nullptr && visibility.threshold > 0.0f &&
                                 visibility.level >= 1 && visibility.level < out.levels;
  for (int L = 1; L < out.levels; ++L) {
    reduce_level(programs, out, L);
    if (refine_visibility && L == visibility.level) {
      glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
      mark_visibility_edges(programs, gb, visibility, out);
    }
  }
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
}

NamedOutputs DiscontinuityPass::outputs() const {
  const DiscontinuityPyramid& p = pyramid;
  return {{"marks", p.marks.id(), p.width, p.height},
          {"normal_min", p.normal_min.id(), p.width, p.height},
          {"normal_max", p.normal_max.id(), p.width, p.height}};
}

}  // namespace arealight
