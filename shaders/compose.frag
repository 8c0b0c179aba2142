#version 450 core
// Compose: the lighting modulated by the surface colour, plus emission; tone mapped for display.
// Also draws the per-pixel debug views.
#include "common.glsl"
#include "tonemap.glsl"

layout(binding = 0) uniform sampler2D u_position;
layout(binding = 1) uniform sampler2D u_normal;
layout(binding = 2) uniform sampler2D u_albedo;
layout(binding = 3) uniform sampler2D u_emission;
layout(binding = 4) uniform sampler2D u_irradiance;
layout(binding = 5) uniform sampler2D u_specular;
// levels view: the gathered multiresolution buffer (alpha > 0 where gathered);
// discontinuities view: the level-0 marks (depth edge, normal edge).
layout(binding = 6) uniform sampler2D u_aux;
uniform int u_view;  // VIEW_* below
uniform float u_exposure;
uniform float u_max_depth;
uniform int u_level_count;
uniform ivec4 u_level_rect[9];
uniform vec3 u_level_palette[9];

const int VIEW_FINAL = 0;
const int VIEW_ALBEDO = 1;
const int VIEW_NORMAL = 2;
const int VIEW_DEPTH = 3;
const int VIEW_EMISSION = 4;
const int VIEW_LEVELS = 5;
const int VIEW_DISCONTINUITIES = 7;
const int VIEW_IRRADIANCE = 8;
const int VIEW_VISIBILITY = 9;

layout(location = 0) out vec4 out_radiance;  // linear
layout(location = 1) out vec4 out_display;   // sRGB-encoded

// The level whose gathered texel covers pixel p (-1: none).
int level_used(ivec2 p) {
  for (int l = 0; l < u_level_count; ++l) {
    ivec2 t = min(p >> l, u_level_rect[l].zw - 1);
    if (texelFetch(u_aux, u_level_rect[l].xy + t, 0).a > 0.0) return l;
  }
  return -1;
}

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 pos = texelFetch(u_position, p, 0);
  vec4 nr = texelFetch(u_normal, p, 0);
  vec4 alb = texelFetch(u_albedo, p, 0);
  vec3 emission = texelFetch(u_emission, p, 0).rgb;
  bool covered = pos.w > 0.0;
  vec3 radiance = vec3(0.0);
  if (covered) {
    vec3 e = texelFetch(u_irradiance, p, 0).rgb;
    vec3 s = texelFetch(u_specular, p, 0).rgb;
    radiance = alb.rgb * (1.0 - alb.a) / PI * e + s + emission;
  }
  vec3 display = linear_to_srgb(tonemap_aces(radiance * u_exposure));
  if (u_view == VIEW_ALBEDO) display = linear_to_srgb(alb.rgb);
  else if (u_view == VIEW_NORMAL) display = covered ? nr.xyz * 0.5 + 0.5 : vec3(0.0);
  else if (u_view == VIEW_DEPTH) display = vec3(covered ? 1.0 - pos.w / u_max_depth : 0.0);
  else if (u_view == VIEW_EMISSION) display = linear_to_srgb(tonemap_aces(emission * u_exposure));
  else if (u_view == VIEW_IRRADIANCE) {
    radiance = covered ? texelFetch(u_irradiance, p, 0).rgb : vec3(0.0);
    display = linear_to_srgb(tonemap_aces(radiance / PI * u_exposure));
  } else if (u_view == VIEW_VISIBILITY) {
    // The share of the light reaching this point that its visibility lets through.
    float unshadowed = texelFetch(u_specular, p, 0).a;
    float shadowed = dot(texelFetch(u_irradiance, p, 0).rgb, vec3(0.2126, 0.7152, 0.0722));
    float v = covered ? (unshadowed > 0.0 ? clamp(shadowed / unshadowed, 0.0, 1.0) : 1.0) : 0.0;
    radiance = vec3(v);
    display = vec3(v);
  } else if (u_view == VIEW_LEVELS) {
    int l = covered ? level_used(p) : -1;
    display = l >= 0 ? u_level_palette[l] : vec3(0.0);
  } else if (u_view == VIEW_DISCONTINUITIES) {
    vec2 m = texelFetch(u_aux, p, 0).rg;
    display = vec3(m.x, m.y, 0.0) + (covered ? vec3(0.15) : vec3(0.0));
  }
  out_radiance = vec4(radiance, covered ? 1.0 : 0.0);
  out_display = vec4(display, 1.0);
}
