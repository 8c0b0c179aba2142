#include "renderer/passes/discontinuity.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "renderer/gl/program.h"
#include "renderer/passes/voxelize.h"
#include "renderer/passes/gbuffer.h"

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
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, v.vpl_buffer);
  glBindTextureUnit(0, gb.position.id());
  glBindTextureUnit(1, gb.normal.id());
  glUniform1i(marks.uniform("u_level"), L);
  const int sampled = std::min(32, int(v.subset.size()));
  glUniform1iv(marks.uniform("u_subset"), sampled, v.subset.data());
  glUniform1i(marks.uniform("u_subset_count"), sampled);
  glBindImageTexture(0, out.visibility_bits.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_R32UI);
  glDispatchCompute(GLuint(w + 7) / 8, GLuint(h + 7) / 8, 1);
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);

  gl::Program& edges = programs.get({"visibility_edges.comp"});
  edges.use();
  glUniform1i(edges.uniform("u_min_bits"), int(std::floor(v.threshold * float(std::max(1, sampled)))));
  glBindImageTexture(0, out.visibility_bits.id(), 0, GL_FALSE, 0, GL_READ_ONLY, GL_R32UI);
  glBindImageTexture(1, out.marks.id(), L, GL_FALSE, 0, GL_READ_WRITE, GL_RGBA8);
  glDispatchCompute(GLuint(w + 7) / 8, GLuint(h + 7) / 8, 1);
}

}  // namespace

void run_discontinuity(gl::ProgramCache& programs, const GBuffer& gb, const DiscontinuitySettings& s,
                       const VisibilityRefinement& visibility, DiscontinuityPyramid& out) {
  gl::Program& base = programs.get({"discontinuity.comp"});
  base.use();
  glUniform1f(base.uniform("u_depth_threshold"), s.depth_threshold);
  glUniform1f(base.uniform("u_normal_threshold"), s.normal_threshold);
  glBindTextureUnit(0, gb.position.id());
  glBindTextureUnit(1, gb.normal.id());
  glBindImageTexture(0, out.marks.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA8);
  glBindImageTexture(1, out.normal_min.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA16F);
  glBindImageTexture(2, out.normal_max.id(), 0, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA16F);
  glDispatchCompute(GLuint(out.width + 7) / 8, GLuint(out.height + 7) / 8, 1);

  const bool refine_visibility = visibility.voxels != nullptr && visibility.threshold > 0.0f &&
                                 visibility.level >= 1 && visibility.level < out.levels;
  for (int L = 1; L < out.levels; ++L) {
    gl::Program& reduce = programs.get({"discontinuity_reduce.comp"});
    reduce.use();
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    glBindImageTexture(0, out.marks.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY, GL_RGBA8);
    glBindImageTexture(1, out.normal_min.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY, GL_RGBA16F);
    glBindImageTexture(2, out.normal_max.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY, GL_RGBA16F);
    glBindImageTexture(3, out.marks.id(), L, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA8);
    glBindImageTexture(4, out.normal_min.id(), L, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA16F);
    glBindImageTexture(5, out.normal_max.id(), L, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA16F);
    const int w = std::max(1, out.width >> L), h = std::max(1, out.height >> L);
    glDispatchCompute(GLuint(w + 7) / 8, GLuint(h + 7) / 8, 1);
    if (refine_visibility && L == visibility.level) {
      glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
      mark_visibility_edges(programs, gb, visibility, out);
    }
  }
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
}

}  // namespace arealight
