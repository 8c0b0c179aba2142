// Discontinuities: per-pixel depth/normal/coverage marks from the G-buffer, and their pyramid
// (max of marks, per-component min/max of normals) so a coarse texel knows whether any
// discontinuity lies in its footprint.
#pragma once

#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/passes/pass.h"
#include "renderer/settings.h"
#include "renderer/stages.h"

namespace arealight {

struct GBuffer;
struct VoxelGrid;
namespace gl {
class ProgramCache;
}

struct DiscontinuityPyramid {
  int width = 0, height = 0, levels = 0;
  gl::Texture marks;       // RGBA8: depth edge, normal edge, coverage
  gl::Texture normal_min;  // RGBA16F
  gl::Texture normal_max;  // RGBA16F
  gl::Texture visibility_bits;  // R32UI at the visibility level
  int visibility_level = -1;
  void resize(int w, int h, int levels);
};

struct DiscontinuitySettings {
  float depth_threshold = RenderSettings{}.depth_threshold;
  float normal_threshold = RenderSettings{}.normal_threshold;
};

// Visibility refinement: where the visibility of a subset of VPLs changes between neighbouring
// texels of `level`, those texels are marked too (the refinement then uses the level below).
struct VisibilityRefinement {
  const VoxelGrid* voxels = nullptr;  // null: off
  // The defaults are the settings' (renderer/settings.h); the pipeline fills every field.
  March march = RenderSettings{}.march;
  int march_samples = RenderSettings{}.march_samples;
  unsigned vpl_buffer = 0;
  std::vector<int> subset;  // the VPLs compared (refinement_subset), at most 32
  int level = RenderSettings{}.visibility_level;
  float threshold = RenderSettings{}.visibility_threshold;  // share of the 32 sampled VPLs that must differ
};

// Marks the G-buffer's discontinuities into `pyramid`, `levels` levels deep, and the visibility
// edges at the visibility level. Each level is reduced by a dispatch of its own: level 1 reduced in
// the marks' dispatch (an invocation per level-1 texel marking its footprint) measured slower on
// llvmpipe (4.2 against 3.5 ms at 256x256, 44 against 37 ms at 512x512), and every level written
// takes three image units where GL promises a compute shader eight.
struct DiscontinuityPass {
  static constexpr const char* name = stage::discontinuity;
  struct Inputs {
    const GBuffer& gbuffer;
    int levels = 1;
    DiscontinuitySettings thresholds;
    VisibilityRefinement visibility;
  };
  DiscontinuityPyramid pyramid;  // outputs: marks, normal_min, normal_max

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const;
};

}  // namespace arealight
