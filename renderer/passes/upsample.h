// Upsampling: from the coarsest level to the finest, each texel not gathered at its own level
// takes the renormalised bilinear blend of the valid coarser texels (shaders/upsample.glsl). Level
// 0 of the output (at the flattened buffer's origin) is then the full-resolution lighting. A
// multiresolution frame's final image draws only the coarser levels here (finest = 1): compose
// upsamples level 0 itself as it shades each pixel (ComposePass::Inputs::upsampled), so no
// full-resolution lighting is written; the debug views that show the lighting take all levels.
#pragma once

#include "renderer/passes/gather.h"
#include "renderer/passes/pass.h"
#include "renderer/passes/refine.h"
#include "renderer/stages.h"

namespace arealight {

struct UpsamplePass {
  static constexpr const char* name = stage::upsample;
  struct Inputs {
    PyramidInputs hierarchy;
    const LightingTargets& gathered;
    int finest = 0;  // the finest level drawn (1: compose does level 0)
  };
  // Outputs: irradiance, specular (flattened; level 0 at the origin), named only when level 0 was
  // drawn.
  LightingTargets lighting;
  int finest = 0;  // of the latest run

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const;
};

}  // namespace arealight
