#version 450 core
// Anti-aliasing: each sub-pixel sample's linear radiance is added, weighted 1/samples, into an
// accumulation target (additive blending); RESOLVE then tone maps the sum for display, as compose
// does for a single sample.
#include "tonemap.glsl"
layout(binding = TEX_RADIANCE) uniform sampler2D u_radiance;
uniform float u_weight;
uniform float u_exposure;

layout(location = 0) out vec4 out_radiance;
#ifdef RESOLVE
layout(location = 1) out vec4 out_display;
#endif

void main() {
  vec4 r = texelFetch(u_radiance, ivec2(gl_FragCoord.xy), 0) * u_weight;
  out_radiance = r;
#ifdef RESOLVE
  out_display = vec4(linear_to_srgb(tonemap_aces(r.rgb * u_exposure)), 1.0);
#endif
}
