// One virtual point light as the shaders read it, and what it gives a surface point. The shaders
// say the same in GLSL (shaders/common.glsl: Vpl, vpl_irradiance, vpl_target).
#pragma once

#include <glm/glm.hpp>

namespace arealight {

// One VPL as the shaders read it (std430 `Vpl` in shaders/common.glsl).
struct VplRecord {
  glm::vec4 position_area;  // world position, patch area
  glm::vec4 normal_lod;     // unit normal (emitting side), light-texture mip level
  glm::vec4 radiance;       // rgb radiance of the patch; w: the kind (below)
  glm::vec4 uv_light;       // texture coordinate, light index, cluster size (see below)
};
static_assert(sizeof(VplRecord) == 64);

// radiance.w. Punctual lights (KHR_lights_punctual) are VPLs of their own after the area lights'
// ones, each a visibility cluster of one, outside LightSampling::ranges (their values are final):
// - kVplPoint: position_area = (position, range or 0 for infinite), normal_lod = (spot axis, the
//   way it shines; 0 for a point light), uv_light = (cone scale, cone offset, -1, 1), rgb the
//   intensity (candela x colour).
// - kVplDirectional: position_area = (the way it travels, length of its visibility segment),
//   rgb the illuminance (lux x colour).
inline constexpr float kVplArea = 1.0f;
inline constexpr float kVplPoint = 2.0f;
inline constexpr float kVplDirectional = 3.0f;
inline bool is_punctual(const VplRecord& v) { return v.radiance.w > 1.5f; }

// What a VPL gives a surface at x with normal n: irradiance (0 when it does not reach), and the
// unit direction l towards it. The same terms as vpl_irradiance in shaders/common.glsl.
glm::vec3 vpl_irradiance(const VplRecord& v, glm::vec3 x, glm::vec3 n, glm::vec3& l);
// The point a VPL's visibility test aims at from x (for a directional light, far along its
// reverse direction).
glm::vec3 vpl_target(const VplRecord& v, glm::vec3 x);

// Visibility clusters: a VPL whose uv_light.w is k > 0 starts a run of k consecutive VPLs (a block
// of a grid light's cells, or one VPL of a mesh light) that share one visibility test, towards the
// block's centre. place_vpls sizes the blocks so that each light has about `visibility_samples`
// of them, with sides a power of two: on a grid that doubles with the VPL count the blocks' centres
// are the same visibility directions whatever the count, so light converges as VPLs are added
// while the visibility cost stays put.
inline int cluster_size(const VplRecord& v) { return int(v.uv_light.w); }

}  // namespace arealight
