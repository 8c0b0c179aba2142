#version 450 core
// Upsampling, coarsest to finest, one level per draw, into the flattened buffer (upsample.glsl).
// Reads the level above from the same targets (a texture barrier separates draws). In a final
// frame compose.frag (UPSAMPLE) does level 0 itself, so this draws only the coarser levels there.
#include "multires.glsl"
#include "upsample.glsl"
uniform int u_level;

layout(location = 0) out vec4 out_irradiance;
layout(location = 1) out vec4 out_specular;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy) - u_level_rect[u_level].xy;
  upsample_texel(t, u_level, out_irradiance, out_specular);
}
