// Layout of the flattened multiresolution buffer and the targets the multiresolution passes share.
#pragma once

#include <glm/glm.hpp>
#include <vector>

#include "renderer/gl/objects.h"

namespace arealight {

// Level L of a W x H image is max(1, W >> L) x max(1, H >> L) (as GL's mips); level 0 sits at the
// origin and each coarser level to the right of the previous ones: about 2W x H in all.
struct MultiresLayout {
  int width = 0, height = 0;  // of the flattened buffer
  std::vector<glm::ivec4> rects;  // x, y, width, height per level
  int levels() const { return int(rects.size()); }
};

// `levels` is the coarsest level index asked for; it is capped so the coarsest level keeps at
// least `min_texels` (and 2) texels across the smaller side.
MultiresLayout make_multires_layout(int w, int h, int levels, int min_texels);

// Binds the layout uniforms of shaders/multires.glsl on the current program.
void set_layout_uniforms(unsigned program, const MultiresLayout& layout);

}  // namespace arealight
