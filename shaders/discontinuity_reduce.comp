#version 450 core
// One level of the discontinuity pyramid from the level below: marks by max (any discontinuity
// or coverage in the footprint), normals by per-component min and max.
layout(local_size_x = 8, local_size_y = 8) in;
layout(rgba8, binding = IMG_MARKS_IN) readonly uniform image2D u_marks_in;
layout(rgba16f, binding = IMG_NORMAL_MIN_IN) readonly uniform image2D u_nmin_in;
layout(rgba16f, binding = IMG_NORMAL_MAX_IN) readonly uniform image2D u_nmax_in;
layout(rgba8, binding = IMG_MARKS_OUT) writeonly uniform image2D u_marks_out;
layout(rgba16f, binding = IMG_NORMAL_MIN_OUT) writeonly uniform image2D u_nmin_out;
layout(rgba16f, binding = IMG_NORMAL_MAX_OUT) writeonly uniform image2D u_nmax_out;

void main() {
  ivec2 out_size = imageSize(u_marks_out);
  ivec2 in_size = imageSize(u_marks_in);
  ivec2 t = ivec2(gl_GlobalInvocationID.xy);
  if (t.x >= out_size.x || t.y >= out_size.y) return;
  vec4 m = vec4(0.0), lo = vec4(1e4), hi = vec4(-1e4);
  // Odd sizes: the last texel also takes the leftover row/column below it.
  ivec2 end = min(2 * t + 2 + ivec2(equal(t, out_size - 1)) * (in_size - 2 * out_size), in_size);
  for (int y = 2 * t.y; y < end.y; ++y) {
    for (int x = 2 * t.x; x < end.x; ++x) {
      ivec2 q = ivec2(x, y);
      m = max(m, imageLoad(u_marks_in, q));
      lo = min(lo, imageLoad(u_nmin_in, q));
      hi = max(hi, imageLoad(u_nmax_in, q));
    }
  }
  imageStore(u_marks_out, t, m);
  imageStore(u_nmin_out, t, lo);
  imageStore(u_nmax_out, t, hi);
}
