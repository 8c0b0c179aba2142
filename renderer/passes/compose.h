// Compose: irradiance x albedo / pi + specular + emission, tone mapped and sRGB-encoded; or one
// of the per-pixel debug views.
#pragma once

#include "renderer/gl/objects.h"
#include "renderer/settings.h"

namespace arealight {

struct GBuffer;
namespace gl {
class ProgramCache;
}

struct ComposeTargets {
  int width = 0, height = 0;
  gl::Texture radiance;  // RGBA32F linear
  gl::Texture display;   // RGBA8 sRGB-encoded values
  gl::Framebuffer fbo;
  void resize(int w, int h);
};

struct ComposeInputs {
  const GBuffer* gbuffer = nullptr;
  unsigned irradiance = 0;  // full-resolution lighting (gathered or upsampled)
  unsigned specular = 0;
  unsigned aux = 0;  // levels view: level used; discontinuities view: marks
  View view = View::final;
  float exposure = 1.0f;
  float max_depth = 1.0f;
};

void run_compose(gl::ProgramCache& programs, const ComposeInputs& in, ComposeTargets& out);

}  // namespace arealight
