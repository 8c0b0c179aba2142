// Refinement: marks with the stencil, level by level, the texels of the flattened buffer where
// lighting will be gathered.
#pragma once

namespace arealight {

struct DiscontinuityPyramid;
struct LightingTargets;
struct MultiresLayout;
namespace gl {
class ProgramCache;
}

// Binds the pyramid at the texture units shaders/multires.glsl expects (3, 4, 5).
void bind_pyramid(const DiscontinuityPyramid& pyramid);

// Clears `target`'s stencil and sets it to 1 at every used texel. `normal_spread`: see
// RenderSettings.
void run_refine(gl::ProgramCache& programs, const MultiresLayout& layout,
                const DiscontinuityPyramid& pyramid, float normal_spread, LightingTargets& target);

}  // namespace arealight
