#version 450 core
// Fragment gather: shades each fragment's texel (gather.glsl) into the two lighting targets.
// MULTIRES: the fragment is a texel of the flattened multiresolution buffer that the refinement's
// stencil marked; its level's G-buffer mip is read. Otherwise it is a full-resolution pixel.
// One draw gathers one run of VPLs, blended additively onto the draws before it.
#include "gather.glsl"
#ifdef MULTIRES
#include "multires.glsl"
uniform int u_level;  // drawn once per level, over that level's block
#endif

layout(location = 0) out vec4 out_irradiance;
layout(location = 1) out vec4 out_specular;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int level = 0;
  ivec2 texel = p;
#ifdef MULTIRES
  level = u_level;
  texel = p - u_level_rect[level].xy;
#endif
  gather_texel(p, texel, level, out_irradiance, out_specular);
}
