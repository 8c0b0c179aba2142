// The flattened multiresolution buffer: level 0 fills a W x H block at the origin, level L >= 1
// sits to its right, beside the previous levels; u_level_rect[L] = (x, y, width, height).
uniform int u_level_count;
uniform ivec4 u_level_rect[9];

// Discontinuity pyramid (renderer/passes/discontinuity.cpp): marks = (depth edge, normal edge,
// coverage, visibility edge), per-component min and max of the normals in each texel's footprint.
layout(binding = TEX_MARKS) uniform sampler2D u_marks;
layout(binding = TEX_NORMAL_MIN) uniform sampler2D u_normal_min;
layout(binding = TEX_NORMAL_MAX) uniform sampler2D u_normal_max;
uniform float u_normal_spread;  // a footprint whose normals span more than this is refined

ivec2 level_texel(ivec2 t, int level) {
  return clamp(t, ivec2(0), u_level_rect[level].zw - 1);
}

bool footprint_covered(ivec2 t, int level) {
  return texelFetch(u_marks, level_texel(t, level), level).b > 0.0;
}

// True when the footprint of texel t of `level` holds a depth or normal discontinuity.
bool discontinuous(ivec2 t, int level) {
  ivec2 c = level_texel(t, level);
  vec4 m = texelFetch(u_marks, c, level);
  if (m.r > 0.0 || m.g > 0.0 || m.a > 0.0) return true;  // depth, normal, visibility
  vec3 spread = texelFetch(u_normal_max, c, level).xyz - texelFetch(u_normal_min, c, level).xyz;
  return m.b > 0.0 && max(spread.x, max(spread.y, spread.z)) > u_normal_spread;
}
