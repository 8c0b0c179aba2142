#version 450 core
// Compose: the lighting modulated by the surface colour, plus emission; tone mapped for display.
// The lighting is a full-resolution pair of targets (the full gather, or the upsampled levels), or
// with UPSAMPLE (a multiresolution frame's final image) upsampled here from the flattened buffer,
// level 0 at each pixel (upsample.glsl), so no full-resolution lighting is written. The debug
// views are shaders/view.frag.
#include "common.glsl"
#include "tonemap.glsl"
#ifdef UPSAMPLE
#include "multires.glsl"
#include "upsample.glsl"
#endif

layout(binding = TEX_POSITION) uniform sampler2D u_position;
layout(binding = TEX_ALBEDO) uniform sampler2D u_albedo;
layout(binding = TEX_EMISSION) uniform sampler2D u_emission;
#ifndef UPSAMPLE
layout(binding = TEX_IRRADIANCE) uniform sampler2D u_irradiance;
layout(binding = TEX_SPECULAR) uniform sampler2D u_specular;
#endif
uniform float u_exposure;

layout(location = 0) out vec4 out_radiance;  // linear
layout(location = 1) out vec4 out_display;   // sRGB-encoded

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 pos = texelFetch(u_position, p, 0);
  vec4 alb = texelFetch(u_albedo, p, 0);
  vec3 emission = texelFetch(u_emission, p, 0).rgb;
  bool covered = pos.w > 0.0;
  vec3 radiance = vec3(0.0);
  if (covered) {
#ifdef UPSAMPLE
    vec4 irradiance, specular;
    upsample_texel(p, 0, irradiance, specular);
    vec3 e = irradiance.rgb;
    vec3 s = specular.rgb;
#else
    vec3 e = texelFetch(u_irradiance, p, 0).rgb;
    vec3 s = texelFetch(u_specular, p, 0).rgb;
#endif
    radiance = alb.rgb * (1.0 - alb.a) / PI * e + s + emission;
  }
  vec3 display = linear_to_srgb(tonemap_aces(radiance * u_exposure));
  out_radiance = vec4(radiance, covered ? 1.0 : 0.0);
  out_display = vec4(display, 1.0);
}
