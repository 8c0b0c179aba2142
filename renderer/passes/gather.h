// Gather: lighting from every VPL at each shaded texel, into irradiance and specular targets.
// Full resolution: every pixel. Multiresolution: only the texels the refinement marked in the
// stencil of the flattened buffer (the stencil test is what skips the work).
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <utility>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/passes/pass.h"
#include "renderer/settings.h"
#include "renderer/stages.h"

namespace arealight {

struct GBuffer;
struct MultiresLayout;
struct VoxelGrid;
namespace gl {
class ProgramCache;
}

// A pair of RGBA32F lighting targets (irradiance, specular), drawn with an optional stencil that
// another pass owns (the refinement's).
struct LightingTargets {
  int width = 0, height = 0;
  gl::Texture irradiance;
  gl::Texture specular;
  unsigned stencil = 0;  // attached DEPTH24_STENCIL8, not owned; 0: none
  gl::Framebuffer fbo;
  void resize(int w, int h, unsigned depth_stencil = 0);
  // Both textures as named outputs.
  NamedOutputs named(const char* irradiance_name, const char* specular_name) const;
};

// llvmpipe ends every loop of a shader invocation once a loop nest has run 65535 iterations in
// all (measured: 4096 VPLs x 32 jittered samples gathered less than half the light). A gather's
// loop nest is the VPL loop and the marches inside it, so on a software renderer the VPLs are
// split into draws (vpl_runs) that each stay within this many iterations.
inline constexpr long long kLlvmpipeLoopLimit = 65535;
// The most loop iterations one visibility test takes (march_bound in shaders/voxel.glsl).
int march_bound(const VoxelGrid* voxels, March march, int march_samples);

// Full resolution (no layout): every pixel, into a target sized like the G-buffer. Multiresolution:
// the texels of the flattened buffer whose stencil (the refinement's) equals 1, one draw per level,
// each counted by an occlusion query: read them (gathered_counts) after the frame, so the GPU is
// not stalled mid-frame.
struct GatherPass {
  static constexpr const char* name = stage::gather;
  struct Inputs {
    const GBuffer& gbuffer;
    unsigned vpl_buffer = 0;
    int vpl_count = 0;
    glm::vec3 eye{0.0f};
    const VoxelGrid* voxels = nullptr;  // null: no visibility
    March march = March::dda;
    int march_samples = 8;
    // The VPL runs (first, count) drawn one after the other and added up: one run of all of them,
    // or, on a software renderer, runs within llvmpipe's loop limit (vpl_runs).
    std::vector<std::pair<int, int>> runs;
    const MultiresLayout* layout = nullptr;  // multiresolution: the flattened buffer
    unsigned stencil = 0;                    // multiresolution: the refinement's stencil
  };
  // Outputs: irradiance and specular (full resolution), or gathered_irradiance and
  // gathered_specular (the flattened buffer).
  LightingTargets lighting;
  bool multires = false;
  std::vector<gl::Query> queries;  // multiresolution: texels gathered per level, this run

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const;
};
// The number of texels gathered at each level.
std::vector<std::uint64_t> gathered_counts(const std::vector<gl::Query>& queries);

}  // namespace arealight
