#include "renderer/passes/multires.h"

namespace arealight {

void set_layout_uniforms(unsigned program, const MultiresLayout& layout) {
  glUniform1i(glGetUniformLocation(program, "u_level_count"), layout.levels());
  glUniform4iv(glGetUniformLocation(program, "u_level_rect"), GLsizei(layout.rects.size()),
               &layout.rects[0].x);
}

void select_level(unsigned program, const MultiresLayout& layout, int L) {
  const glm::ivec4 r = layout.rects[std::size_t(L)];
  glViewport(r.x, r.y, r.z, r.w);
  glUniform1i(glGetUniformLocation(program, "u_level"), L);
}

}  // namespace arealight
