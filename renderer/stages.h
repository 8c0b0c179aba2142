// The names of a frame's stages, written once: the stage timings, the Server-Timing header, the
// JSON, the metrics and the benchmark tables all spell them as here. No GL: either backend may
// name its stages with them.
#pragma once

namespace arealight::stage {

inline constexpr const char* light_samples = "light_samples";
inline constexpr const char* gbuffer = "gbuffer";
inline constexpr const char* voxelize = "voxelize";
inline constexpr const char* discontinuity = "discontinuity";
inline constexpr const char* refine = "refine";
inline constexpr const char* gather = "gather";
inline constexpr const char* upsample = "upsample";
// The GL backend's multiresolution final image fuses upsample into compose: the coarse levels'
// upsampling, then level 0 interpolated at each pixel as it is shaded, are all `compose` there (no
// `upsample` stage). Its debug views of the lighting, full resolution and the CPU backend keep both.
inline constexpr const char* compose = "compose";
inline constexpr const char* readback = "readback";
// The reuse of the previous frame's lighting (settings.temporal), before the gather.
inline constexpr const char* reproject = "reproject";

}  // namespace arealight::stage
