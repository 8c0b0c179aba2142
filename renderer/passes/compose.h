// Compose: irradiance x albedo / pi + specular + emission, tone mapped and sRGB-encoded; and the
// anti-aliasing's sum of samples. The debug views are passes/view.h.
#pragma once

#include "renderer/gl/objects.h"
#include "renderer/passes/pass.h"
#include "renderer/settings.h"
#include "renderer/stages.h"

namespace arealight {

struct GBuffer;
struct LightingTargets;
struct PyramidInputs;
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

// The multiresolution lighting, for compose to upsample at level 0 itself: the gathered flattened
// buffer and the coarser levels already upsampled (UpsamplePass with finest = 1).
struct UpsampledLighting {
  const PyramidInputs& hierarchy;
  const LightingTargets& gathered;
  const LightingTargets& upsampled;
};

// The final image: the full-resolution lighting shaded with the G-buffer, tone mapped.
struct ComposePass {
  static constexpr const char* name = stage::compose;
  struct Inputs {
    const GBuffer& gbuffer;
    unsigned irradiance = 0;  // full-resolution lighting (gathered or upsampled)
    unsigned specular = 0;
    float exposure = 1.0f;
    // Instead of irradiance and specular: level 0 upsampled at each pixel (shaders/compose.frag,
    // UPSAMPLE), the same interpolation as UpsamplePass's (shaders/upsample.glsl).
    const UpsampledLighting* upsampled = nullptr;
  };
  ComposeTargets composed;  // outputs: radiance, display

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const;
};

// Anti-aliasing, part of composing: adds `weight` x the radiance of `sample` into the sum (cleared
// first when `first`); with `resolve_into`, then writes the sum's radiance and its display encoding
// there.
struct AccumulatePass {
  static constexpr const char* name = stage::compose;
  struct Inputs {
    const ComposeTargets& sample;
    bool first = false;
    float weight = 1.0f;
    ComposeTargets* resolve_into = nullptr;
    float exposure = 1.0f;
  };
  ComposeTargets sum;

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const { return {}; }  // resolved into the composed image
};

}  // namespace arealight
