// Compose: irradiance x albedo / pi + specular + emission, tone mapped and sRGB-encoded; or one
// of the per-pixel debug views.
#pragma once

#include "renderer/gl/objects.h"
#include "renderer/settings.h"
#include "renderer/technique/multires_layout.h"

namespace arealight {

struct GBuffer;
struct MultiresLayout;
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
  unsigned aux = 0;  // levels view: the gathered flattened buffer; discontinuities view: marks
  const MultiresLayout* layout = nullptr;  // levels view
  View view = View::final;
  float exposure = 1.0f;
  float max_depth = 1.0f;
};

void run_compose(gl::ProgramCache& programs, const ComposeInputs& in, ComposeTargets& out);

// Anti-aliasing: adds `weight` x the radiance of `sample` into `sum`'s radiance (cleared first
// when `first`); run_resolve writes the sum's radiance and its display encoding into `out`.
void run_accumulate(gl::ProgramCache& programs, const ComposeTargets& sample, bool first, float weight,
                    ComposeTargets& sum);
void run_resolve(gl::ProgramCache& programs, const ComposeTargets& sum, float exposure, ComposeTargets& out);

// The refinement view: `out` sized like the flattened buffer.
void run_refinement_view(gl::ProgramCache& programs, unsigned gathered_irradiance, float exposure,
                         ComposeTargets& out);

}  // namespace arealight
