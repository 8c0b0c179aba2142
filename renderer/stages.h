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
inline constexpr const char* compose = "compose";
inline constexpr const char* readback = "readback";
// The CPU backend's reuse of the previous frame's lighting (settings.temporal).
inline constexpr const char* reproject = "reproject";

}  // namespace arealight::stage
