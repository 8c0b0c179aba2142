#version 450 core
// The frustum grid's depth range: the least and greatest view depth of the pixels seen, merged
// into a buffer that the CPU filled with the lights' depth range (positive floats order as their
// bits do, so atomicMin/atomicMax on the bits reduce them).
layout(local_size_x = 16, local_size_y = 16) in;
layout(binding = TEX_POSITION) uniform sampler2D u_position;  // world xyz, linear depth (0: background)
layout(std430, binding = SSBO_SLICE_RANGE) buffer SliceRange { uint slice_range_bits[2]; };
shared uint s_min, s_max;

void main() {
  if (gl_LocalInvocationIndex == 0u) {
    s_min = 0x7F7FFFFFu;
    s_max = 0u;
  }
  barrier();
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  ivec2 size = textureSize(u_position, 0);
  if (all(lessThan(p, size))) {
    float d = texelFetch(u_position, p, 0).w;
    if (d > 0.0) {
      atomicMin(s_min, floatBitsToUint(d));
      atomicMax(s_max, floatBitsToUint(d));
    }
  }
  barrier();
  if (gl_LocalInvocationIndex == 0u && s_max > 0u) {
    atomicMin(slice_range_bits[0], s_min);
    atomicMax(slice_range_bits[1], s_max);
  }
}
