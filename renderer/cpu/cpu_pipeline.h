// The multiresolution pipeline on the CPU, for hosts whose GL is software: the same hierarchy as
// renderer/pipeline.cpp (discontinuities, refinement, gather at the marked texels, upsampling,
// compose), with the G-buffer from primary rays and visibility from Embree shadow rays instead of
// the voxel grid. It shares the VPL placement (renderer/technique/), the BRDF and the
// ray casting (renderer/reference/) with the CPU reference, and returns the same Frame.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <memory>
#include <vector>

#include "renderer/pipeline.h"
#include "renderer/technique/temporal.h"

namespace arealight {

class RayScene;

// What the CPU pipeline did, for tests and benchmarks.
struct CpuFrameInfo {
  std::vector<std::uint64_t> marked;  // texels the refinement marked, per level
  std::uint64_t gathered = 0;         // texels the gather shaded
  std::uint64_t shadow_rays = 0;      // Embree occlusion rays, gather and visibility refinement
  std::uint64_t reused = 0;           // marked texels whose lighting the previous frame gave
  // Interleaved sampling (RenderSettings::interleave): texels that gathered one VPL subset, and
  // subsets the filter gathered again at a texel where its block neighbour's surface disagreed.
  std::uint64_t interleaved = 0;
  std::uint64_t regathered = 0;
  // Set before the call, the per-level G-buffer and reuse state below are filled (tests).
  bool keep_levels = false;
  // Set before the call: level 0 is upsampled into planes of its own which compose then reads,
  // as before compose blended it pixel by pixel (tests hold the two to the same bytes).
  bool separate_upsample = false;
  struct Level {
    int w = 0, h = 0;  // rows bottom to top, as GL's textures
    std::vector<glm::vec4> position;  // world xyz, view depth (0: background)
    std::vector<glm::vec4> normal;    // xyz
    std::vector<std::uint8_t> state;  // kNotMarked, kGathered or kReused
  };
  static constexpr std::uint8_t kNotMarked = 0, kGathered = 1, kReused = 2;
  std::vector<Level> levels;
};

// Renders `scene` from `camera` like Pipeline::render (settings must have passed validate()),
// anti-aliasing samples included: each is the hierarchy on the camera jittered by
// aa_sample_offset, their linear radiance averaged, as on GL. `cache` holds the scene's Embree copy between frames: null, or
// empty, builds one (kept in *cache when given); it is rebuilt where the scene's geometry or
// texture versions changed. `threads` 0: one per core. Throws std::runtime_error if Embree fails.
Frame render_cpu(const Scene& scene, const Camera& camera, const RenderSettings& settings,
                 std::shared_ptr<RayScene>* cache = nullptr, int threads = 0,
                 CpuFrameInfo* info = nullptr);

// The working memory render_cpu keeps on the calling thread between frames (its planes keep their
// capacity): cpu_frame_bytes of the largest frame since it last let go. A frame that needs under
// half of that, and at least kCpuWorkspaceSlack less, lets go of it first (with the temporal
// history and the kept VPL set, which a frame of another size would not reuse anyway), so one
// large frame does not hold its memory for the life of a render thread.
inline constexpr std::size_t kCpuWorkspaceSlack = std::size_t(64) << 20;
std::size_t cpu_workspace_held();

// Bytes the CPU backend holds for one scene (`rays`, render_cpu's cache for `scene`), for a
// memory budget: the textures' mip chains and the triangle map (RayScene::bytes) plus Embree's
// BVH, which Embree does not report per scene: kEmbreeBytesPerTriangle a triangle (Embree 3.13
// holds about 80 after building a triangle mesh, 110-130 at its build's peak).
inline constexpr std::size_t kEmbreeBytesPerTriangle = 96;
std::size_t cpu_scene_bytes(const RayScene& rays, const Scene& scene);

}  // namespace arealight
