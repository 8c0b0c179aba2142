#version 450 core
// Compute gather: one invocation per texel of the refinement's list (marked_list.glsl), shaded as
// the fragment gather shades a stencil-marked texel (gather.glsl) and stored into the lighting
// images of the flattened buffer. One dispatch gathers one run of VPLs; the runs after the first add to
// what the earlier ones stored (each texel is listed once, so no two invocations share one).
layout(local_size_x = 64) in;
#include "gather.glsl"
#include "multires.glsl"
#include "marked_list.glsl"

layout(rgba32f, binding = IMG_GATHERED_IRRADIANCE) uniform image2D u_irradiance_out;
layout(rgba32f, binding = IMG_GATHERED_SPECULAR) uniform image2D u_specular_out;

void main() {
  uint i = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * GATHER_GROUP +
           gl_LocalInvocationIndex;
  if (i >= min(marked_count, uint(texels.length()))) return;
  uint entry = texels[i];
  ivec2 p = marked_texel(entry);
  int level = marked_level(entry);
  vec4 irradiance, specular;
  gather_texel(p, p - u_level_rect[level].xy, level, irradiance, specular);
  if (u_vpl_first > 0) {
    irradiance += imageLoad(u_irradiance_out, p);
    specular += imageLoad(u_specular_out, p);
  }
  imageStore(u_irradiance_out, p, irradiance);
  imageStore(u_specular_out, p, specular);
}
