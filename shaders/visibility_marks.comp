#version 450 core
// Visibility refinement, step 1: at one coarse level, each texel tests a subset of up to 32 VPLs
// (stratified over each light in both axes: refinement_subset in renderer/technique/light_sampling.h)
// against the voxel grid and keeps the answers as bits.
#include "common.glsl"
#include "voxel.glsl"
layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, binding = SSBO_VPLS) readonly buffer Vpls { Vpl vpls[]; };
layout(binding = TEX_POSITION) uniform sampler2D u_position;
layout(binding = TEX_NORMAL) uniform sampler2D u_normal;
layout(r32ui, binding = IMG_VISIBILITY_BITS) writeonly uniform uimage2D u_bits;
uniform int u_level;
uniform int u_subset[32];
uniform int u_subset_count;

void main() {
  ivec2 size = imageSize(u_bits);
  ivec2 t = ivec2(gl_GlobalInvocationID.xy);
  if (t.x >= size.x || t.y >= size.y) return;
  vec4 pos = texelFetch(u_position, t, u_level);
  uint bits = 0u;
  if (pos.w > 0.0) {
    vec3 x = pos.xyz;
    vec3 n = normalize(texelFetch(u_normal, t, u_level).xyz);
    for (int k = 0; k < u_subset_count; ++k) {
      Vpl vpl = vpls[u_subset[k]];
      bool punctual = vpl_is_punctual(vpl);
      vec3 target = vpl_target(vpl, x);
      vec3 target_n = punctual ? vec3(0.0) : vpl.normal_lod.xyz;
      vec3 l = target - x;
      if (dot(n, l) <= 0.0 || (!punctual && dot(target_n, l) >= 0.0)) continue;
      // One seed per VPL, not per texel: neighbours differ only where the occluders do.
      if (vpl_visible(x, n, target, target_n, uint(k) * 0x9E3779B9u)) bits |= 1u << uint(k);
    }
  }
  imageStore(u_bits, t, uvec4(bits, 0u, 0u, 0u));
}
