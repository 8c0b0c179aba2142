#include "renderer/passes/discontinuity.h"

#include <algorithm>

#include "renderer/gl/program.h"
#include "renderer/passes/gbuffer.h"

namespace arealight {

void DiscontinuityPyramid::resize(int w, int h, int n) {
  if (w == width && h == height && n == levels && marks) return;
  width = w;
  height = h;
  levels = n;
  marks = gl::make_texture_2d(GL_RGBA8, w, h, n);
  normal_min = gl::make_texture_2d(GL_RGBA16F, w, h, n);
  normal_max = gl::make_texture_2d(GL_RGBA16F, w, h, n);
  for (GLuint t : {marks.id(), normal_min.id(), normal_max.id()}) {
    glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST_MIPMAP_NEAREST);
  }
}

void run_discontinuity(gl::ProgramCache& programs, const GBuffer& gb, const DiscontinuitySettings& s,
                       DiscontinuityPyramid& out) {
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

  gl::Program& reduce = programs.get({"discontinuity_reduce.comp"});
  reduce.use();
  for (int L = 1; L < out.levels; ++L) {
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
    glBindImageTexture(0, out.marks.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY, GL_RGBA8);
    glBindImageTexture(1, out.normal_min.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY, GL_RGBA16F);
    glBindImageTexture(2, out.normal_max.id(), L - 1, GL_FALSE, 0, GL_READ_ONLY, GL_RGBA16F);
    glBindImageTexture(3, out.marks.id(), L, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA8);
    glBindImageTexture(4, out.normal_min.id(), L, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA16F);
    glBindImageTexture(5, out.normal_max.id(), L, GL_FALSE, 0, GL_WRITE_ONLY, GL_RGBA16F);
    const int w = std::max(1, out.width >> L), h = std::max(1, out.height >> L);
    glDispatchCompute(GLuint(w + 7) / 8, GLuint(h + 7) / 8, 1);
  }
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT | GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
}

}  // namespace arealight
