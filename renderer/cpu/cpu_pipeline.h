// The multiresolution pipeline on the CPU, for hosts whose GL is software: the same hierarchy as
// renderer/pipeline.cpp (discontinuities, refinement, gather at the marked texels, upsampling,
// compose), with the G-buffer from primary rays and visibility from Embree shadow rays instead of
// the voxel grid. It shares the VPL placement (renderer/technique/), the BRDF and the
// ray casting (renderer/reference/) with the CPU reference, and returns the same Frame.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "renderer/pipeline.h"

namespace arealight {

class RayScene;

// What the CPU pipeline did, for tests and benchmarks.
struct CpuFrameInfo {
  std::vector<std::uint64_t> marked;  // texels the refinement marked, per level
  std::uint64_t gathered = 0;         // texels the gather shaded
  std::uint64_t shadow_rays = 0;      // Embree occlusion rays, gather and visibility refinement
};

// Renders `scene` from `camera` like Pipeline::render (settings must have passed validate();
// settings.samples must be 1). `cache` holds the scene's Embree copy between frames: null, or
// empty, builds one (kept in *cache when given); it is rebuilt where the scene's geometry or
// texture versions changed. `threads` 0: one per core. Throws std::runtime_error if Embree fails.
Frame render_cpu(const Scene& scene, const Camera& camera, const RenderSettings& settings,
                 std::shared_ptr<RayScene>* cache = nullptr, int threads = 0,
                 CpuFrameInfo* info = nullptr);

}  // namespace arealight
