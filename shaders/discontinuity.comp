#version 450 core
// Discontinuities at level 0: a pixel is marked where its depth differs strongly from a
// neighbour's (relative to its depth), where its normal turns sharply, or where coverage changes
// (a silhouette against the background).
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = TEX_POSITION) uniform sampler2D u_position;
layout(binding = TEX_NORMAL) uniform sampler2D u_normal;
layout(rgba8, binding = IMG_MARKS_OUT) writeonly uniform image2D u_marks_out;
layout(rgba16f, binding = IMG_NORMAL_MIN_OUT) writeonly uniform image2D u_nmin_out;
layout(rgba16f, binding = IMG_NORMAL_MAX_OUT) writeonly uniform image2D u_nmax_out;
uniform float u_depth_threshold;
uniform float u_normal_threshold;

void main() {
  ivec2 size = textureSize(u_position, 0);
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= size.x || p.y >= size.y) return;
  vec4 pos = texelFetch(u_position, p, 0);
  vec3 n = texelFetch(u_normal, p, 0).xyz;
  bool covered = pos.w > 0.0;
  float depth_edge = 0.0, normal_edge = 0.0;
  const ivec2 offsets[4] = ivec2[4](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1));
  for (int k = 0; k < 4; ++k) {
    ivec2 q = clamp(p + offsets[k], ivec2(0), size - 1);
    vec4 pq = texelFetch(u_position, q, 0);
    bool cq = pq.w > 0.0;
    if (covered != cq) {
      depth_edge = 1.0;
    } else if (covered) {
      if (abs(pq.w - pos.w) > u_depth_threshold * min(pq.w, pos.w)) depth_edge = 1.0;
      if (1.0 - dot(n, texelFetch(u_normal, q, 0).xyz) > u_normal_threshold) normal_edge = 1.0;
    }
  }
  imageStore(u_marks_out, p, vec4(depth_edge, normal_edge, covered ? 1.0 : 0.0, 0.0));
  imageStore(u_nmin_out, p, covered ? vec4(n, 0.0) : vec4(1e4));
  imageStore(u_nmax_out, p, covered ? vec4(n, 0.0) : vec4(-1e4));
}
