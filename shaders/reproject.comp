#version 450 core
// Temporal reuse (renderer/technique/temporal.h states the rule): one invocation per texel of the
// refinement's list (marked_list.glsl), dispatched by that list's counts. A texel whose surface the
// previous frame lit at the same depth and normal, near where and from nearly the direction its
// value was gathered, takes that frame's lighting, origin and eye direction; any other writes its
// own origin and eye direction and is appended to the fresh list, which the gather then shades.
layout(local_size_x = 64) in;
#include "multires.glsl"
#include "marked_list.glsl"

// The fresh list: marked_list.glsl's layout, at bindings of its own.
layout(std430, binding = SSBO_FRESH_COUNTS) buffer FreshCounts {
  uint fresh_dispatch[3];
  uint fresh_count;
  uint fresh_level[9];
};
layout(std430, binding = SSBO_FRESH_TEXELS) buffer FreshTexels { uint fresh[]; };

layout(binding = TEX_POSITION) uniform sampler2D u_position;  // world xyz, view depth (0: none)
layout(binding = TEX_NORMAL) uniform sampler2D u_normal;
layout(binding = TEX_PREV_POSITION) uniform sampler2D u_prev_position;
layout(binding = TEX_PREV_NORMAL) uniform sampler2D u_prev_normal;
layout(binding = TEX_PREV_IRRADIANCE) uniform sampler2D u_prev_irradiance;  // alpha > 0: lit
layout(binding = TEX_PREV_SPECULAR) uniform sampler2D u_prev_specular;
layout(binding = TEX_PREV_ORIGIN) uniform sampler2D u_prev_origin;
layout(binding = TEX_PREV_EYE_DIR) uniform sampler2D u_prev_eye_dir;
layout(rgba32f, binding = IMG_GATHERED_IRRADIANCE) uniform writeonly image2D u_irradiance_out;
layout(rgba32f, binding = IMG_GATHERED_SPECULAR) uniform writeonly image2D u_specular_out;
layout(rgba32f, binding = IMG_ORIGIN) uniform writeonly image2D u_origin_out;
layout(rgba32f, binding = IMG_EYE_DIR) uniform writeonly image2D u_eye_dir_out;

uniform bool u_reuse;            // the history may be reused at all (same key, same VPLs)
uniform mat4 u_prev_view;        // the previous frame's camera
uniform mat4 u_prev_view_proj;
uniform ivec2 u_size;            // the frame's pixels (level 0)
uniform vec3 u_eye;
uniform float u_pixel_per_depth;  // a pixel's footprint per unit of view depth
uniform float u_depth_tolerance;  // kTemporalDepth ... kTemporalView
uniform float u_normal_tolerance;
uniform float u_reach;
uniform float u_view_cos;

// Where in the flattened buffer the previous frame's value for level-`level` point x lies (q: its
// texel of G-buffer mip `level`), if x agrees with it by the rule.
bool agrees(vec3 x, vec3 n, float depth, int level, out ivec2 q, out ivec2 prev) {
  vec4 clip = u_prev_view_proj * vec4(x, 1.0);
  if (clip.w <= 0.0) return false;
  vec2 s = (clip.xy / clip.w * 0.5 + 0.5) * vec2(u_size);
  if (!(s.x >= 0.0 && s.y >= 0.0 && s.x < float(u_size.x) && s.y < float(u_size.y))) return false;
  q = min(ivec2(s) >> level, u_level_rect[level].zw - 1);
  prev = u_level_rect[level].xy + q;
  if (texelFetch(u_prev_irradiance, prev, 0).a <= 0.0) return false;
  float seen = texelFetch(u_prev_position, q, level).w;
  float now = -(u_prev_view * vec4(x, 1.0)).z;
  if (seen <= 0.0 || abs(now - seen) > u_depth_tolerance * seen) return false;
  vec3 pn = normalize(texelFetch(u_prev_normal, q, level).xyz);
  if (1.0 - dot(n, pn) > u_normal_tolerance) return false;
  float footprint = u_pixel_per_depth * depth * float(1 << level);
  if (length(x - texelFetch(u_prev_origin, prev, 0).xyz) > u_reach * footprint) return false;
  return dot(normalize(u_eye - x), texelFetch(u_prev_eye_dir, prev, 0).xyz) >= u_view_cos;
}

void main() {
  uint i = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * GATHER_GROUP +
           gl_LocalInvocationIndex;
  if (i >= min(marked_count, uint(texels.length()))) return;
  uint entry = texels[i];
  ivec2 p = marked_texel(entry);
  int level = marked_level(entry);
  ivec2 t = p - u_level_rect[level].xy;
  vec4 pos = texelFetch(u_position, t, level);
  vec3 n = normalize(texelFetch(u_normal, t, level).xyz);
  ivec2 q, prev;
  if (u_reuse && pos.w > 0.0 && agrees(pos.xyz, n, pos.w, level, q, prev)) {
    imageStore(u_irradiance_out, p, texelFetch(u_prev_irradiance, prev, 0));
    imageStore(u_specular_out, p, texelFetch(u_prev_specular, prev, 0));
    imageStore(u_origin_out, p, texelFetch(u_prev_origin, prev, 0));
    imageStore(u_eye_dir_out, p, texelFetch(u_prev_eye_dir, prev, 0));
    return;
  }
  imageStore(u_origin_out, p, vec4(pos.xyz, 0.0));
  imageStore(u_eye_dir_out, p, vec4(normalize(u_eye - pos.xyz), 0.0));
  uint slot = atomicAdd(fresh_count, 1u);
  atomicAdd(fresh_level[level], 1u);
  if (slot < uint(fresh.length())) fresh[slot] = entry;
}
