#version 450 core
in vec3 g_grid;
in vec4 g_uvs;
in float g_alpha;
flat in int g_axis;
uniform int u_voxel_res;
#include "alpha_mask.glsl"
layout(r32ui, binding = IMG_VOXEL_GRID) uniform coherent uimage3D u_grid;

void set_voxel(ivec3 v) {
  if (any(lessThan(v, ivec3(0))) || any(greaterThanEqual(v, ivec3(u_voxel_res)))) return;
  imageAtomicOr(u_grid, ivec3(v.xy, v.z >> 5), 1u << uint(v.z & 31));
}

void main() {
  if (alpha_masked(g_uvs.xy, g_uvs.zw, g_alpha)) discard;  // a hole: no voxel
  // Along the projection axis the surface may cross two voxels within one pixel.
  float depth = g_grid[g_axis];
  float half_span = 0.5 * fwidth(depth);
  ivec3 v = ivec3(floor(g_grid));
  int d0 = int(floor(depth - half_span)), d1 = int(floor(depth + half_span));
  for (int d = d0; d <= min(d1, d0 + 3); ++d) {
    ivec3 w = v;
    w[g_axis] = d;
    set_voxel(w);
  }
}
