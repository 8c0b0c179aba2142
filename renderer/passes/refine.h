// Refinement: marks with the stencil, level by level, the texels of the flattened buffer where
// lighting will be gathered, and lists the same texels (one list for all levels, compact.h).
#pragma once

#include "renderer/gl/objects.h"
#include "renderer/passes/compact.h"
#include "renderer/passes/pass.h"
#include "renderer/stages.h"

namespace arealight {

struct DiscontinuityPyramid;
struct MultiresLayout;
namespace gl {
class Program;
class ProgramCache;
}

// What the refinement and the upsampling read of the hierarchy: the flattened buffer's layout, the
// discontinuity pyramid, and the normal spread that refines a footprint (see RenderSettings).
struct PyramidInputs {
  const MultiresLayout& layout;
  const DiscontinuityPyramid& pyramid;
  float normal_spread = 0.0f;
};

// Sets them on `program` (the layout and spread uniforms of shaders/multires.glsl) and binds the
// pyramid at TEX_MARKS, TEX_NORMAL_MIN and TEX_NORMAL_MAX.
void bind_pyramid(const gl::Program& program, const PyramidInputs& in);

// Clears the stencil of the flattened buffer and sets it to 1 at every used texel, and appends each
// such texel to `list`: the compute gather runs over the list (GatherPass::Inputs::list), the
// fragment gather's target draws with the stencil (GatherPass::Inputs::stencil).
struct RefinePass {
  static constexpr const char* name = stage::refine;
  using Inputs = PyramidInputs;
  int width = 0, height = 0;
  gl::Texture stencil;  // output: DEPTH24_STENCIL8, the flattened buffer's size
  MarkedList list;      // output: the same texels, listed
  gl::Framebuffer fbo;

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const { return {}; }  // a stencil: the refinement view shows its effect
};

}  // namespace arealight
