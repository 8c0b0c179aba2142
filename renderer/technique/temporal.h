// Temporal reuse (settings.temporal), shared by both backends: the rule that lets a marked texel
// take the previous frame's lighting, its thresholds, and the key of what that lighting depends on.
// The CPU backend applies it in renderer/cpu/temporal.cpp, the GL backend in
// renderer/passes/temporal.cpp (shaders/reproject.comp).
#pragma once

#include <cstdint>
#include <vector>

namespace arealight {

struct RenderSettings;
struct Scene;

// A marked texel of level L, at world position p with normal n and view depth d, takes the
// previous frame's lighting from the level-L texel that p projects to through the previous camera
// when all of these hold (else it is gathered afresh):
// - that texel was lit in the previous frame (gathered, or reused in turn);
// - depth: p's view depth in the previous camera is within kTemporalDepth x (that texel's depth);
// - normal: 1 - dot(n, that texel's normal) <= kTemporalNormal;
// - reach: p is within kTemporalReach texel footprints (2^L pixels at depth d) of the point where
//   the reused value was gathered, so chains of reuse cannot drift;
// - view: the direction to the eye turned by at most acos(kTemporalView) since it was gathered
//   (the specular term depends on it);
// and the frame's lights, textures, materials, geometry and settings (all but exposure and view)
// are those of the previous frame.
inline constexpr float kTemporalDepth = 0.01f;
inline constexpr float kTemporalNormal = 0.01f;
inline constexpr float kTemporalReach = 1.0f;
inline constexpr float kTemporalView = 0.999f;

// What a texel's lighting depends on beyond its G-buffer, its view and the VPL set (VplCache's
// key: lights, light textures, geometry, VPL count): the geometry's and every texture's version,
// the materials' factors, the frame's size, and every setting of the table but exposure. Reuse
// needs the previous frame's key to equal this frame's.
std::vector<std::uint64_t> temporal_history_key(const Scene& scene, const RenderSettings& settings);

}  // namespace arealight
