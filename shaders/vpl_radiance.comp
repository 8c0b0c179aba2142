#version 450 core
// Light samples: each VPL of one light reads its patch's radiance from the light texture's mip
// level whose texel matches the VPL's cell, so it averages the patch and does not alias.
#include "common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) buffer Vpls { Vpl vpls[]; };
layout(binding = 0) uniform sampler2D u_emissive_tex;
uniform bool u_has_texture;
uniform vec3 u_emission;  // emissive factor x strength
uniform uint u_first;
uniform uint u_count;

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= u_count) return;
  Vpl v = vpls[u_first + i];
  vec3 l = u_emission;
  if (u_has_texture) l *= textureLod(u_emissive_tex, v.uv_light.xy, v.normal_lod.w).rgb;
  vpls[u_first + i].radiance = vec4(l, 1.0);
}
