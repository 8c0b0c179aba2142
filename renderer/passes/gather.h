// Gather: lighting from every VPL at each shaded texel, into irradiance and specular targets.
// Full resolution: every pixel. Multiresolution: only the texels the refinement marked in the
// stencil of the flattened buffer (the stencil test is what skips the work).
#pragma once

#include <cstdint>
#include <utility>
#include <glm/glm.hpp>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/settings.h"

namespace arealight {

struct GBuffer;
struct MultiresLayout;
struct VoxelGrid;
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

struct GatherInputs {
  const GBuffer* gbuffer = nullptr;
  unsigned vpl_buffer = 0;
  int vpl_count = 0;
  glm::vec3 eye{0.0f};
  const VoxelGrid* voxels = nullptr;  // null: no visibility
  March march = March::dda;
  int march_samples = 8;
  // The VPL runs (first, count) drawn one after the other and added up: one run of all of them,
  // or, on a software renderer, runs within llvmpipe's loop limit (vpl_runs).
  std::vector<std::pair<int, int>> runs;
};

// llvmpipe ends every loop of a shader invocation once a loop nest has run 65535 iterations in
// all (measured: 4096 VPLs x 32 jittered samples gathered less than half the light). A gather's
// loop nest is the VPL loop and the marches inside it, so on a software renderer the VPLs are
// split into draws (vpl_runs) that each stay within this many iterations.
inline constexpr long long kLlvmpipeLoopLimit = 65535;
// The most loop iterations one visibility test takes (march_bound in shaders/voxel.glsl).
int march_bound(const VoxelGrid* voxels, March march, int march_samples);

// Full resolution: every pixel of `out` (sized like the G-buffer).
void run_gather_full(gl::ProgramCache& programs, const GatherInputs& in, LightingTargets& out);
// Multiresolution: texels of `out` (the flattened buffer) whose stencil equals 1, one draw per
// level. Returns one occlusion query per level: read them (gathered_counts) after the frame, so
// the GPU is not stalled mid-frame.
std::vector<gl::Query> run_gather_multires(gl::ProgramCache& programs, const GatherInputs& in,
                                           const MultiresLayout& layout, LightingTargets& out);
// The number of texels gathered at each level.
std::vector<std::uint64_t> gathered_counts(const std::vector<gl::Query>& queries);

}  // namespace arealight
