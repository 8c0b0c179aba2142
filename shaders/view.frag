#version 450 core
// A debug view: one named output of the frame (u_view, and u_view_second for VISIBILITY) shown as
// its view encodes it; renderer/passes/view.cpp's table names the output and the encoding (one
// define). Views the size of the frame read the G-buffer's position for coverage.
#include "common.glsl"
#include "tonemap.glsl"

layout(binding = TEX_VIEW) uniform sampler2D u_view;
layout(binding = TEX_VIEW_SECOND) uniform sampler2D u_view_second;
layout(binding = TEX_POSITION) uniform sampler2D u_position;
uniform float u_exposure;
uniform float u_max_depth;
uniform int u_level_count;
uniform ivec4 u_level_rect[9];
uniform vec3 u_level_palette[9];

layout(location = 0) out vec4 out_radiance;  // linear
layout(location = 1) out vec4 out_display;   // sRGB-encoded

// The level whose gathered texel (alpha > 0 in the flattened buffer) covers pixel p (-1: none).
int level_used(ivec2 p) {
  for (int l = 0; l < u_level_count; ++l) {
    ivec2 t = min(p >> l, u_level_rect[l].zw - 1);
    if (texelFetch(u_view, u_level_rect[l].xy + t, 0).a > 0.0) return l;
  }
  return -1;
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 v = texelFetch(u_view, p, 0);
#ifdef SHOW_REFINEMENT
  // The flattened buffer, lit where a texel was gathered (irradiance / pi, tone mapped). Gathered
  // texels are never pure black, so the mask stays readable in dark regions.
  vec3 c = v.a > 0.0 ? linear_to_srgb(tonemap_aces(v.rgb / 3.14159265 * u_exposure)) : vec3(0.0);
  if (v.a > 0.0) c = max(c, vec3(0.12, 0.12, 0.2));
  out_radiance = v;
  out_display = vec4(c, 1.0);
#else
  bool covered = texelFetch(u_position, p, 0).w > 0.0;
  vec3 radiance = vec3(0.0);
  vec3 display = vec3(0.0);
#if defined(SHOW_UNIT_VECTOR)
  display = covered ? v.xyz * 0.5 + 0.5 : vec3(0.0);
#elif defined(SHOW_DEPTH)
  display = vec3(covered ? 1.0 - v.w / u_max_depth : 0.0);
#elif defined(SHOW_RADIANCE)
  display = linear_to_srgb(tonemap_aces(v.rgb * u_exposure));
#elif defined(SHOW_IRRADIANCE)
  radiance = covered ? v.rgb : vec3(0.0);
  display = linear_to_srgb(tonemap_aces(radiance / PI * u_exposure));
#elif defined(SHOW_VISIBILITY)
  // The share of the light reaching this point that its visibility lets through: the shadowed
  // irradiance's luminance over the unshadowed one's (the specular target's alpha).
  float unshadowed = texelFetch(u_view_second, p, 0).a;
  float shadowed = dot(v.rgb, vec3(0.2126, 0.7152, 0.0722));
  float vis = covered ? (unshadowed > 0.0 ? clamp(shadowed / unshadowed, 0.0, 1.0) : 1.0) : 0.0;
  radiance = vec3(vis);
  display = vec3(vis);
#elif defined(SHOW_LEVELS)
  int l = covered ? level_used(p) : -1;
  display = l >= 0 ? u_level_palette[l] : vec3(0.0);
#elif defined(SHOW_MARKS)
  display = vec3(v.r, v.g, 0.0) + (covered ? vec3(0.15) : vec3(0.0));
#else  // SHOW_COLOR
  display = linear_to_srgb(v.rgb);
#endif
  out_radiance = vec4(radiance, covered ? 1.0 : 0.0);
  out_display = vec4(display, 1.0);
#endif
}
