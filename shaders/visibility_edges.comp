#version 450 core
// Visibility refinement, step 2: a texel whose sampled VPL visibility differs from a covered
// neighbour's in more than u_min_bits VPLs gets a mark (alpha of the discontinuity marks), so the
// refinement splits it and shadow edges get resolution.
layout(local_size_x = 8, local_size_y = 8) in;
layout(r32ui, binding = IMG_VISIBILITY_BITS) readonly uniform uimage2D u_bits;
layout(rgba8, binding = IMG_MARKS) uniform image2D u_marks;
uniform int u_min_bits;

void main() {
  ivec2 size = imageSize(u_bits);
  ivec2 t = ivec2(gl_GlobalInvocationID.xy);
  if (t.x >= size.x || t.y >= size.y) return;
  vec4 m = imageLoad(u_marks, t);
  if (m.b <= 0.0) return;
  uint mine = imageLoad(u_bits, t).r;
  const ivec2 offsets[4] = ivec2[4](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1));
  int most = 0;
  for (int k = 0; k < 4; ++k) {
    ivec2 q = clamp(t + offsets[k], ivec2(0), size - 1);
    most = max(most, bitCount(mine ^ imageLoad(u_bits, q).r));
  }
  if (most > u_min_bits) imageStore(u_marks, t, vec4(m.rgb, 1.0));
}
