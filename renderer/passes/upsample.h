// Upsampling: from the coarsest level to the finest, each texel not gathered at its own level
// takes the renormalised bilinear blend of the valid coarser texels. Level 0 of `out` is then the
// full-resolution lighting.
#pragma once

namespace arealight {

struct DiscontinuityPyramid;
struct LightingTargets;
struct MultiresLayout;
namespace gl {
class ProgramCache;
}

void run_upsample(gl::ProgramCache& programs, const MultiresLayout& layout,
                  const DiscontinuityPyramid& pyramid, float normal_spread,
                  const LightingTargets& gathered, LightingTargets& out);

}  // namespace arealight
