// Upsampling: from the coarsest level to the finest, each texel not gathered at its own level
// takes the renormalised bilinear blend of the valid coarser texels. Level 0 of the output (at the
// flattened buffer's origin) is then the full-resolution lighting.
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
  };
  LightingTargets lighting;  // outputs: irradiance, specular (flattened; level 0 at the origin)

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const;
};

}  // namespace arealight
