// Gather: lighting from every VPL at each shaded texel, into irradiance and specular targets.
// Full resolution: every pixel. Multiresolution: only the texels the refinement marked in the
// stencil of the flattened buffer, either listed by the refinement too and gathered by a compute
// dispatch over the list (the default), or drawn per level with the stencil test skipping the rest
// (GatherPath).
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
struct MarkedList;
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

// How a multiresolution gather reaches the texels the refinement marked. Both shade a texel the
// same way (shaders/gather.glsl) into the same targets.
enum class GatherPath {
  // The marked texels of every level, listed by the refinement (MarkedList), gathered by one
  // indirect compute dispatch a VPL run (shaders/gather.comp): no work where nothing is marked.
  compacted,
  // A fragment draw a level over its block of the flattened buffer, the stencil test rejecting
  // unmarked texels: llvmpipe (and a GPU, by warp) rejects in blocks, so sparse marks cost more.
  stencil,
};

// The texels gathered at each level, read after the frame (gathered_counts), so the GPU is not
// stalled mid-frame: the stencil path's occlusion queries, one a level, or the compacted list's
// per-level counts.
struct GatherCounts {
  std::vector<gl::Query> queries;
  gl::Buffer levels;  // MarkedCounts::level, copied from the list
  int level_count = 0;
  bool empty() const { return level_count == 0; }
};

// A copy of `list`'s per-level counts (its first `levels`), which outlives the list's next use.
GatherCounts level_counts(const MarkedList& list, int levels);

// Full resolution (no layout): every pixel, into a target sized like the G-buffer. Multiresolution:
// the texels of the flattened buffer whose stencil (the refinement's) equals 1, by `path`.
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
    // The VPL runs (first, count) gathered one after the other and added up: one run of all of them,
    // or, on a software renderer, runs within llvmpipe's loop limit (vpl_runs).
    std::vector<std::pair<int, int>> runs;
    const MultiresLayout* layout = nullptr;   // multiresolution: the flattened buffer
    unsigned stencil = 0;                     // multiresolution: the refinement's stencil
    const MarkedList* list = nullptr;         // compacted: the refinement's (invalid: stencil)
    GatherPath path = GatherPath::compacted;  // multiresolution: how the marked texels are reached
    // Temporal reuse: the targets hold this frame's reused texels, the rest cleared (reproject,
    // renderer/passes/temporal.h), and `list` is the fresh one: the gather clears nothing.
    bool keep_targets = false;
  };
  // Outputs: irradiance and specular (full resolution), or gathered_irradiance and
  // gathered_specular (the flattened buffer).
  LightingTargets lighting;
  bool multires = false;
  GatherCounts counts;  // multiresolution: texels gathered per level, this run

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const;
};
// The number of texels gathered at each level.
std::vector<std::uint64_t> gathered_counts(const GatherCounts& counts);

}  // namespace arealight
