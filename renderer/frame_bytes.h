// A frame's working memory, computed from its settings before it is rendered: what the backend
// that renders it (resolve_backend) allocates for it and keeps on its render thread until a frame
// of another size replaces it. The daemon bounds it (--frame-memory-mb); no GL header here.
#pragma once

#include <cstddef>

#include "renderer/settings.h"

namespace arealight {

// The GL pipeline's per-frame targets for `settings` (validated): the G-buffer and its mips, the
// discontinuity pyramid (and the visibility refinement's bits), the refinement's stencil and
// compacted list, the gathered and upsampled lighting over the multiresolution buffer, the
// composed image (and the anti-aliasing's sum, the debug view's target), the voxel grid at
// voxel_res (the world grid's occupancy mips and its copy of a posed scene's still primitives'
// voxels included), and the frame read back. Not the scene's
// GPU copy (gpu_bytes) nor buffers sized by the scene or the VPLs.
std::size_t gl_frame_bytes(const RenderSettings& settings);

// Bytes of working memory render_cpu (renderer/cpu/cpu_pipeline.h) holds on its thread for one
// frame of `settings` (validated): the Workspace's planes (G-buffer, discontinuity pyramid,
// lighting and upsampled lighting, one vec4 a texel of every level), with `temporal` the reuse
// planes and the history (a second G-buffer and lighting), the texel lists (growth's slack
// included), with interleaved sampling the filter's slots and joined lighting, the frame's image
// and radiance, and with anti-aliasing the samples' sum. An upper
// bound the daemon checks (--frame-memory-mb) before a frame is queued; the scene's own copy is
// cpu_scene_bytes'.
std::size_t cpu_frame_bytes(const RenderSettings& settings);

// The frame's bytes on the backend it runs on: cpu_frame_bytes or gl_frame_bytes, as
// resolve_backend(settings, software_gl) picks.
std::size_t frame_bytes(const RenderSettings& settings, bool software_gl);

}  // namespace arealight
