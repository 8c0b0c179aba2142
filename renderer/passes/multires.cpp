#include "renderer/passes/multires.h"

namespace arealight {

void set_layout_uniforms(unsigned program, const MultiresLayout& layout) {
  glUniform1i(glGetUniformLocation(program, "u_level_count"), layout.levels());
  glUniform4iv(glGetUniformLocation(program, "u_level_rect"), GLsizei(layout.rects.size()),
               &layout.rects[0].x);
}

}  // namespace arealight
