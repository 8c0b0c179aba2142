// One frame of the multiresolution area-lighting pipeline. Owns the shared render targets; runs
// the passes; returns the image, the stage timings and frame statistics. GL thread only.
#pragma once

#include <memory>

#include "renderer/frame.h"
#include "renderer/scene/scene.h"
#include "renderer/settings.h"

namespace arealight {

namespace gl {
class Context;
}

// GPU copies of one scene's geometry, materials and textures. Created by Pipeline::upload;
// refreshed by Pipeline::render when the scene's geometry or texture versions change.
class GpuScene;
struct TemporalInfo;  // renderer/passes/temporal.h

class Pipeline {
 public:
  explicit Pipeline(gl::Context& context);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  std::shared_ptr<GpuScene> upload(const Scene& scene);
  // Renders `scene` (whose GPU copy is `gpu`) from `camera`. Throws std::runtime_error on GL
  // failure; settings must have passed validate().
  Frame render(GpuScene& gpu, const Scene& scene, const Camera& camera,
               const RenderSettings& settings);
  // Convenience for one-off renders (uploads, renders, drops the GPU copy).
  Frame render(const Scene& scene, const Camera& camera, const RenderSettings& settings);
  // Renders a tiny frame of the demo scene with the default settings, so the default path's
  // shaders are compiled before the first real frame (and a broken one fails here). Throws as
  // render() does.
  void warm_up();
  // Whether a world voxel grid built from unchanged geometry is kept between frames (the default).
  // Off, every frame rebuilds it, as a scene whose geometry moves every frame does (benchmarks).
  void reuse_world_voxels(bool on);
  // World grid: triangles covering at most this many pixel centres of their dominant-axis
  // projection are voxelized by a compute pass (kWorldComputePixels); 0 rasterises every one
  // (benchmarks compare the two).
  void world_voxel_compute_pixels(int pixels);
  // Whether a multiresolution frame's final image upsamples level 0 inside compose (the default:
  // one `compose` stage, no `upsample`) rather than writing the full-resolution lighting first, as
  // the debug views of the lighting do (an `upsample` stage, then `compose`). Off for comparisons
  // (tests, benchmarks): the image is the same.
  void fuse_upsample(bool on);
  // Set, every later frame fills *info with what its temporal reuse did (settings.temporal) and
  // each level's G-buffer and reuse state (tests); null stops.
  void keep_temporal_info(TemporalInfo* info);
  // Voxelizations run so far, either grid (tests).
  int voxel_builds() const;

  gl::Context& context() { return context_; }

 private:
  struct Impl;
  gl::Context& context_;
  std::unique_ptr<Impl> impl_;
};

// Bytes of GPU memory a GpuScene holds (for the daemon's budget).
std::size_t gpu_bytes(const GpuScene& gpu);

}  // namespace arealight
