// Layout of the flattened multiresolution buffer: every level of the image side by side in one
// texture, so one draw can cover the texels of any level. Shared by the GL passes (as uniforms of
// shaders/multires.glsl) and the CPU backend.
#pragma once

#include <glm/glm.hpp>
#include <vector>

namespace arealight {

// Level L of a W x H image is max(1, W >> L) x max(1, H >> L) (as GL's mips); level 0 sits at the
// origin and each coarser level to the right of the previous ones: about 2W x H in all.
struct MultiresLayout {
  int width = 0, height = 0;      // of the flattened buffer
  std::vector<glm::ivec4> rects;  // x, y, width, height per level
  int levels() const { return int(rects.size()); }
};

// `levels` is the coarsest level index asked for; it is capped so the coarsest level keeps at
// least `min_texels` (and 2) texels across the smaller side.
MultiresLayout make_multires_layout(int w, int h, int levels, int min_texels);

// Colours of the levels view, level 0 first (so tests and docs can read the view back).
inline constexpr float kLevelPalette[9][3] = {
    {1.0f, 0.1f, 0.1f}, {1.0f, 0.6f, 0.0f}, {1.0f, 1.0f, 0.1f},
    {0.2f, 0.9f, 0.2f}, {0.1f, 0.8f, 0.9f}, {0.2f, 0.3f, 1.0f},
    {0.7f, 0.2f, 0.9f}, {1.0f, 1.0f, 1.0f}, {0.5f, 0.5f, 0.5f}};

}  // namespace arealight
