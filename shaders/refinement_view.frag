#version 450 core
// The refinement view: the flattened multiresolution buffer, lit where a texel was gathered
// (irradiance / pi, tone mapped), black where it was not.
#include "tonemap.glsl"
layout(binding = 0) uniform sampler2D u_gathered_irradiance;
uniform float u_exposure;
layout(location = 0) out vec4 out_radiance;
layout(location = 1) out vec4 out_display;

void main() {
  vec4 g = texelFetch(u_gathered_irradiance, ivec2(gl_FragCoord.xy), 0);
  vec3 c = g.a > 0.0 ? linear_to_srgb(tonemap_aces(g.rgb / 3.14159265 * u_exposure)) : vec3(0.0);
  // Gathered texels are never pure black, so the mask stays readable in dark regions.
  if (g.a > 0.0) c = max(c, vec3(0.12, 0.12, 0.2));
  out_radiance = vec4(g.rgb, g.a);
  out_display = vec4(c, 1.0);
}
