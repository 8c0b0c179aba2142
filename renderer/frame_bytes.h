// A frame's working memory, computed from its settings before it is rendered: what the backend
// that renders it (resolve_backend) allocates for it and keeps on its render thread until a frame
// of another size replaces it. The daemon bounds it (--frame-memory); no GL header here.
#pragma once

#include <cstddef>

#include "renderer/settings.h"

namespace arealight {

// The GL pipeline's per-frame targets for `settings` (validated): the G-buffer and its mips, the
// discontinuity pyramid (and the visibility refinement's bits), the refinement's stencil and
// compacted list, the gathered and upsampled lighting over the multiresolution buffer, the
// composed image (and the anti-aliasing's sum, the debug view's target), the voxel grid at
// voxel_res (the world grid's occupancy mips included), and the frame read back. Not the scene's
// GPU copy (gpu_bytes) nor buffers sized by the scene or the VPLs.
std::size_t gl_frame_bytes(const RenderSettings& settings);

// The frame's bytes on the backend it runs on: cpu_frame_bytes (renderer/cpu/cpu_pipeline.h) or
// gl_frame_bytes, as resolve_backend(settings, software_gl) picks.
std::size_t frame_bytes(const RenderSettings& settings, bool software_gl);

}  // namespace arealight
