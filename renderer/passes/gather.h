// Gather: lighting from every VPL at each shaded texel, into irradiance and specular targets.
// Full resolution: every pixel. Multiresolution: only the texels the refinement marked in the
// stencil of the flattened buffer (the stencil test is what skips the work).
#pragma once

#include <glm/glm.hpp>
#include <vector>

#include "renderer/gl/objects.h"

namespace arealight {

struct GBuffer;
namespace gl {
class ProgramCache;
}

// A pair of RGBA32F lighting targets (irradiance, specular) with an optional stencil.
struct LightingTargets {
  int width = 0, height = 0;
  gl::Texture irradiance;
  gl::Texture specular;
  gl::Texture depth_stencil;  // only where `with_stencil`
  gl::Framebuffer fbo;
  void resize(int w, int h, bool with_stencil);
};

// Placement of level L of the flattened multiresolution buffer: x, y, width, height.
using LevelRects = std::vector<glm::ivec4>;

struct GatherInputs {
  const GBuffer* gbuffer = nullptr;
  unsigned vpl_buffer = 0;
  int vpl_count = 0;
  glm::vec3 eye{0.0f};
};

// Full resolution: every pixel of `out` (sized like the G-buffer).
void run_gather_full(gl::ProgramCache& programs, const GatherInputs& in, LightingTargets& out);
// Multiresolution: texels of `out` (the flattened buffer) whose stencil equals 1.
void run_gather_multires(gl::ProgramCache& programs, const GatherInputs& in, const LevelRects& rects,
                         LightingTargets& out);

}  // namespace arealight
